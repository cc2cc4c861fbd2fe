//! The E2E controller as the baselines run it: trained among hazards, loaded as a policy of the
//! right width, and refused when it was trained without them.

use host_trainer::artifact::{Artifact, Provenance};
use host_trainer::baseline::MlpPolicy;
use host_trainer::config::{Algo, HazardTask, TrainConfig};
use host_trainer::evaluate::{ObsBox, stack};
use host_trainer::train::Trainer;
use sim_harness::baseline::{BaselineConfig, Guidance, evaluate};
use sim_harness::map::Level;
use sim_harness::robot::RobotKind;

fn artifact(config: &TrainConfig) -> Artifact {
    let trainer = Trainer::new(config.clone()).unwrap();
    let policy = trainer.agent.export_actor();
    let width = policy.inputs();
    Artifact {
        policy,
        v: None,
        obs_box: ObsBox::of(&stack(&[vec![0.0; width]])),
        provenance: Provenance {
            robot: config.robot,
            algo: "td3".into(),
            seed: config.seed,
            steps: 0,
            git_commit: String::new(),
            sink: Vec::new(),
            abs_v_sink: None,
            reach: None,
            lyapunov: None,
            config: config.to_toml(),
        },
    }
}

fn hazard_config() -> TrainConfig {
    let mut c = TrainConfig::defaults(RobotKind::Sweeping, Algo::Td3);
    c.hazards = Some(HazardTask { level: 1, penalty: 0.01, collision_ends: false });
    c
}

#[test]
fn hazard_task_needs_td3() {
    let mut c = hazard_config();
    c.algo = Algo::Colearn;
    let err = c.validate().unwrap_err().to_string();
    assert!(err.contains("hazards"), "{err}");
}

#[test]
fn a_hazard_free_policy_is_refused() {
    let model = artifact(&TrainConfig::defaults(RobotKind::Sweeping, Algo::Td3));
    let err = MlpPolicy::of(&model).unwrap_err().to_string();
    assert!(err.contains("2 inputs") && err.contains("hazards"), "{err}");
}

#[test]
fn a_hazard_policy_runs_both_baselines_reproducibly() {
    let policy = MlpPolicy::of(&artifact(&hazard_config())).unwrap();
    let config = |guidance| BaselineConfig::new(RobotKind::Sweeping, Level::ONE, guidance);
    for guidance in [Guidance::Goal, Guidance::Waypoints] {
        let a = evaluate(&policy, &config(guidance), 3, 0);
        assert_eq!(a, evaluate(&policy, &config(guidance), 3, 0));
        assert!(a.iter().all(|r| r.steps > 0), "{a:?}");
    }
}
