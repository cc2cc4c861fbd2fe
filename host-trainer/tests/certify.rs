//! The whole export: quantize, bound, table, check, bundle, report.

use host_trainer::export::report::{summary_markdown, table_csv};
use host_trainer::export::robot::{RobotSpec, sweeping_exact};
use host_trainer::export::{Certified, ExportConfig, export_bundle};
use host_trainer::nn::{Activation, Mlp};
use host_trainer::quantize::state_box::StateBox;
use host_trainer::radius::TableConfig;
use host_trainer::v_function::VFunction;
use model_bundle::{OwnedBundle, OwnedProvenance};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_harness::robot::RobotKind;

fn small() -> ExportConfig {
    ExportConfig {
        table: TableConfig { keys: 32, starts: 256, ..TableConfig::default() },
        error_samples: 100_000,
        check_samples: 100_000,
        ..ExportConfig::default()
    }
}

/// The exact sweeping model exported over its goal box.
fn export_sweeping(config: &ExportConfig) -> Certified {
    let spec = RobotSpec::new(RobotKind::Sweeping);
    let (v, pi) = sweeping_exact();
    let g = spec.goal_half_width;
    let bx = StateBox::new(vec![-g, -g], vec![g, g]).expect("box");
    let calib = bx.sample_matrix(&mut ChaCha8Rng::seed_from_u64(1), 1000);
    export_bundle(&v, &pi, &[0.0; 2], &calib, bx, spec.geometry, config).expect("export")
}

#[test]
fn sweeping_export_round_trips_through_the_bundle() {
    let spec = RobotSpec::new(RobotKind::Sweeping);
    let c = export_sweeping(&small());
    assert_eq!(c.checks.iter().map(|k| k.violations + k.bound_misses).sum::<usize>(), 0);
    assert!(c.arrays.v_error_bound > 0.0 && c.arrays.v_error_bound < 0.01);
    let names = spec.observation_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let bundle =
        OwnedBundle::new(spec.robot_id(), &names, OwnedProvenance::default(), c.arrays.clone());
    let bytes = bundle.encode().expect("encodes");
    assert_eq!(OwnedBundle::decode(&bytes).expect("decodes"), bundle);
    assert_eq!(table_csv(&c).lines().count(), 33);
    let md = summary_markdown(&c, "sweeping", "test");
    let check = md.split("## Independent check").nth(1).expect("the check section");
    let rows: Vec<usize> =
        check.lines().filter(|l| l.starts_with('|')).map(|l| l.matches('|').count()).collect();
    assert!(rows.len() == 3 && rows.iter().all(|&n| n == rows[0]), "columns per row {rows:?}");
}

#[test]
fn point_shaped_random_net_has_no_violation() {
    let spec = RobotSpec::new(RobotKind::Point);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let v = Mlp::new(&[14, 64, 64, 1], Activation::Relu, Activation::Identity, &mut rng);
    let pi = Mlp::new(&[14, 64, 64, 2], Activation::Relu, Activation::Tanh, &mut rng);
    let mut min = vec![0.0f32, 0.0];
    let mut max = vec![0.0f32, 0.0];
    for i in 0..12 {
        min.push(-1.0 - 0.1 * i as f32);
        max.push(1.0 + 0.2 * i as f32);
    }
    let bx = StateBox::from_ranges(&min, &max, spec.goal_half_width, spec.margin).expect("box");
    let calib = bx.sample_matrix(&mut rng, 5000);
    // No sink: the adaptive draws centre on the box.
    let v = VFunction::network(v);
    let c = export_bundle(&v, &pi, &[], &calib, bx, spec.geometry, &small()).expect("export");
    let accepted: usize = c.checks.iter().map(|k| k.accepted).sum();
    assert!(accepted > 10_000, "only {accepted} states inside the level sets");
    let violations: usize = c.checks.iter().map(|k| k.violations + k.bound_misses).sum();
    assert_eq!(violations, 0, "{}", table_csv(&c));
    assert!(c.table.radii.windows(2).all(|w| w[1] >= w[0]));
}

/// A what-if bound below the measured error is stored as given, the report
/// calls it uncertified, and the independent check finds it exceeded.
#[test]
fn a_what_if_bound_below_the_error_is_stored_and_refuted() {
    let c = export_sweeping(&ExportConfig { what_if_bound: Some(1e-5), ..small() });
    assert_eq!(c.arrays.v_error_bound, 1e-5);
    assert!(c.box_error.v_max > 1e-5, "the sweeping V_q errs by more: {}", c.box_error.v_max);
    assert!(c.checks.iter().map(|k| k.bound_misses).sum::<usize>() > 0, "{}", table_csv(&c));
    assert!(summary_markdown(&c, "sweeping", "test").contains("uncertified"));
}
