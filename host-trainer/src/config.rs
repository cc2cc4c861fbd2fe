//! Training configuration: per-robot defaults, TOML files, validation.
//!
//! Every run is fully described by one [`TrainConfig`]; the CLI starts from
//! [`TrainConfig::defaults`] (or a TOML file) and overrides single fields. The config is written
//! next to the run's outputs so that a result names everything that produced it.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sim_harness::robot::RobotKind;

use crate::error::{Result, TrainError};
use crate::export::robot::RobotSpec;
use crate::ppo::PpoConfig;

/// Which learner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Algorithm 1: DDPG/TD3 co-learned with the Twin Neural Lyapunov Function.
    Colearn,
    /// Plain TD3, the baseline of the training-curve figure (no V, no Lyapunov-Q).
    Td3,
    /// PPO with the clipped surrogate, the on-policy baseline of the figure ([`crate::ppo`]).
    Ppo,
}

impl Algo {
    /// Lower-case name, as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Colearn => "colearn",
            Algo::Td3 => "td3",
            Algo::Ppo => "ppo",
        }
    }
}

/// How goals are drawn around the robot (see [`crate::env::GoalSampler`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GoalConfig {
    /// Probability that a goal is near (distance from `near` rather than from `far`).
    pub near_fraction: f64,
    /// Distance range of near goals, metres: the monitor's sink regime.
    pub near: [f64; 2],
    /// Distance range of far goals, metres.
    pub far: [f64; 2],
    /// Probability that, on arrival, the next goal is drawn around the robot as it is (moving)
    /// instead of resetting it at rest.
    pub chain_prob: f64,
    /// Steps after which an episode is truncated (bootstrapped, not terminal).
    pub max_episode_steps: usize,
    /// Arrival radius, metres (none: the robot's goal tolerance). The monitor holds the robot
    /// on a sink, so how closely the policy settles there bounds the smallest circle it gets.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Longest step, metres, over which the robot's centre may move on the arriving step
    /// (none: any speed). A policy that passes through the goal at speed circles a held
    /// sink; one that must arrive nearly at rest learns to stop on it.
    #[serde(default)]
    pub arrival_step: Option<f64>,
}

impl GoalConfig {
    /// The arrival radius for `robot`.
    pub fn tolerance_for(&self, robot: RobotKind) -> f64 {
        self.tolerance.unwrap_or(robot.geometry().goal_tolerance)
    }
}

/// Training among hazards, for the E2E baseline: every episode runs in a fresh seeded map of
/// `level`, from a free start to a free goal drawn around it (`crate::env`), and the
/// observation carries the nearest hazards (`sim_harness::baseline::observe`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HazardTask {
    /// Map level, 1 to 3.
    pub level: u8,
    /// Reward subtracted on every step that ends with the robot's centre in a hazard (the
    /// authors' C = 0.01).
    pub penalty: f64,
    /// A collision ends the episode, as in the evaluation (terminal: no bootstrapping); the
    /// authors' runs go on through the hazard.
    pub collision_ends: bool,
}

impl HazardTask {
    /// The map level; a number outside 1–3, which [`TrainConfig::validate`] rejects, is clamped.
    pub fn level(&self) -> sim_harness::map::Level {
        let n = self.level.clamp(1, 3);
        sim_harness::map::Level::new(n).unwrap_or(sim_harness::map::Level::ONE)
    }
}

/// Every setting of one training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The robot.
    pub robot: RobotKind,
    /// The learner.
    pub algo: Algo,
    /// Environment steps (transitions) in total, over all parallel environments.
    pub steps: usize,
    /// Seed of every random draw of the run.
    pub seed: u64,
    /// Environments stepped together.
    pub num_envs: usize,
    /// Hidden widths of the policy and the critics.
    pub hidden: Vec<usize>,
    /// Hidden widths of V and the Lyapunov-Q.
    pub lyap_hidden: Vec<usize>,
    /// Minibatch size of every update.
    pub batch_size: usize,
    /// Gradient updates per environment step (fractions accumulate).
    pub update_ratio: f64,
    /// Replay capacity, transitions.
    pub buffer_size: usize,
    /// Uniform-random actions before the policy acts (also the data of the input statistics).
    pub start_steps: usize,
    /// Adam learning rate of the policy.
    pub lr_actor: f32,
    /// Adam learning rate of the critics.
    pub lr_critic: f32,
    /// Adam learning rate of V and the Lyapunov-Q.
    pub lr_lyap: f32,
    /// Global gradient-norm clip of every network (0 disables).
    pub grad_clip: f32,
    /// Discount.
    pub gamma: f32,
    /// Polyak rate of the target networks.
    pub tau: f32,
    /// Standard deviation of the Gaussian exploration noise on actions.
    pub expl_noise: f64,
    /// TD3: the target is the minimum of two critics.
    pub twin_critics: bool,
    /// TD3: the policy and the targets update once every this many critic updates.
    pub policy_delay: usize,
    /// TD3: standard deviation of the target-policy smoothing noise (0 disables).
    pub target_noise: f32,
    /// TD3: clip of the target-policy smoothing noise.
    pub target_noise_clip: f32,
    /// Weight α of the Lyapunov-Q in the policy loss (Eq. 7).
    pub alpha: f32,
    /// Switch α on only once the batch-mean Q is above zero (the authors' gate).
    pub alpha_gate: bool,
    /// The policy loss reads the target critics, as Algorithm 1 writes it (TD3 reads the online
    /// critic).
    pub actor_target_critics: bool,
    /// Margin of the decrease hinge: relu(V(s′) − V(s) + margin).
    pub lyap_margin: f32,
    /// Margin of the positivity hinge: relu(margin − V(s)), on s and s′.
    pub lyap_pos_margin: f32,
    /// Weight of `V̂(r)²` over rest states `r` of random headings (0: the sink `s_o` alone; absent
    /// in configs older than the term).
    #[serde(default)]
    pub lyap_rest_weight: f32,
    /// Rest states of that term.
    #[serde(default)]
    pub lyap_rest_states: usize,
    /// Observation entries V ignores: a sensor (`"accelerometer"`) or one entry of it
    /// (`"gyro.0"`), named as in the bundle's observation layout ([`crate::lyapunov`]).
    #[serde(default)]
    pub lyap_blind: Vec<String>,
    /// V and the Lyapunov-Q train on the newest this many transitions (0: the whole replay, as
    /// the critics). Table III certifies the current policy, whose transitions the old
    /// policies' crowd out of a million-transition buffer.
    #[serde(default)]
    pub lyap_window: usize,
    /// Reward per metre of progress towards the goal (Eq. 10 scaled).
    pub progress_scale: f64,
    /// Reward on arrival.
    pub arrival_bonus: f64,
    /// The goal distribution (without `hazards`).
    pub goals: GoalConfig,
    /// Train among hazards (E2E); absent: the hazard-free goal task.
    #[serde(default)]
    pub hazards: Option<HazardTask>,
    /// Environment steps between two CSV log rows.
    pub log_every: usize,
    /// Environment steps between two checkpoints (0: only at the end).
    pub checkpoint_every: usize,
    /// PPO's settings (absent in configs older than PPO: the defaults). Besides these and the
    /// run's own fields (robot, steps, seed, logging), PPO reads `num_envs`, `hidden`, `gamma`,
    /// `start_steps` (the warm-up of the input scaling only) and the environment's settings;
    /// none of the replay, critic or Lyapunov fields.
    #[serde(default)]
    pub ppo: PpoConfig,
}

impl TrainConfig {
    /// The settings used for `robot`'s results (README and `results/training.md` justify them).
    pub fn defaults(robot: RobotKind, algo: Algo) -> TrainConfig {
        let base = TrainConfig {
            robot,
            algo,
            steps: 100_000,
            seed: 0,
            num_envs: 4,
            hidden: vec![64, 64],
            lyap_hidden: vec![64, 64],
            batch_size: 256,
            update_ratio: 1.0,
            buffer_size: 1_000_000,
            start_steps: 5_000,
            lr_actor: 1e-3,
            lr_critic: 1e-3,
            lr_lyap: 1e-3,
            grad_clip: 10.0,
            gamma: 0.99,
            tau: 0.005,
            expl_noise: 0.2,
            twin_critics: true,
            policy_delay: 2,
            target_noise: 0.2,
            target_noise_clip: 0.5,
            alpha: 1.0,
            alpha_gate: true,
            actor_target_critics: false,
            lyap_margin: 0.01,
            lyap_pos_margin: 0.01,
            lyap_rest_weight: 1.0,
            lyap_rest_states: 64,
            lyap_blind: Vec::new(),
            lyap_window: 0,
            progress_scale: 10.0,
            arrival_bonus: 20.0,
            goals: GoalConfig {
                near_fraction: 0.5,
                near: [0.35, 1.0],
                far: [1.0, 3.0],
                chain_prob: 0.5,
                max_episode_steps: 400,
                tolerance: None,
                arrival_step: None,
            },
            hazards: None,
            log_every: 2_000,
            checkpoint_every: 0,
            ppo: PpoConfig::default(),
        };
        match robot {
            RobotKind::Sweeping => TrainConfig {
                steps: 20_000,
                hidden: vec![32, 32],
                batch_size: 128,
                start_steps: 1_000,
                goals: GoalConfig {
                    near_fraction: 0.5,
                    near: [0.12, 0.5],
                    far: [0.5, 2.0],
                    chain_prob: 0.5,
                    max_episode_steps: 400,
                    tolerance: None,
                    arrival_step: None,
                },
                log_every: 1_000,
                ..base
            },
            RobotKind::Point => TrainConfig {
                steps: 60_000,
                alpha: 0.2,
                lyap_blind: names(&[
                    "accelerometer",
                    "gyro.0",
                    "gyro.1",
                    "magnetometer.2",
                    "velocimeter.2",
                ]),
                ..base
            },
            RobotKind::Car => TrainConfig {
                lyap_blind: names(&[
                    "accelerometer",
                    "ballquat",
                    "magnetometer.2",
                    "velocimeter.2",
                ]),
                steps: 300_000,
                hidden: vec![128, 128],
                lyap_hidden: vec![128, 128],
                goals: GoalConfig { max_episode_steps: 600, ..base.goals },
                ..base
            },
        }
    }

    /// Reads a TOML file; fields it leaves out come from the defaults of its `robot` and `algo`.
    ///
    /// # Errors
    /// [`TrainError::Io`] or [`TrainError::Config`] naming the file, or [`TrainError::Invalid`].
    pub fn from_toml_file(path: &Path) -> Result<TrainConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
        let bad = |source| TrainError::Config { path: path.into(), source: Box::new(source) };
        let table: toml::Table = toml::from_str(&text).map_err(bad)?;
        let head: Head = toml::from_str(&text).map_err(bad)?;
        let mut merged = toml::Table::try_from(TrainConfig::defaults(head.robot, head.algo))
            .expect("a config always serialises to a table");
        merge(&mut merged, table);
        let config: TrainConfig = merged.try_into().map_err(bad)?;
        config.validate()?;
        Ok(config)
    }

    /// The config as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    /// Checks the ranges that the trainer relies on.
    ///
    /// # Errors
    /// [`TrainError::Invalid`] naming the first bad setting.
    pub fn validate(&self) -> Result<()> {
        let check = |ok: bool, name: &'static str, value: String, why: &'static str| {
            if ok { Ok(()) } else { Err(TrainError::Invalid { name, value, why }) }
        };
        check(self.num_envs >= 1, "num_envs", self.num_envs.to_string(), "at least 1")?;
        check(self.batch_size >= 1, "batch_size", self.batch_size.to_string(), "at least 1")?;
        check(self.policy_delay >= 1, "policy_delay", self.policy_delay.to_string(), "at least 1")?;
        check(
            self.buffer_size >= self.batch_size,
            "buffer_size",
            self.buffer_size.to_string(),
            "at least batch_size",
        )?;
        check(
            self.update_ratio >= 0.0,
            "update_ratio",
            self.update_ratio.to_string(),
            "non-negative",
        )?;
        check(self.tau > 0.0 && self.tau <= 1.0, "tau", self.tau.to_string(), "in (0, 1]")?;
        check(self.log_every >= 1, "log_every", self.log_every.to_string(), "at least 1")?;
        check(
            self.lyap_rest_weight >= 0.0 && self.lyap_rest_weight.is_finite(),
            "lyap_rest_weight",
            self.lyap_rest_weight.to_string(),
            "finite and non-negative",
        )?;
        let g = &self.goals;
        let tol = g.tolerance_for(self.robot);
        check(
            g.near[0] > tol && g.near[0] <= g.near[1] && g.far[0] <= g.far[1],
            "goals",
            format!("{:?} {:?}", g.near, g.far),
            "ranges ordered and beyond the goal tolerance",
        )?;
        check(
            g.arrival_step.is_none_or(|s| s > 0.0 && s.is_finite()),
            "goals.arrival_step",
            format!("{:?}", g.arrival_step),
            "positive and finite",
        )?;
        check(
            (0.0..=1.0).contains(&g.near_fraction) && (0.0..=1.0).contains(&g.chain_prob),
            "goals",
            format!("near_fraction {} chain_prob {}", g.near_fraction, g.chain_prob),
            "probabilities in [0, 1]",
        )?;
        blind_columns(self.robot, &self.lyap_blind)?;
        self.ppo.validate()?;
        if let Some(task) = &self.hazards {
            check(
                self.algo == Algo::Td3,
                "hazards",
                self.algo.name().into(),
                "the hazard task trains the E2E baseline, with td3",
            )?;
            check(
                (1..=3).contains(&task.level),
                "hazards.level",
                task.level.to_string(),
                "1 to 3",
            )?;
            check(
                task.penalty >= 0.0 && task.penalty.is_finite(),
                "hazards.penalty",
                task.penalty.to_string(),
                "finite and non-negative",
            )?;
        }
        check(
            self.hidden.iter().chain(&self.lyap_hidden).all(|&h| h > 0),
            "hidden",
            format!("{:?}", self.hidden),
            "positive widths",
        )
    }
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|&s| s.to_owned()).collect()
}

/// The observation columns named by `names` (a sensor, or `sensor.i`), sorted and deduplicated.
///
/// # Errors
/// [`TrainError::Invalid`] for a name that is not in `robot`'s observation layout.
pub fn blind_columns(robot: RobotKind, names: &[String]) -> Result<Vec<usize>> {
    let layout = RobotSpec::new(robot).observation_names();
    let mut cols = Vec::new();
    for name in names {
        let before = cols.len();
        let sensor = format!("{name}.");
        cols.extend(
            layout
                .iter()
                .enumerate()
                .filter(|(_, l)| *l == name || l.starts_with(&sensor))
                .map(|(i, _)| i),
        );
        if cols.len() == before {
            return Err(TrainError::Invalid {
                name: "lyap_blind",
                value: name.clone(),
                why: "a sensor or entry of the robot's observation layout",
            });
        }
    }
    cols.sort_unstable();
    cols.dedup();
    Ok(cols)
}

/// The two fields that pick the defaults a TOML file starts from.
#[derive(Deserialize)]
struct Head {
    robot: RobotKind,
    #[serde(default = "colearn")]
    algo: Algo,
}

fn colearn() -> Algo {
    Algo::Colearn
}

/// Overwrites `base` with `over`, recursing into sub-tables.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_overrides_defaults() {
        let dir = std::env::temp_dir().join(format!("ht-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        std::fs::write(&path, "robot = \"point\"\nsteps = 1234\n[goals]\nchain_prob = 0.25\n")
            .unwrap();
        let c = TrainConfig::from_toml_file(&path).unwrap();
        assert_eq!(c.steps, 1234);
        assert_eq!(c.goals.chain_prob, 0.25);
        assert_eq!(c.goals.near, TrainConfig::defaults(RobotKind::Point, Algo::Colearn).goals.near);
        assert_eq!(c.algo, Algo::Colearn);
        std::fs::write(&path, "robot = \"point\"\nstepz = 1\n").unwrap();
        assert!(TrainConfig::from_toml_file(&path).is_err());
        let round: TrainConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(round, c);
    }

    #[test]
    fn blind_names_resolve_to_columns() {
        let names = |l: &[&str]| l.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let cols = blind_columns(RobotKind::Point, &names(&["gyro", "accelerometer.2", "gyro.1"]));
        assert_eq!(cols.unwrap(), vec![4, 5, 6, 7]);
        let err = blind_columns(RobotKind::Point, &names(&["ballquat"])).unwrap_err();
        assert!(err.to_string().contains("ballquat"), "{err}");
        assert!(blind_columns(RobotKind::Point, &names(&["gyr"])).is_err(), "no prefix match");
    }

    #[test]
    fn defaults_validate() {
        for robot in RobotKind::ALL {
            for algo in [Algo::Colearn, Algo::Td3, Algo::Ppo] {
                TrainConfig::defaults(robot, algo).validate().unwrap();
            }
        }
        let mut c = TrainConfig::defaults(RobotKind::Sweeping, Algo::Td3);
        c.goals.near = [0.05, 0.5];
        assert!(c.validate().is_err());
    }
}
