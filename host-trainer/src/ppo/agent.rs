//! PPO's networks and its update: a Gaussian policy whose mean is the policy MLP's tanh
//! output and whose log-std is a learned vector, and a separate value MLP.

use rand::Rng;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::config::PpoConfig;
use super::gaussian::{PolicyBatch, log_prob, policy_loss};
use super::rollout::{GaeInputs, Rollout, gae};
use crate::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use crate::norm::ObsNorm;

/// What one rollout's update measured (means over its minibatches).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PpoStats {
    /// Minibatch steps taken.
    pub minibatches: usize,
    /// Policy loss.
    pub policy_loss: f64,
    /// Value mean squared error.
    pub value_loss: f64,
    /// Fraction of samples the clip held.
    pub clip_fraction: f64,
}

/// Networks, optimisers and input scaling of one PPO run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PpoAgent {
    /// Input scaling of both networks.
    pub norm: ObsNorm,
    /// The policy mean on normalised observations, tanh outputs (what ships).
    pub actor: Mlp,
    /// Log-std of every action entry, the same in every state.
    pub log_std: Vec<f32>,
    /// `V(s)` on normalised observations.
    pub value: Mlp,
    actor_opt: Adam,
    log_std_opt: Adam,
    value_opt: Adam,
    settings: PpoConfig,
    gamma: f32,
}

impl PpoAgent {
    /// Fresh networks with the `hidden` widths of the TD3 policy, so that the exported policy
    /// has the same shape.
    pub fn new(
        (obs_dim, action_dim): (usize, usize),
        hidden: &[usize],
        (settings, gamma): (PpoConfig, f32),
        rng: &mut impl Rng,
    ) -> PpoAgent {
        let sizes = |out: usize| {
            let mut s = vec![obs_dim];
            s.extend_from_slice(hidden);
            s.push(out);
            s
        };
        let actor = Mlp::new(&sizes(action_dim), Activation::Relu, Activation::Tanh, rng);
        let value = Mlp::new(&sizes(1), Activation::Relu, Activation::Identity, rng);
        let adam = |m: &Mlp| Adam::new(m, settings.lr).with_clip(settings.max_grad_norm);
        PpoAgent {
            norm: ObsNorm::identity(obs_dim),
            actor_opt: adam(&actor),
            value_opt: adam(&value),
            log_std_opt: Adam::for_vector(action_dim, settings.lr),
            log_std: vec![settings.init_log_std; action_dim],
            actor,
            value,
            settings,
            gamma,
        }
    }

    /// Samples one action per row of the raw observations `obs`; returns the actions (not
    /// clipped: the environment clips) and their log-likelihoods.
    pub fn sample(&self, obs: &Matrix, rng: &mut impl Rng) -> (Matrix, Vec<f32>) {
        let mut action = self.actor.forward(&self.norm.apply(obs));
        let mut logp = Vec::with_capacity(action.rows);
        for r in 0..action.rows {
            let mean = action.row(r).to_vec();
            let row = action.row_mut(r);
            for (a, &l) in row.iter_mut().zip(&self.log_std) {
                let e: f32 = StandardNormal.sample(rng);
                *a += l.exp() * e;
            }
            logp.push(log_prob(&mean, &self.log_std, row));
        }
        (action, logp)
    }

    /// The deterministic policy (the mean) on raw observations, input scaling folded in.
    pub fn export_actor(&self) -> Mlp {
        self.norm.fold_into(&self.actor)
    }

    /// Advantages (normalised over the rollout) and value targets of `rollout`.
    fn advantages(&self, rollout: &Rollout, od: usize) -> (Vec<f32>, Vec<f32>) {
        let n = rollout.len();
        let v = |obs: &[f32]| {
            self.value.forward(&self.norm.apply(&Matrix::from_rows(n, od, obs.to_vec()))).data
        };
        let (value, next_value) = (v(&rollout.obs), v(&rollout.next_obs));
        let inputs = GaeInputs {
            reward: &rollout.reward,
            value: &value,
            next_value: &next_value,
            terminal: &rollout.terminal,
            cut: &rollout.cut,
        };
        let (mut adv, returns) = gae(&inputs, rollout.lanes, self.gamma, self.settings.gae_lambda);
        let mean = adv.iter().map(|&a| f64::from(a)).sum::<f64>() / n as f64;
        let var = adv.iter().map(|&a| (f64::from(a) - mean).powi(2)).sum::<f64>() / n as f64;
        let scale = 1.0 / (var.sqrt() + 1e-8);
        adv.iter_mut().for_each(|a| *a = ((f64::from(*a) - mean) * scale) as f32);
        (adv, returns)
    }

    /// PPO's update on a full rollout: `epochs` passes of shuffled minibatches.
    ///
    /// # Panics
    /// If `rollout` is empty.
    pub fn update(&mut self, rollout: &Rollout, rng: &mut impl Rng) -> PpoStats {
        assert!(!rollout.is_empty(), "an update needs transitions");
        let (n, od) = (rollout.len(), self.norm.dim());
        let ad = self.log_std.len();
        let (adv, returns) = self.advantages(rollout, od);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut stats = PpoStats::default();
        for _ in 0..self.settings.epochs {
            idx.shuffle(rng);
            for chunk in idx.chunks(self.settings.minibatch) {
                let obs = self.norm.apply(&Rollout::gather(&rollout.obs, od, chunk));
                let action = Rollout::gather(&rollout.action, ad, chunk);
                let pick = |v: &[f32]| chunk.iter().map(|&i| v[i]).collect::<Vec<f32>>();
                let (old, a, ret) = (pick(&rollout.log_prob), pick(&adv), pick(&returns));
                let batch = PolicyBatch { action: &action, old_log_prob: &old, advantage: &a };
                let (pl, clip) = self.policy_step(&obs, &batch);
                let vl = self.value_step(&obs, &ret);
                stats.minibatches += 1;
                stats.policy_loss += f64::from(pl);
                stats.value_loss += f64::from(vl);
                stats.clip_fraction += f64::from(clip);
            }
        }
        let k = stats.minibatches as f64;
        stats.policy_loss /= k;
        stats.value_loss /= k;
        stats.clip_fraction /= k;
        stats
    }

    /// One Adam step of the policy mean and the log-std; returns the loss and clip fraction.
    fn policy_step(&mut self, obs: &Matrix, batch: &PolicyBatch<'_>) -> (f32, f32) {
        let mut tape = Tape::default();
        let mean = self.actor.forward_train(obs, &mut tape);
        let s = &self.settings;
        let loss = policy_loss(mean, &self.log_std, batch, s.clip, s.entropy_coef);
        let mut grads = Grads::zeros_like(&self.actor);
        self.actor.backward(&tape, &loss.d_mean, &mut grads, None);
        self.actor_opt.step(&mut self.actor, &grads);
        self.log_std_opt.step_vector(&mut self.log_std, &loss.d_log_std);
        (loss.loss, loss.clip_fraction)
    }

    /// One Adam step of the value network towards `returns`; returns its loss.
    fn value_step(&mut self, obs: &Matrix, returns: &[f32]) -> f32 {
        let mut tape = Tape::default();
        let target = Matrix::from_rows(returns.len(), 1, returns.to_vec());
        let mut grad = Matrix::zeros(0, 0);
        let loss = mse_grad(self.value.forward_train(obs, &mut tape), &target, &mut grad);
        let mut grads = Grads::zeros_like(&self.value);
        self.value.backward(&tape, &grad, &mut grads, None);
        self.value_opt.step(&mut self.value, &grads);
        loss
    }
}
