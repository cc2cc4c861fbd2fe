//! Adam, written as PyTorch's `torch.optim.Adam` computes it (no weight
//! decay, no AMSGrad), so that its learning rates carry over.

use serde::{Deserialize, Serialize};

use super::grads::Grads;
use super::mlp::Mlp;

/// Adam (Kingma & Ba, with bias correction), optional global-norm gradient
/// clipping.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Adam {
    lr: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    max_norm: Option<f32>,
    /// First moments, in the order of [`Grads`]: layer by layer, weights then
    /// biases.
    m: Vec<f32>,
    /// Second moments, same order.
    v: Vec<f32>,
    steps: u64,
}

impl Adam {
    /// Adam for `mlp` with PyTorch's defaults: betas (0.9, 0.999), eps 1e-8,
    /// no clipping.
    pub fn new(mlp: &Mlp, lr: f32) -> Self {
        Self::for_vector(mlp.parameter_count(), lr)
    }

    /// Adam for a plain vector of `len` parameters that lives outside any network (a Gaussian
    /// policy's log-std), with the same defaults as [`Adam::new`]; step it with
    /// [`Adam::step_vector`].
    pub fn for_vector(len: usize, lr: f32) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            max_norm: None,
            m: vec![0.0; len],
            v: vec![0.0; len],
            steps: 0,
        }
    }

    /// Rescales the gradients by `max_norm / (norm + 1e-6)` whenever that is
    /// below 1, as `torch.nn.utils.clip_grad_norm_` does, before each step.
    pub fn with_clip(self, max_norm: f32) -> Self {
        Self { max_norm: Some(max_norm), ..self }
    }

    /// Other moment decay rates.
    pub fn with_betas(self, beta1: f32, beta2: f32) -> Self {
        Self { beta1, beta2, ..self }
    }

    /// The learning rate.
    pub fn lr(&self) -> f32 {
        self.lr
    }

    /// Changes the learning rate (for a schedule); the moments are kept.
    pub fn set_lr(&mut self, lr: f32) {
        self.lr = lr;
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One update of `mlp` along `grads` (left unchanged: clipping is applied
    /// on the fly).
    ///
    /// # Panics
    /// If `grads` or this optimiser's moments are not shaped like `mlp`.
    pub fn step(&mut self, mlp: &mut Mlp, grads: &Grads) {
        grads.check_like(mlp);
        assert_eq!(self.m.len(), mlp.parameter_count(), "Adam built for another network");
        let clip = match self.max_norm {
            Some(max) => (max / (grads.global_norm() + 1e-6)).min(1.0),
            None => 1.0,
        };
        self.steps += 1;
        let rule = self.rule(clip);
        let (mut m, mut v) = (self.m.as_mut_slice(), self.v.as_mut_slice());
        for (layer, grad) in mlp.layers.iter_mut().zip(grads.layers()) {
            for (p, g) in [(&mut layer.weight, &grad.weight), (&mut layer.bias, &grad.bias)] {
                let (m_here, m_rest) = std::mem::take(&mut m).split_at_mut(p.len());
                let (v_here, v_rest) = std::mem::take(&mut v).split_at_mut(p.len());
                rule.apply(p, g, m_here, v_here);
                (m, v) = (m_rest, v_rest);
            }
        }
    }

    /// One update of the plain vector `params` along `grads` (clipped by their own norm).
    ///
    /// # Panics
    /// If `params`, `grads` and this optimiser's moments differ in length.
    pub fn step_vector(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), grads.len(), "one gradient per parameter");
        assert_eq!(self.m.len(), params.len(), "Adam built for another length");
        let norm = grads.iter().map(|&g| f64::from(g) * f64::from(g)).sum::<f64>().sqrt() as f32;
        let clip = self.max_norm.map_or(1.0, |max| (max / (norm + 1e-6)).min(1.0));
        self.steps += 1;
        self.rule(clip).apply(params, grads, &mut self.m, &mut self.v);
    }
}

impl Adam {
    /// The constants of step `self.steps`, bias corrections in `f64`.
    fn rule(&self, clip: f32) -> Rule {
        let t = self.steps as f64;
        let bias1 = 1.0 - f64::from(self.beta1).powf(t);
        let bias2 = 1.0 - f64::from(self.beta2).powf(t);
        Rule {
            clip,
            beta1: self.beta1,
            beta2: self.beta2,
            eps: self.eps,
            step_size: (f64::from(self.lr) / bias1) as f32,
            bias2_sqrt: bias2.sqrt() as f32,
        }
    }
}

/// The per-step constants of one Adam update.
struct Rule {
    clip: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    /// `lr / (1 − beta1^t)`.
    step_size: f32,
    /// `sqrt(1 − beta2^t)`.
    bias2_sqrt: f32,
}

impl Rule {
    /// Updates one parameter array; slices of equal length, so that the loop
    /// vectorises.
    fn apply(&self, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m).zip(v) {
            let g = g * self.clip;
            *m = self.beta1 * *m + (1.0 - self.beta1) * g;
            *v = self.beta2 * *v + (1.0 - self.beta2) * g * g;
            *p -= self.step_size * *m / (v.sqrt() / self.bias2_sqrt + self.eps);
        }
    }
}
