//! The radius table on the exact sweeping model, whose level sets are known:
//! `V = |g_x| + |g_y|`, so `{V ≤ C}` is the L1 ball and, inside the goal box
//! `[-G, G]²`, its farthest point lies at `C` for `C ≤ G` and at
//! `√(G² + (C − G)²)` beyond.

use host_trainer::export::robot::sweeping_exact;
use host_trainer::quantize::eval::{QuantEval, measure};
use host_trainer::quantize::state_box::StateBox;
use host_trainer::quantize::{QuantizeConfig, quantize_model};
use host_trainer::radius::check::{CheckConfig, check_table};
use host_trainer::radius::search::AscentConfig;
use host_trainer::radius::{Table, TableConfig, build_table, make_keys};
use host_trainer::v_function::VFunction;
use model_bundle::ModelArrays;
use monitor_core::Geometry;
use monitor_core::{LeSlice, RadiusTable};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The goal half-width of sim-harness's analytic model: 127 steps of 2.5 mm.
const G: f32 = 0.3175;

struct Sweeping {
    v: VFunction,
    arrays: ModelArrays,
    bx: StateBox,
    bound: f32,
}

fn sweeping() -> Sweeping {
    let (v, pi) = sweeping_exact();
    let bx = StateBox::new(vec![-G, -G], vec![G, G]).expect("box");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let calib = bx.sample_matrix(&mut rng, 10_000);
    let geometry = Geometry {
        robot_radius: 0.1,
        hazard_radius: 0.15,
        safety_margin: 0.0,
        goal_tolerance: 0.1,
        workspace_bound: 4.0,
    };
    let arrays = quantize_model(&v, &pi, &bx, &calib, geometry, QuantizeConfig::default())
        .expect("quantizes");
    let err = {
        let q = QuantEval::new(&arrays).expect("valid");
        measure(&q, &v, &pi, &bx.sample_matrix(&mut rng, 100_000)).expect("in box")
    };
    let bound = 1.25 * err.v_max;
    Sweeping { v, arrays, bx, bound }
}

fn small_config() -> TableConfig {
    TableConfig {
        starts: 256,
        ascent: AscentConfig { iterations: 150, ..AscentConfig::default() },
        ..TableConfig::default()
    }
}

fn exact_radius(c: f32) -> f32 {
    if c <= G { c } else { G.hypot((c - G).min(G)) }
}

fn table(s: &Sweeping) -> Table {
    let q = QuantEval::new(&s.arrays).expect("valid");
    build_table(&s.v, &q, &s.bx, s.bound, &[0.0; 2], small_config()).expect("table")
}

#[test]
fn quantization_error_is_about_one_goal_step() {
    let s = sweeping();
    // Input rounding: half a 2.5 mm step on each axis. Activation rounding:
    // half a hidden step (1.1 · 0.3175 / 127 = 2.75 mm) on each of the two
    // active units. The bound is 1.25 times the measured worst.
    let worst = 0.0025 + 0.00275;
    assert!(s.bound > 1.25 * 0.5 * worst && s.bound <= 1.25 * worst * 1.001, "bound {}", s.bound);
}

#[test]
fn sweeping_radii_cover_the_l1_ball_and_stay_close() {
    let s = sweeping();
    let t = table(&s);
    assert_eq!(t.keys.len(), 64);
    assert!((t.v_range.1 - 2.0 * G).abs() < 0.01, "V_max {:?}", t.v_range);
    assert!(t.v_range.0.abs() < 0.005, "V_min {:?}", t.v_range);
    for (k, (&c, &r)) in t.keys.iter().zip(&t.radii).enumerate() {
        let exact = exact_radius(c);
        // The table covers L_f(C): at least its exact radius ...
        assert!(r >= exact, "key {k}: C {c} radius {r} below exact {exact}");
        // ... and no more than the safety factor over it: b enters the lookup, not the table.
        let upper = 1.05 * exact * 1.0001;
        assert!(r <= upper, "key {k}: C {c} radius {r} above {upper}");
    }
    assert!(t.radii.windows(2).all(|w| w[1] >= w[0]), "radii not monotone: {:?}", t.radii);
}

#[test]
fn independent_check_finds_no_violation_and_catches_a_shrunk_table() {
    let s = sweeping();
    let mut t = table(&s);
    let q = QuantEval::new(&s.arrays).expect("valid");
    let config = CheckConfig::for_total(200_000, t.keys.len(), 64, 7);
    let checks = check_table(&s.v, &q, &s.bx, &[0.0; 2], &t, config).expect("check");
    let accepted: usize = checks.iter().map(|c| c.accepted).sum();
    assert!(accepted >= 200_000, "accepted {accepted}");
    assert_eq!(checks.iter().map(|c| c.violations + c.bound_misses).sum::<usize>(), 0);
    // A bound a quarter of the stored one must be caught ...
    let mut small = t.clone();
    small.bound *= 0.25;
    let checks = check_table(&s.v, &q, &s.bx, &[0.0; 2], &small, config).expect("check");
    let misses: usize = checks.iter().map(|c| c.bound_misses).sum();
    assert!(misses > 1000, "a quarter bound passed with {misses} misses");
    // ... and a table 10 % too small.
    t.radii.iter_mut().for_each(|r| *r *= 0.9);
    let checks = check_table(&s.v, &q, &s.bx, &[0.0; 2], &t, config).expect("check");
    let violations: usize = checks.iter().map(|c| c.violations).sum();
    assert!(violations > 1000, "a shrunk table passed with {violations} violations");
}

#[test]
fn the_monitors_lookup_lands_in_a_key_whose_level_set_and_circle_hold_the_state() {
    let s = sweeping();
    let t = table(&s);
    let q = QuantEval::new(&s.arrays).expect("valid");
    let bytes = |x: &[f32]| x.iter().flat_map(|k| k.to_le_bytes()).collect::<Vec<u8>>();
    let (keys, radii) = (bytes(&t.keys), bytes(&t.radii));
    let lookup = RadiusTable::new(LeSlice::new(&keys), LeSlice::new(&radii));
    let x = s.bx.sample_matrix(&mut ChaCha8Rng::seed_from_u64(21), 100_000);
    let (v_f, v_q) = (s.v.forward(&x), q.values(&x).expect("in box"));
    let mut looked_up = 0;
    for (r, row) in x.data.chunks_exact(2).enumerate() {
        let Some(level) = lookup.lookup(v_q[r], t.bound) else { continue };
        let k = usize::from(level.index);
        assert!(
            v_f.data[r] <= t.keys[k],
            "state {row:?}: V_f {} above its key {}",
            v_f.data[r],
            t.keys[k]
        );
        assert!(
            row[0].hypot(row[1]) <= level.radius,
            "state {row:?} outside radius {}",
            level.radius
        );
        looked_up += 1;
    }
    assert!(looked_up > 90_000, "only {looked_up} states got a key");
    // The sink gets the first key.
    let sink = lookup.lookup(q.value(&[0.0, 0.0]).expect("sink"), t.bound).expect("a key");
    assert_eq!(sink.index, 0);
}

#[test]
fn keys_are_geometric_above_the_minimum() {
    let keys = make_keys(0.5, 10.0, 0.01, 64).expect("keys");
    assert!((keys[0] - 0.51).abs() < 1e-6);
    assert!((keys[63] - 10.01).abs() < 1e-4);
    let ratios: Vec<f32> = keys.windows(2).map(|w| (w[1] - 0.5) / (w[0] - 0.5)).collect();
    assert!(ratios.iter().all(|r| (r - ratios[0]).abs() < 1e-3));
    assert!(make_keys(0.0, 0.0, 0.01, 64).is_err());
    assert!(make_keys(0.0, f32::NAN, 0.01, 64).is_err());
}
