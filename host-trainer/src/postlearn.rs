//! Post-learning: V and the Lyapunov-Q fitted to a frozen controller, the comparison of
//! Table III (Chang et al.'s setting: the controller does not adapt to V).
//!
//! The data are transitions of the deterministic controller with the training goal
//! distribution; V trains on exactly the loss and network shape of co-learning, with the
//! same input scaling rule (statistics of the data).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_harness::robot::RobotKind;

use crate::env::{EnvSettings, GoalEnv};
use crate::evaluate::{Rollouts, collect};
use crate::export::robot::RobotSpec;
use crate::lyapunov::{GoalFloor, RiskMargins, Tnlf, TnlfShape};
use crate::nn::{Matrix, Mlp};
use crate::norm::ObsNorm;
use crate::quantize::state_box::StateBox;
use crate::v_function::VFunction;

/// Settings of a post-learning fit.
#[derive(Debug, Clone, PartialEq)]
pub struct PostLearnConfig {
    /// The robot.
    pub robot: RobotKind,
    /// Environment of the data.
    pub env: EnvSettings,
    /// Transitions collected.
    pub transitions: usize,
    /// V and Lyapunov-Q updates.
    pub updates: usize,
    /// Minibatch size.
    pub batch_size: usize,
    /// Hidden widths of V and the Lyapunov-Q.
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f32,
    /// Hinge margins.
    pub margins: RiskMargins,
    /// Weight and count of the rest-state term ([`crate::lyapunov`]).
    pub rest: (f32, usize),
    /// Observation columns V ignores.
    pub blind: Vec<usize>,
    /// Slope of the goal floor over the data's box (none: no floor), V per metre.
    pub floor_slope: Option<f32>,
    /// Slope of V's cone form (none: V is the network's output), V per metre.
    pub cone_slope: Option<f32>,
    /// Seed of the data and the initialisation.
    pub seed: u64,
}

/// The fitted V on raw observations (`V(s_o) = 0` folded in) and the raw sink.
#[derive(Debug, Clone, PartialEq)]
pub struct PostLearned {
    /// V as saved.
    pub v: VFunction,
    /// The raw sink observation.
    pub sink: Vec<f32>,
    /// Mean batch satisfaction over the last 10 % of updates.
    pub final_batch_satisfied: f32,
}

/// Fits V and the Lyapunov-Q to `policy` (raw observations in).
///
/// # Panics
/// With both a goal floor and a cone slope ([`Tnlf::with_floor`]).
pub fn post_learn(policy: &Mlp, config: &PostLearnConfig) -> PostLearned {
    let data = collect(policy, config.robot, config.env, config.transitions, config.seed);
    let env = GoalEnv::new(config.robot, config.env);
    let sink: Vec<f32> = env.sink_obs().iter().map(|&x| x as f32).collect();
    let norm = ObsNorm::fit(&data.obs.data, data.obs.cols);
    let shape = TnlfShape {
        obs_dim: env.obs_dim(),
        action_dim: env.action_dim(),
        hidden: config.hidden.clone(),
        lr: config.lr,
        clip: 10.0,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    rng.set_stream(0x9057);
    let rest = env.rest_obs(config.rest.1, config.seed);
    let mut tnlf = Tnlf::new(&shape, &sink, &norm, config.margins, &mut rng)
        .with_rest(&rest, config.rest.0, &norm)
        .with_blind_inputs(&config.blind);
    if let Some(slope) = config.cone_slope {
        tnlf = tnlf.with_cone(slope);
    }
    if let Some(slope) = config.floor_slope {
        tnlf = tnlf.with_floor(floor_over(&data.obs, config.robot, slope, &mut rng), &norm);
    }
    let (nobs, nnext) = (norm.apply(&data.obs), norm.apply(&data.next_obs));
    let tail = (config.updates / 10).max(1);
    let mut sat = 0.0f32;
    for k in 0..config.updates {
        let idx: Vec<usize> = (0..config.batch_size)
            .map(|_| rand::Rng::random_range(&mut rng, 0..data.obs.rows))
            .collect();
        let stats = tnlf.update(&rows(&nobs, &idx), &rows(&data.action, &idx), &rows(&nnext, &idx));
        if k + tail >= config.updates {
            sat += stats.risk.satisfied;
        }
        tnlf.polyak(0.005);
    }
    PostLearned { v: tnlf.export_v(&norm), sink, final_batch_satisfied: sat / tail as f32 }
}

/// Box states drawn once for the goal floor.
const FLOOR_POOL: usize = 16_384;

/// The goal floor over the box the certification will use, widened twice as much beyond the
/// visited range: the data here and the certificate's measurement are different rollouts.
fn floor_over(obs: &Matrix, robot: RobotKind, slope: f32, rng: &mut ChaCha8Rng) -> GoalFloor {
    let spec = RobotSpec::new(robot);
    let state_box = StateBox::from_states(obs, spec.goal_half_width, 2.0 * spec.margin)
        .expect("rollouts are non-empty and finite");
    GoalFloor { pool: state_box.sample_matrix(rng, FLOOR_POOL), slope, batch: 256 }
}

/// Rows `idx` of `m`.
fn rows(m: &Matrix, idx: &[usize]) -> Matrix {
    let mut data = Vec::with_capacity(idx.len() * m.cols);
    for &i in idx {
        data.extend_from_slice(m.row(i));
    }
    Matrix::from_rows(idx.len(), m.cols, data)
}

/// The data a post-learn fit would see, for inspection.
pub fn rollouts(policy: &Mlp, config: &PostLearnConfig) -> Rollouts {
    collect(policy, config.robot, config.env, config.transitions, config.seed)
}
