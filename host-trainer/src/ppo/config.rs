//! PPO's settings: the `[ppo]` table of a training configuration.

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// PPO's hyperparameters. The defaults are Schulman et al.'s (2017) MuJoCo settings, which the
/// common implementations keep, except where a line says otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Ticks per rollout; a rollout holds `rollout_steps · num_envs` transitions. 512 with the
    /// default 4 environments is the paper's 2048-step horizon, and longer than an episode
    /// (400 steps), so every update sees whole episodes.
    pub rollout_steps: usize,
    /// Passes over each rollout (10).
    pub epochs: usize,
    /// Minibatch size (64).
    pub minibatch: usize,
    /// Clip ε of the probability ratio (0.2).
    pub clip: f32,
    /// λ of the advantage estimate (0.95).
    pub gae_lambda: f32,
    /// Adam learning rate of the policy, its log-std and the value network (3e-4).
    pub lr: f32,
    /// Weight of the entropy bonus (0, as in the paper's continuous-control runs).
    pub entropy_coef: f32,
    /// Initial log-std of every action entry. −0.5 (σ ≈ 0.61), not the usual 0: actions are
    /// clipped to `[−1, 1]`, and with σ = 1 a third of the samples would saturate.
    pub init_log_std: f32,
    /// Global gradient-norm clip of each network (0.5, the reference implementation's).
    pub max_grad_norm: f32,
}

impl Default for PpoConfig {
    fn default() -> PpoConfig {
        PpoConfig {
            rollout_steps: 512,
            epochs: 10,
            minibatch: 64,
            clip: 0.2,
            gae_lambda: 0.95,
            lr: 3e-4,
            entropy_coef: 0.0,
            init_log_std: -0.5,
            max_grad_norm: 0.5,
        }
    }
}

impl PpoConfig {
    /// Checks the ranges the learner relies on.
    ///
    /// # Errors
    /// [`TrainError::Invalid`] naming the first bad setting.
    pub fn validate(&self) -> Result<()> {
        let check = |ok: bool, name: &'static str, value: String, why: &'static str| {
            if ok { Ok(()) } else { Err(TrainError::Invalid { name, value, why }) }
        };
        let positive = [
            (self.rollout_steps, "ppo.rollout_steps"),
            (self.epochs, "ppo.epochs"),
            (self.minibatch, "ppo.minibatch"),
        ];
        for (v, name) in positive {
            check(v >= 1, name, v.to_string(), "at least 1")?;
        }
        check(self.clip > 0.0 && self.clip < 1.0, "ppo.clip", self.clip.to_string(), "in (0, 1)")?;
        check(
            (0.0..=1.0).contains(&self.gae_lambda),
            "ppo.gae_lambda",
            self.gae_lambda.to_string(),
            "in [0, 1]",
        )?;
        check(self.lr > 0.0 && self.lr.is_finite(), "ppo.lr", self.lr.to_string(), "positive")?;
        check(
            self.entropy_coef >= 0.0 && self.init_log_std.is_finite() && self.max_grad_norm > 0.0,
            "ppo",
            format!("{self:?}"),
            "entropy_coef non-negative, init_log_std finite, max_grad_norm positive",
        )
    }
}
