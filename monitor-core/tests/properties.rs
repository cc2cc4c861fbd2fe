//! Property tests of the monitor's contracts.

mod support;

use monitor_core::reference::{error_bound, eval_f32};
use monitor_core::{LeSlice, Monitor, Path, Point, RadiusTable, SearchConfig, Status, StepInput};
use proptest::prelude::*;
use support::{Fixtures, ModelArrays, f32_bytes, sweeping_geometry};

const STEP: f32 = 0.01;
const K: usize = 10;

fn l1_model() -> ModelArrays {
    ModelArrays::l1_integrator(STEP, &[0.02, 0.04, 0.07, 0.1, 0.15, 0.25], sweeping_geometry())
}

fn point() -> impl Strategy<Value = Point> {
    (-2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y)| Point::new(x, y))
}

/// Whether the circle (sink, max(r, d)) clears every hazard by `c`, in f64.
fn clear_f64(sink: &Point, position: &Point, r: f32, hazards: &[Point], c: f64) -> bool {
    let d = |a: &Point, b: &Point| {
        (f64::from(a.x) - f64::from(b.x)).hypot(f64::from(a.y) - f64::from(b.y))
    };
    let reach = f64::from(r).max(d(position, sink));
    hazards.iter().all(|h| d(h, sink) > reach + c)
}

/// V of the L1 model, computed independently of the monitor: (|gx_q| + |gy_q|)·step.
fn l1_radius_oracle(
    table: &RadiusTable<'_>,
    sink: &Point,
    position: &Point,
    bound: f32,
) -> Option<f32> {
    let q = |x: f32| (x / STEP).round();
    let (gx, gy) = (q(sink.x - position.x), q(sink.y - position.y));
    if gx.abs() > 127.0 || gy.abs() > 127.0 {
        return None;
    }
    let v = f64::from(gx.abs() + gy.abs()) * f64::from(STEP) + f64::from(bound);
    let keys: Vec<f32> = table.keys.iter().collect();
    let i = keys.iter().position(|&k| f64::from(k) >= v)?;
    table.radii.get(i)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn lookup_obeys_theorem_1(
        steps in prop::collection::vec((0.001f32..10.0, 0.0f32..1.0), 1..40),
        start in -50.0f32..50.0, v in -100.0f32..500.0, bound in 0.0f32..1.0,
    ) {
        let mut key = start;
        let mut radius = 0.0f32;
        let (mut keys, mut radii) = (Vec::new(), Vec::new());
        for (dk, dr) in steps {
            key += dk;
            radius += dr;
            keys.push(key);
            radii.push(radius);
        }
        let (kb, rb) = (f32_bytes(&keys), f32_bytes(&radii));
        let table = RadiusTable::new(LeSlice::new(&kb), LeSlice::new(&rb));
        prop_assume!(table.validate().is_ok());
        let exact = f64::from(v) + f64::from(bound);
        let expected = keys.iter().position(|&k| f64::from(k) >= exact);
        let got = table.lookup(v, bound);
        prop_assert_eq!(got.map(|l| usize::from(l.index)), expected);
        if let (Some(level), Some(i)) = (got, expected) {
            prop_assert_eq!(level.radius.to_bits(), radii[i].to_bits());
        }
    }

    #[test]
    fn chosen_circle_never_touches_a_hazard_and_hold_is_forced(
        waypoints in prop::collection::vec(point(), 2..6),
        offset in (-0.05f32..0.05, -0.05f32..0.05),
        hazards in prop::collection::vec(point(), 0..24),
        steps in 1usize..4,
    ) {
        let owned = l1_model();
        let model = owned.view();
        let mut monitor: Monitor<'_, 8, K, 8> = Monitor::new(&model, SearchConfig { step: STEP, candidates: K as u16 }).unwrap();
        monitor.set_path(&waypoints).unwrap();
        let path: Path<8> = Path::new(&waypoints, |_| true).unwrap();
        let g = model.geometry;
        let c = f64::from(g.robot_radius + g.hazard_radius + g.safety_margin);
        let guard = f64::from(g.workspace_bound) / 65_536.0;
        let mut position = waypoints[0] + Point::new(offset.0, offset.1);
        let mut cursor = monitor_core::Cursor::default();
        for _ in 0..steps {
            let before = monitor.sink();
            let out = monitor.step(&StepInput { position, intrinsic: &[], hazards: &hazards });
            let d = out.decision;
            // Every candidate the monitor could have taken, judged in f64.
            let mut candidates = Vec::new();
            let mut cur = cursor;
            for _ in 0..K {
                let at_end = path.is_end(cur);
                cur = path.advance(cur, STEP);
                candidates.push(cur);
                if at_end { break; }
            }
            let safe_radius = |cur: &monitor_core::Cursor, clearance: f64| {
                let p = path.point_at(*cur);
                l1_radius_oracle(&model.table, &p, &position, model.v_error_bound)
                    .filter(|&r| clear_f64(&p, &position, r, &hazards, clearance))
            };
            match d.status {
                Status::Tracking => {
                    prop_assert!(clear_f64(&d.sink, &position, d.radius, &hazards, c), "chosen circle touches a hazard");
                    let best = candidates.iter().filter_map(|cur| safe_radius(cur, c + 2.0 * guard)).fold(0.0f32, f32::max);
                    prop_assert!(d.radius >= best, "a safe candidate with a larger radius was passed over");
                    cursor = *candidates.iter().find(|cur| path.point_at(**cur) == d.sink).unwrap();
                }
                Status::Hold => {
                    prop_assert_eq!(d.sink, before);
                    prop_assert!(candidates.iter().all(|cur| safe_radius(cur, c + 2.0 * guard).is_none()), "held although a candidate was safe");
                }
                Status::Reached => prop_assert!(path.is_end(cursor)),
                Status::Fault(reason) => prop_assert!(false, "unexpected fault {reason:?}"),
            }
            position += (d.sink - position) * 0.5;
        }
    }

    #[test]
    fn arbitrary_inputs_never_panic(
        pos in (any::<f32>(), any::<f32>()),
        intrinsic in prop::collection::vec(any::<f32>(), 0..16),
        hazards in prop::collection::vec((any::<f32>(), any::<f32>()), 0..8),
        waypoints in prop::collection::vec((-10.0f32..10.0, -10.0f32..10.0), 1..5),
    ) {
        let owned = ModelArrays::random_point(3);
        let model = owned.view();
        let mut monitor: Monitor<'_, 8, 49, 64> = Monitor::new(&model, SearchConfig { step: 0.01, candidates: 49 }).unwrap();
        let waypoints: Vec<Point> = waypoints.into_iter().map(|(x, y)| Point::new(x, y)).collect();
        monitor.set_path(&waypoints).unwrap();
        let hazards: Vec<Point> = hazards.into_iter().map(|(x, y)| Point::new(x, y)).collect();
        let before = monitor.sink();
        let out = monitor.step(&StepInput { position: Point::new(pos.0, pos.1), intrinsic: &intrinsic, hazards: &hazards });
        for a in out.decision.action.as_slice() {
            prop_assert!((-1.0..=1.0).contains(a));
        }
        if let Status::Fault(_) = out.decision.status {
            prop_assert!(out.decision.action.as_slice().iter().all(|&a| a == 0.0));
            prop_assert_eq!(monitor.sink(), before);
        }
    }

    #[test]
    fn int8_and_f32_agree_within_the_stated_bound(
        seed in 0u64..8,
        obs in prop::collection::vec(-1.0f32..1.0, 14),
    ) {
        let owned = ModelArrays::random_point(seed);
        let model = owned.view();
        for net in [&model.lyapunov, &model.policy] {
            let q: Vec<i8> = obs.iter().enumerate().map(|(i, &x)| model.scaling.quantize(i, x).unwrap()).collect();
            let u: Vec<f32> = obs.iter().enumerate().map(|(i, &x)| x * model.scaling.inv_step.get(i).unwrap()).collect();
            let mut partial = monitor_core::Partial::<64>::default();
            net.first_layer_partial(&q[2..], &mut partial);
            let mut scratch = monitor_core::Scratch::<64>::default();
            let mut out_q = [0.0f32; 2];
            net.eval_with_partial(&partial, [q[0], q[1]], &mut scratch, &mut out_q);
            // The pair evaluation equals the single one, bit for bit, in either slot.
            let other = [q[1], q[0]];
            let mut out_other = [0.0f32; 2];
            net.eval_with_partial(&partial, other, &mut scratch, &mut out_other);
            let mut pair_scratch: [monitor_core::Scratch<64>; 2] = Default::default();
            let (mut pair_q, mut pair_other) = ([0.0f32; 2], [0.0f32; 2]);
            let goals = [[q[0], q[1]], other];
            net.eval_pair_with_partial(&partial, goals, &mut pair_scratch, [&mut pair_q, &mut pair_other]);
            prop_assert_eq!(pair_q.map(f32::to_bits), out_q.map(f32::to_bits));
            prop_assert_eq!(pair_other.map(f32::to_bits), out_other.map(f32::to_bits));
            let (mut a, mut b, mut out_f) = ([0.0f32; 64], [0.0f32; 64], [0.0f32; 2]);
            eval_f32(net, &u, &mut a, &mut b, &mut out_f);
            let (mut ea, mut eb) = ([0.0f32; 64], [0.0f32; 64]);
            let bound = error_bound(net, &mut ea, &mut eb, false);
            // Hidden activations that saturate void the bound; the builder keeps them rare.
            let saturated = hidden_saturates(net, &u, &mut a, &mut b);
            for (yq, yf) in out_q.iter().zip(&out_f).take(net.outputs()) {
                let slack = 1e-4 * yf.abs().max(1.0);
                prop_assert!(saturated || (yq - yf).abs() <= bound + slack, "|{yq} - {yf}| > {bound}");
            }
        }
    }
}

fn hidden_saturates(net: &monitor_core::QMlp<'_>, u: &[f32], a: &mut [f32], b: &mut [f32]) -> bool {
    let mut sub = net.clone();
    while sub.layers.len() > 1 {
        sub.layers.pop();
        let mut out = [0.0f32; 64];
        // Evaluate the prefix with its last layer treated as the output.
        let mut prefix = sub.clone();
        let Some(last) = prefix.layers.last_mut() else {
            continue;
        };
        let (monitor_core::LayerOutput::Requantize { output_scale, .. }, width) =
            (last.output, usize::from(last.outputs))
        else {
            continue;
        };
        last.output = monitor_core::LayerOutput::Linear;
        eval_f32(&prefix, u, a, b, &mut out);
        if out.iter().take(width).any(|&z| z / output_scale > 126.5) {
            return true;
        }
    }
    false
}

/// The int8 network evaluated the obvious way, from the owned arrays.
fn naive_int8(net: &model_bundle::NetArrays, x: &[i8]) -> Vec<f32> {
    let mut act: Vec<i64> = x.iter().map(|&v| i64::from(v)).collect();
    for layer in &net.0 {
        let (n, m) = (usize::from(layer.inputs), usize::from(layer.outputs));
        let bias = |o: usize| {
            i64::from(i32::from_le_bytes(layer.bias[4 * o..4 * o + 4].try_into().unwrap()))
        };
        let acc: Vec<i64> = (0..m)
            .map(|o| {
                bias(o)
                    + (0..n)
                        .map(|i| i64::from(layer.weights[o * n + i] as i8) * act[i])
                        .sum::<i64>()
            })
            .collect();
        match &layer.requant {
            Some((_, mult, shift)) => {
                act = acc
                    .iter()
                    .enumerate()
                    .map(|(o, &a)| {
                        let c = if mult.len() == 4 { 0 } else { o };
                        let mv = i64::from(i32::from_le_bytes(
                            mult[4 * c..4 * c + 4].try_into().unwrap(),
                        ));
                        let s = u32::from(shift[if shift.len() == 1 { 0 } else { o }]);
                        let p = i128::from(a) * i128::from(mv);
                        let half = 1i128 << (s - 1);
                        let r = if p >= 0 { (p + half) >> s } else { -((-p + half) >> s) };
                        r.clamp(0, 127) as i64
                    })
                    .collect();
            }
            None => {
                let ws = |o: usize| {
                    let c = if layer.weight_scale.len() == 4 { 0 } else { o };
                    f32::from_le_bytes(layer.weight_scale[4 * c..4 * c + 4].try_into().unwrap())
                };
                return acc
                    .iter()
                    .enumerate()
                    .map(|(o, &a)| a as i32 as f32 * (layer.input_scale * ws(o)))
                    .collect();
            }
        }
    }
    Vec::new()
}

proptest! {
    #[test]
    fn shared_first_layer_is_bit_identical_to_the_naive_evaluation(
        seed in 0u64..16,
        x in prop::collection::vec(-127i8..=127, 14),
    ) {
        let owned = ModelArrays::random_point(seed);
        let model = owned.view();
        for (net, owned_net) in [(&model.lyapunov, &owned.lyapunov), (&model.policy, &owned.policy)] {
            let mut partial = monitor_core::Partial::<64>::default();
            net.first_layer_partial(&x[2..], &mut partial);
            let mut scratch = monitor_core::Scratch::<64>::default();
            let mut out = [0.0f32; 2];
            net.eval_with_partial(&partial, [x[0], x[1]], &mut scratch, &mut out);
            let expected = naive_int8(owned_net, &x);
            for (a, b) in out.iter().zip(&expected) {
                prop_assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4096, ..ProptestConfig::default() })]

    /// The 32-bit requantization path equals the 64-bit rule on every input.
    #[test]
    fn relu_requantize_equals_the_clamped_64_bit_rounding(
        acc in prop_oneof![any::<i32>(), -100_000i32..100_000],
        m in (1i32 << 30)..=i32::MAX,
        shift in 1u8..=62,
    ) {
        use monitor_core::requant::{relu_requantize, scale_round};
        let expected = scale_round(acc, m, shift).clamp(0, 127) as i8;
        prop_assert_eq!(relu_requantize(acc, m, shift), expected);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Two candidates evaluated in one pass over the weights
    /// (`eval_pair_with_partial`, `kernel::matvec2_i8`) equal the two
    /// evaluations one after the other, bit for bit, on random shapes.
    #[test]
    fn paired_evaluation_equals_two_sequential_ones(
        seed in any::<u64>(),
        intrinsic in 1usize..20,
        hidden in prop::collection::vec(1usize..=70, 1..=3),
        outputs in 1usize..=3,
        goals in prop::array::uniform2(prop::array::uniform2(any::<i8>())),
    ) {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut widths = vec![2 + intrinsic];
        widths.extend(&hidden);
        widths.push(outputs);
        let owned = support::random_net(&widths, &mut rng);
        let net = owned.view();
        prop_assert!(net.validate().is_ok());
        let x: Vec<i8> = (0..intrinsic).map(|_| rand::Rng::random(&mut rng)).collect();
        let mut partial = monitor_core::Partial::<70>::default();
        net.first_layer_partial(&x, &mut partial);
        let mut expected = [[0.0f32; 3]; 2];
        for (goal, out) in goals.iter().zip(&mut expected) {
            let mut scratch = monitor_core::Scratch::<70>::default();
            net.eval_with_partial(&partial, *goal, &mut scratch, &mut out[..outputs]);
        }
        let mut scratch: [monitor_core::Scratch<70>; 2] = Default::default();
        let mut got = [[0.0f32; 3]; 2];
        let [g0, g1] = &mut got;
        net.eval_pair_with_partial(&partial, goals, &mut scratch, [&mut g0[..outputs], &mut g1[..outputs]]);
        prop_assert_eq!(got.map(|o| o.map(f32::to_bits)), expected.map(|o| o.map(f32::to_bits)));
    }
}
