//! Seeded smoke training of the sweeping robot: co-learning must really improve the controller
//! and give a V that holds on most of its transitions.

use host_trainer::config::{Algo, TrainConfig};
use host_trainer::env::EnvSettings;
use host_trainer::evaluate::{collect, lyapunov_quality, reach_rate};
use host_trainer::log::{MetricLog, read_columns};
use host_trainer::train::Trainer;
use sim_harness::robot::RobotKind;

#[test]
fn sweeping_colearning_improves_reach_and_lyapunov() {
    let mut c = TrainConfig::defaults(RobotKind::Sweeping, Algo::Colearn);
    c.steps = 12_000;
    c.start_steps = 500;
    c.batch_size = 64;
    c.log_every = 2_000;
    c.seed = 7;
    let env = EnvSettings::from_config(&c);
    let mut t = Trainer::new(c.clone()).unwrap();
    let before = reach_rate(&t.agent.export_actor(), c.robot, env, 100, 99);

    let dir = std::env::temp_dir().join(format!("ht-smoke-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log_path = dir.join("train.csv");
    let _ = std::fs::remove_file(&log_path);
    let mut log = MetricLog::append(&log_path).unwrap();
    t.run(&mut log, None, &mut |_, _| {}).unwrap();

    let after = reach_rate(&t.agent.export_actor(), c.robot, env, 100, 99);
    eprintln!("reach {before:?} -> {after:?}");
    assert!(after.reach_rate > before.reach_rate + 0.3, "reach {before:?} -> {after:?}");

    let v = t.agent.tnlf.as_ref().unwrap().export_v(&t.agent.norm);
    let data = collect(&t.agent.export_actor(), c.robot, env, 5_000, 5);
    let q = lyapunov_quality(&v, &data, t.sink());
    eprintln!("{q:?}");
    assert!(q.satisfied >= 0.85, "{q:?}");
    assert!(q.abs_v_sink < 1e-3, "{q:?}");

    let rows = read_columns(&log_path, "env_steps", "lyap_satisfied").unwrap();
    assert_eq!(rows.len(), 7, "a row at 0 and every 2000 steps: {rows:?}");
}
