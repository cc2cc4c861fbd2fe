//! Seeded smoke training of the sweeping robot with PPO: the reach rate must really improve,
//! the log must have TD3's rows, the same seed must give the same policy, and a checkpoint must
//! resume.

use host_trainer::config::{Algo, TrainConfig};
use host_trainer::env::EnvSettings;
use host_trainer::evaluate::reach_rate;
use host_trainer::log::{HEADER, MetricLog, read_columns};
use host_trainer::ppo::PpoTrainer;
use sim_harness::robot::RobotKind;

fn config(steps: usize) -> TrainConfig {
    let mut c = TrainConfig::defaults(RobotKind::Sweeping, Algo::Ppo);
    c.steps = steps;
    c.log_every = 5_000;
    c.seed = 7;
    c
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ht-ppo-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let _ = std::fs::remove_file(dir.join("train.csv"));
    dir
}

#[test]
fn sweeping_ppo_improves_reach() {
    let c = config(20_000);
    let env = EnvSettings::from_config(&c);
    let mut t = PpoTrainer::new(c.clone()).unwrap();
    let before = reach_rate(&t.agent.export_actor(), c.robot, env, 100, 99);
    let log_path = scratch("smoke").join("train.csv");
    let mut log = MetricLog::append(&log_path).unwrap();
    t.run(&mut log, None, &mut |_, _| {}).unwrap();
    let after = reach_rate(&t.agent.export_actor(), c.robot, env, 100, 99);
    eprintln!("reach {before:?} -> {after:?}");
    assert!(after.reach_rate > before.reach_rate + 0.5, "reach {before:?} -> {after:?}");

    let text = std::fs::read_to_string(&log_path).unwrap();
    assert_eq!(text.lines().next(), Some(HEADER), "TD3's columns");
    let rows = read_columns(&log_path, "env_steps", "eval_reach").unwrap();
    assert_eq!(rows.len(), 5, "a row at 0 and every 5000 steps: {rows:?}");
}

#[test]
fn the_seed_decides_the_run_and_a_checkpoint_resumes() {
    let dir = scratch("repeat");
    let run = |steps: usize| {
        let mut t = PpoTrainer::new(config(steps)).unwrap();
        let mut log = MetricLog::append(&dir.join("train.csv")).unwrap();
        t.run(&mut log, Some(&dir.join("checkpoint.bin")), &mut |_, _| {}).unwrap();
        t
    };
    let (a, b) = (run(6_000), run(6_000));
    assert!(b.updates > 0, "two rollouts and part of a third");
    assert_eq!(a.agent.actor, b.agent.actor, "same seed, same policy");
    assert_eq!(a.agent.log_std, b.agent.log_std);

    let mut resumed = PpoTrainer::load(&dir.join("checkpoint.bin")).unwrap();
    assert_eq!(resumed.env_steps, 6_000);
    assert_eq!(resumed.agent.actor, b.agent.actor, "the checkpoint holds the networks");
    resumed.config.steps = 8_000;
    let mut log = MetricLog::append(&dir.join("train.csv")).unwrap();
    resumed.run(&mut log, None, &mut |_, _| {}).unwrap();
    assert_eq!(resumed.env_steps, 8_000);
    assert!(resumed.updates > b.updates, "the resumed run updates again");
}
