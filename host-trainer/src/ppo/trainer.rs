//! PPO's training loop, a sibling of [`crate::train::Trainer`] with the same interface: the
//! same CSV columns, the same evaluation episodes at every log row, checkpoints that resume.
//!
//! The first `start_steps` environment steps take uniform-random actions, as TD3's warm-up
//! does, and only fit the input scaling: an on-policy learner cannot learn from them, but the
//! scaling must be frozen before the first update so that the log-likelihoods of a rollout
//! stay those of the policy that sampled it. They count as environment steps.

use std::collections::VecDeque;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::agent::{PpoAgent, PpoStats};
use super::rollout::Rollout;
use crate::config::TrainConfig;
use crate::env::{BatchStep, EnvBatch, EnvSettings, GoalEnv};
use crate::error::Result;
use crate::evaluate::{reach_rate, stack, unstack};
use crate::log::{LogRow, MetricLog};
use crate::nn::Matrix;
use crate::norm::ObsNorm;
use crate::train::{
    Cadence, EVAL_EPISODES, env_batch, load_checkpoint, push_recent, save_checkpoint,
};

/// Everything a PPO run needs to continue where it stopped.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PpoTrainer {
    /// The run's settings.
    pub config: TrainConfig,
    /// Networks and optimisers.
    pub agent: PpoAgent,
    rollout: Rollout,
    warmup_obs: Vec<f32>,
    rng: ChaCha8Rng,
    /// Environment steps done.
    pub env_steps: usize,
    /// Minibatch steps done.
    pub updates: u64,
    episodes: usize,
    recent_returns: VecDeque<f64>,
    recent_reached: VecDeque<bool>,
    /// Wall seconds spent in earlier segments of this run (before a resume).
    pub elapsed_before: f64,
    sink: Vec<f32>,
    #[serde(skip)]
    envs: Option<EnvBatch>,
}

/// Sums of the updates' statistics between two log rows.
#[derive(Debug, Default)]
struct Accum {
    rollouts: usize,
    minibatches: usize,
    policy: f64,
    value: f64,
}

impl Accum {
    fn add(&mut self, s: &PpoStats) {
        self.rollouts += 1;
        self.minibatches += s.minibatches;
        self.policy += s.policy_loss;
        self.value += s.value_loss;
    }

    fn mean(&self, sum: f64) -> f64 {
        if self.rollouts == 0 { f64::NAN } else { sum / self.rollouts as f64 }
    }
}

impl PpoTrainer {
    /// A fresh run.
    ///
    /// # Errors
    /// [`TrainError::Invalid`] if the configuration is out of range.
    pub fn new(config: TrainConfig) -> Result<PpoTrainer> {
        config.validate()?;
        let env = GoalEnv::new(config.robot, EnvSettings::from_config(&config));
        let dims = (env.obs_dim(), env.action_dim());
        let mut init = ChaCha8Rng::seed_from_u64(config.seed);
        init.set_stream(0x5eed);
        let agent = PpoAgent::new(dims, &config.hidden, (config.ppo, config.gamma), &mut init);
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(0xac7);
        Ok(PpoTrainer {
            agent,
            rollout: Rollout::new(config.num_envs),
            warmup_obs: Vec::new(),
            rng,
            env_steps: 0,
            updates: 0,
            episodes: 0,
            recent_returns: VecDeque::new(),
            recent_reached: VecDeque::new(),
            elapsed_before: 0.0,
            sink: env.sink_obs().iter().map(|&x| x as f32).collect(),
            envs: None,
            config,
        })
    }

    /// The raw sink observation.
    pub fn sink(&self) -> &[f32] {
        &self.sink
    }

    /// Writes a checkpoint (postcard) to `path`.
    ///
    /// # Errors
    /// [`TrainError::Checkpoint`] or [`TrainError::Io`] naming the file.
    pub fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(self, path)
    }

    /// Reads a checkpoint. The partial rollout in it is kept, but its traces end at its last
    /// tick: the environments restart at rest, as [`crate::train::Trainer::load`] says.
    ///
    /// # Errors
    /// [`TrainError::Io`] or [`TrainError::Checkpoint`] naming the file.
    pub fn load(path: &Path) -> Result<PpoTrainer> {
        let mut t: PpoTrainer = load_checkpoint(path)?;
        t.rollout.cut_last_tick();
        Ok(t)
    }

    fn envs(&mut self) -> &mut EnvBatch {
        let (c, steps) = (&self.config, self.env_steps);
        self.envs.get_or_insert_with(|| env_batch(c, steps))
    }

    /// Trains until `config.steps` environment steps, as [`crate::train::Trainer::run`] does.
    ///
    /// # Errors
    /// Log or checkpoint I/O.
    pub fn run(
        &mut self,
        log: &mut MetricLog,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<()> {
        let mut cadence = Cadence::new(self.env_steps, &self.config);
        let mut acc = Accum::default();
        if self.env_steps == 0 {
            log.write(&self.log_row(&acc, (0.0, 0.0), 0.0))?;
        }
        while self.env_steps < self.config.steps {
            if let Some(s) = self.tick() {
                acc.add(&s);
            }
            let mut msg = String::new();
            if let Some(due) = cadence.log_due(self.env_steps) {
                let rates = (due.steps_per_s, acc.minibatches as f64 / due.dt);
                let row = self.log_row(&acc, rates, due.now);
                log.write(&row)?;
                msg = format!("return {:.1} reach {:.2}", row.eval_return, row.eval_reach);
                acc = Accum::default();
            }
            progress(self.env_steps, &msg);
            if let (Some(path), true) = (checkpoint, cadence.checkpoint_due(self.env_steps)) {
                self.elapsed_before += cadence.elapsed();
                self.save(path)?;
                self.elapsed_before -= cadence.elapsed();
            }
        }
        self.elapsed_before += cadence.elapsed();
        checkpoint.map_or(Ok(()), |path| self.save(path))
    }

    /// One step of every environment; at the end of a rollout, the update it triggers.
    fn tick(&mut self) -> Option<PpoStats> {
        let obs = stack(self.envs().observations());
        let warm = self.env_steps < self.config.start_steps;
        let (actions, logp) = if warm {
            let ad = self.agent.log_std.len();
            let data = (0..obs.rows * ad).map(|_| self.rng.random_range(-1.0f32..1.0)).collect();
            (Matrix::from_rows(obs.rows, ad, data), Vec::new())
        } else {
            self.agent.sample(&obs, &mut self.rng)
        };
        let steps = self.envs.as_mut().expect("created above").step(&unstack(&actions));
        self.env_steps += steps.len();
        for (i, s) in steps.iter().enumerate() {
            self.record_episode(s);
            if warm {
                self.warmup_obs.extend(s.obs.iter().map(|&x| x as f32));
            } else {
                self.rollout.push(s, actions.row(i), logp[i]);
            }
        }
        if warm && self.env_steps >= self.config.start_steps {
            let od = self.agent.norm.dim();
            self.agent.norm = ObsNorm::fit(&std::mem::take(&mut self.warmup_obs), od);
        }
        if self.rollout.ticks() < self.config.ppo.rollout_steps {
            return None;
        }
        let stats = self.agent.update(&self.rollout, &mut self.rng);
        self.updates += stats.minibatches as u64;
        self.rollout.clear();
        Some(stats)
    }

    fn record_episode(&mut self, s: &BatchStep) {
        if let Some(r) = s.episode_return {
            self.episodes += 1;
            push_recent(&mut self.recent_returns, r);
            push_recent(&mut self.recent_reached, s.transition.reached);
        }
    }

    /// The log row now; `rates` are environment steps and minibatch steps per wall second.
    fn log_row(&self, acc: &Accum, rates: (f64, f64), wall: f64) -> LogRow {
        let c = &self.config;
        let env = EnvSettings::from_config(c);
        let eval =
            reach_rate(&self.agent.export_actor(), c.robot, env, EVAL_EPISODES, c.seed ^ 0xe7a1);
        let mean = |q: &VecDeque<f64>| q.iter().sum::<f64>() / q.len() as f64;
        let reached = self.recent_reached.iter().filter(|&&r| r).count();
        LogRow {
            env_steps: self.env_steps,
            updates: self.updates,
            episodes: self.episodes,
            train_return: mean(&self.recent_returns),
            train_reach: reached as f64 / self.recent_reached.len() as f64,
            eval_return: eval.mean_return,
            eval_reach: eval.reach_rate,
            critic_loss: acc.mean(acc.value),
            mean_q: f64::NAN,
            actor_loss: acc.mean(acc.policy),
            lyap_risk: f64::NAN,
            lyap_satisfied: f64::NAN,
            lq_loss: f64::NAN,
            alpha_on: false,
            env_steps_per_s: rates.0,
            updates_per_s: rates.1,
            wall_s: self.elapsed_before + wall,
        }
    }
}
