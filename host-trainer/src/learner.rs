//! One training run of any [`Algo`]: the off-policy [`Trainer`] (co-learning, TD3) or the
//! on-policy [`PpoTrainer`], behind the interface the CLI drives.

use std::path::Path;

use crate::config::{Algo, TrainConfig};
use crate::error::Result;
use crate::log::MetricLog;
use crate::nn::Mlp;
use crate::ppo::PpoTrainer;
use crate::train::Trainer;
use crate::v_function::VFunction;

/// A run of either learner.
#[derive(Debug, Clone)]
pub enum Learner {
    /// Co-learning or TD3.
    OffPolicy(Box<Trainer>),
    /// PPO.
    Ppo(Box<PpoTrainer>),
}

impl Learner {
    /// A fresh run of `config.algo`.
    ///
    /// # Errors
    /// [`crate::error::TrainError::Invalid`] if the configuration is out of range.
    pub fn new(config: TrainConfig) -> Result<Learner> {
        Ok(match config.algo {
            Algo::Ppo => Learner::Ppo(Box::new(PpoTrainer::new(config)?)),
            Algo::Colearn | Algo::Td3 => Learner::OffPolicy(Box::new(Trainer::new(config)?)),
        })
    }

    /// Reads a checkpoint written by a run of `algo` (the two learners' files differ).
    ///
    /// # Errors
    /// I/O, or a file that is not a checkpoint of `algo`.
    pub fn load(path: &Path, algo: Algo) -> Result<Learner> {
        Ok(match algo {
            Algo::Ppo => Learner::Ppo(Box::new(PpoTrainer::load(path)?)),
            Algo::Colearn | Algo::Td3 => Learner::OffPolicy(Box::new(Trainer::load(path)?)),
        })
    }

    /// Trains to `config().steps` (see [`Trainer::run`]).
    ///
    /// # Errors
    /// Log or checkpoint I/O.
    pub fn run(
        &mut self,
        log: &mut MetricLog,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<()> {
        match self {
            Learner::OffPolicy(t) => t.run(log, checkpoint, progress),
            Learner::Ppo(t) => t.run(log, checkpoint, progress),
        }
    }

    /// The run's settings.
    pub fn config(&self) -> &TrainConfig {
        match self {
            Learner::OffPolicy(t) => &t.config,
            Learner::Ppo(t) => &t.config,
        }
    }

    /// The run's settings, to extend `steps` on a resume.
    pub fn config_mut(&mut self) -> &mut TrainConfig {
        match self {
            Learner::OffPolicy(t) => &mut t.config,
            Learner::Ppo(t) => &mut t.config,
        }
    }

    /// Environment steps done.
    pub fn env_steps(&self) -> usize {
        match self {
            Learner::OffPolicy(t) => t.env_steps,
            Learner::Ppo(t) => t.env_steps,
        }
    }

    /// Wall seconds of training, over all segments of the run.
    pub fn elapsed(&self) -> f64 {
        match self {
            Learner::OffPolicy(t) => t.elapsed_before,
            Learner::Ppo(t) => t.elapsed_before,
        }
    }

    /// The raw sink observation.
    pub fn sink(&self) -> &[f32] {
        match self {
            Learner::OffPolicy(t) => t.sink(),
            Learner::Ppo(t) => t.sink(),
        }
    }

    /// The deterministic policy on raw observations (PPO: the Gaussian's mean).
    pub fn export_policy(&self) -> Mlp {
        match self {
            Learner::OffPolicy(t) => t.agent.export_actor(),
            Learner::Ppo(t) => t.agent.export_actor(),
        }
    }

    /// V on raw observations, when co-learned.
    pub fn export_v(&self) -> Option<VFunction> {
        match self {
            Learner::OffPolicy(t) => t.agent.tnlf.as_ref().map(|v| v.export_v(&t.agent.norm)),
            Learner::Ppo(_) => None,
        }
    }
}
