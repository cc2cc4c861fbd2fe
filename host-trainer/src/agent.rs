//! The learner: TD3-style DDPG, optionally co-learned with the TNLF (Algorithm 1).
//!
//! One [`Agent::update`] is lines 7–11 of Algorithm 1 on one minibatch:
//! 1. the critic(s) regress `r + γ(1 − terminal)·min_k Q′_k(s′, π′(s′) + ε)`;
//! 2. (co-learning) V steps on the Lyapunov risk and the Lyapunov-Q on `V̂(s′)`;
//! 3. every `policy_delay` updates the policy minimises `−Q₁(s, π(s)) + α·LQ′(s, π(s))` (Eq. 7)
//!    and the targets of π, Q and the Lyapunov-Q take a Polyak step.
//!
//! TD3's refinements are options of [`crate::config::TrainConfig`]; the defaults are the
//! authors' (twin critics, delay 2, target noise 0.2 clipped at 0.5, α switched on once the
//! batch-mean Q is positive). They matter for a goal-reaching reward whose arrival bonus
//! dominates: a single critic overestimates it and the policy chases the error. The policy reads
//! the online critic as TD3 does unless `actor_target_critics` asks for Algorithm 1's target
//! critics; the Lyapunov-Q it reads is always the target, as Algorithm 1 has it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::config::blind_columns;
use crate::config::{Algo, TrainConfig};
use crate::lyapunov::{RiskMargins, Tnlf, TnlfShape, TnlfStats, adam};
use crate::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use crate::norm::{ObsNorm, concat};
use crate::replay::Batch;

/// What one update measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateStats {
    /// Critic mean squared TD error (first critic).
    pub critic_loss: f32,
    /// Batch mean of `Q₁(s, a)`.
    pub mean_q: f32,
    /// Policy loss of the last policy step.
    pub actor_loss: f32,
    /// The TNLF update (co-learning only).
    pub tnlf: Option<TnlfStats>,
    /// Whether α was applied.
    pub alpha_on: bool,
}

/// All networks, optimisers and the input scaling of one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Agent {
    /// Input scaling of every network.
    pub norm: ObsNorm,
    /// Policy π on normalised observations, tanh outputs.
    pub actor: Mlp,
    actor_target: Mlp,
    actor_opt: Adam,
    critics: Vec<Mlp>,
    critic_targets: Vec<Mlp>,
    critic_opts: Vec<Adam>,
    /// V and the Lyapunov-Q (co-learning only).
    pub tnlf: Option<Tnlf>,
    /// The run's settings; an update reads the discount, the TD3 options and α (`--resume
    /// --steps` changes only the trainer's copy: the agent reads no run-length field).
    config: TrainConfig,
    /// Updates done.
    pub updates: u64,
    /// α has been switched on (it stays on).
    pub alpha_on: bool,
    rng: ChaCha8Rng,
}

fn sizes(input: usize, hidden: &[usize], output: usize) -> Vec<usize> {
    std::iter::once(input).chain(hidden.iter().copied()).chain(std::iter::once(output)).collect()
}

impl Agent {
    /// Fresh networks for `config`, an observation of `obs_dim`, an action of `action_dim`, the
    /// raw sink observation `sink` and the raw rest states `rest`.
    ///
    /// # Panics
    /// If `config` names blind inputs that it did not validate.
    pub fn new(
        config: &TrainConfig,
        (obs_dim, action_dim): (usize, usize),
        (sink, rest): (&[f32], &[Vec<f32>]),
        norm: ObsNorm,
    ) -> Agent {
        let blind = &blind_columns(config.robot, &config.lyap_blind).expect("validated config");
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(0x5eed);
        let (relu, id) = (Activation::Relu, Activation::Identity);
        let actor =
            Mlp::new(&sizes(obs_dim, &config.hidden, action_dim), relu, Activation::Tanh, &mut rng);
        let n_critics = if config.twin_critics { 2 } else { 1 };
        let critics: Vec<Mlp> = (0..n_critics)
            .map(|_| Mlp::new(&sizes(obs_dim + action_dim, &config.hidden, 1), relu, id, &mut rng))
            .collect();
        let tnlf = (config.algo == Algo::Colearn).then(|| {
            let shape = TnlfShape {
                obs_dim,
                action_dim,
                hidden: config.lyap_hidden.clone(),
                lr: config.lr_lyap,
                clip: config.grad_clip,
            };
            let margins =
                RiskMargins { decrease: config.lyap_margin, positive: config.lyap_pos_margin };
            Tnlf::new(&shape, sink, &norm, margins, &mut rng)
                .with_rest(rest, config.lyap_rest_weight, &norm)
                .with_blind_inputs(blind)
        });
        Agent {
            norm,
            actor_opt: adam(&actor, config.lr_actor, config.grad_clip),
            actor_target: actor.clone(),
            actor,
            critic_opts: critics
                .iter()
                .map(|c| adam(c, config.lr_critic, config.grad_clip))
                .collect(),
            critic_targets: critics.clone(),
            critics,
            tnlf,
            config: config.clone(),
            updates: 0,
            alpha_on: false,
            rng,
        }
    }

    /// Replaces the input scaling (before any update: the warm-up data decide it).
    pub fn set_norm(&mut self, norm: ObsNorm) {
        if let Some(t) = &mut self.tnlf {
            t.set_norm(&norm);
        }
        self.norm = norm;
    }

    /// Deterministic actions for raw observations, one row each.
    pub fn act(&self, obs: &Matrix) -> Matrix {
        self.actor.forward(&self.norm.apply(obs))
    }

    /// One update on `batch` (module docs); V and the Lyapunov-Q step on `lyap_batch` when
    /// given (`lyap_window`), else on `batch`.
    pub fn update(&mut self, batch: &Batch, lyap_batch: Option<&Batch>) -> UpdateStats {
        let nobs = self.norm.apply(&batch.obs);
        let nnext = self.norm.apply(&batch.next_obs);
        let (critic_loss, mean_q) = self.update_critics(batch, &nobs, &nnext);
        let norm = &self.norm;
        let tnlf = self.tnlf.as_mut().map(|t| match lyap_batch {
            Some(b) => t.update(&norm.apply(&b.obs), &b.action, &norm.apply(&b.next_obs)),
            None => t.update(&nobs, &batch.action, &nnext),
        });
        if self.config.alpha_gate {
            self.alpha_on |= mean_q > 0.0;
        } else {
            self.alpha_on = true;
        }
        self.updates += 1;
        let mut actor_loss = f32::NAN;
        if self.updates.is_multiple_of(self.config.policy_delay as u64) {
            actor_loss = self.update_actor(&nobs);
            let tau = self.config.tau;
            self.actor_target.polyak_from(&self.actor, tau);
            for (t, c) in self.critic_targets.iter_mut().zip(&self.critics) {
                t.polyak_from(c, tau);
            }
            if let Some(t) = &mut self.tnlf {
                t.polyak(tau);
            }
        }
        UpdateStats {
            critic_loss,
            mean_q,
            actor_loss,
            tnlf,
            alpha_on: self.alpha_on && self.tnlf.is_some(),
        }
    }

    fn td_target(&mut self, batch: &Batch, nnext: &Matrix) -> Matrix {
        let mut next_action = self.actor_target.forward(nnext);
        let (noise, clip) = (self.config.target_noise, self.config.target_noise_clip);
        if noise > 0.0 {
            let normal = Normal::new(0.0f32, noise).expect("positive noise scale");
            for a in &mut next_action.data {
                *a = (*a + normal.sample(&mut self.rng).clamp(-clip, clip)).clamp(-1.0, 1.0);
            }
        }
        let input = concat(nnext, &next_action);
        let mut q = self.critic_targets[0].forward(&input);
        for t in &self.critic_targets[1..] {
            let q2 = t.forward(&input);
            q.data.iter_mut().zip(&q2.data).for_each(|(a, &b)| *a = a.min(b));
        }
        for ((y, &r), &done) in q.data.iter_mut().zip(&batch.reward.data).zip(&batch.terminal.data)
        {
            *y = r + self.config.gamma * (1.0 - done) * *y;
        }
        q
    }

    fn update_critics(&mut self, batch: &Batch, nobs: &Matrix, nnext: &Matrix) -> (f32, f32) {
        let target = self.td_target(batch, nnext);
        let input = concat(nobs, &batch.action);
        let (mut tape, mut grad) = (Tape::default(), Matrix::zeros(0, 0));
        let (mut loss0, mut mean_q) = (0.0, 0.0);
        for (k, (critic, opt)) in self.critics.iter_mut().zip(&mut self.critic_opts).enumerate() {
            let q = critic.forward_train(&input, &mut tape);
            if k == 0 {
                mean_q = q.data.iter().sum::<f32>() / q.rows.max(1) as f32;
            }
            let loss = mse_grad(q, &target, &mut grad);
            if k == 0 {
                loss0 = loss;
            }
            let mut grads = Grads::zeros_like(critic);
            critic.backward(&tape, &grad, &mut grads, None);
            opt.step(critic, &grads);
        }
        (loss0, mean_q)
    }

    /// dQ/da (or dLQ/da) of `weight · net(s, a)` summed over the batch, into `da`.
    fn action_grad(net: &Mlp, input: &Matrix, weight: f32, obs_dim: usize, da: &mut Matrix) -> f32 {
        let mut tape = Tape::default();
        let out = net.forward_train(input, &mut tape);
        let mean = out.data.iter().sum::<f32>() / out.rows.max(1) as f32;
        let g = Matrix::from_rows(out.rows, 1, vec![weight / out.rows as f32; out.rows]);
        let mut scratch = Grads::zeros_like(net);
        let mut dx = Matrix::zeros(0, 0);
        net.backward(&tape, &g, &mut scratch, Some(&mut dx));
        for r in 0..dx.rows {
            let src = &dx.row(r)[obs_dim..];
            da.row_mut(r).iter_mut().zip(src).for_each(|(d, s)| *d += s);
        }
        mean * weight
    }

    fn update_actor(&mut self, nobs: &Matrix) -> f32 {
        let mut tape = Tape::default();
        let action = self.actor.forward_train(nobs, &mut tape).clone();
        let input = concat(nobs, &action);
        let mut da = Matrix::zeros(action.rows, action.cols);
        let critic = if self.config.actor_target_critics {
            &self.critic_targets[0]
        } else {
            &self.critics[0]
        };
        let mut loss = Self::action_grad(critic, &input, -1.0, nobs.cols, &mut da);
        if let (Some(t), true) = (&self.tnlf, self.alpha_on) {
            loss += Self::action_grad(&t.lq_target, &input, self.config.alpha, nobs.cols, &mut da);
        }
        let mut grads = Grads::zeros_like(&self.actor);
        self.actor.backward(&tape, &da, &mut grads, None);
        self.actor_opt.step(&mut self.actor, &grads);
        loss
    }

    /// The policy on raw observations, input scaling folded in (what ships).
    pub fn export_actor(&self) -> Mlp {
        self.norm.fold_into(&self.actor)
    }

    /// Exploration actions: the policy plus Gaussian noise of `sigma`, clipped to `[-1, 1]`.
    pub fn explore(&self, obs: &Matrix, sigma: f64, rng: &mut impl Rng) -> Matrix {
        let mut a = self.act(obs);
        if sigma > 0.0 {
            let normal = Normal::new(0.0, sigma).expect("positive noise scale");
            for v in &mut a.data {
                *v = (f64::from(*v) + normal.sample(rng)).clamp(-1.0, 1.0) as f32;
            }
        }
        a
    }
}
