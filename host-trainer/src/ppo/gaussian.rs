//! The diagonal Gaussian policy's log-likelihood, PPO's clipped surrogate, and their gradients
//! with respect to the policy mean and the log-std.
//!
//! With `σ = exp(ℓ)` and `z = (a − μ) / σ` per action entry,
//! `log π(a) = Σ_j −z_j²/2 − ℓ_j − ln(2π)/2`, so `∂/∂μ_j = z_j / σ_j` and `∂/∂ℓ_j = z_j² − 1`.
//! The entropy `Σ_j ℓ_j + ln(2πe)/2` does not depend on the state, so its gradient is 1 per
//! log-std entry and nothing on the mean.

use crate::nn::Matrix;

/// `ln(2π) / 2`.
const HALF_LN_TAU: f32 = 0.918_938_5;

/// `log N(action; mean, diag(exp(log_std)²))`, summed over the entries.
///
/// # Panics
/// If the three slices differ in length.
pub fn log_prob(mean: &[f32], log_std: &[f32], action: &[f32]) -> f32 {
    assert_eq!((mean.len(), log_std.len()), (action.len(), action.len()), "one entry per action");
    let entry = |((&m, &l), &a): ((&f32, &f32), &f32)| {
        let z = (a - m) * (-l).exp();
        -0.5 * z * z - l - HALF_LN_TAU
    };
    mean.iter().zip(log_std).zip(action).map(entry).sum()
}

/// Adds `weight · ∂ log π(action) / ∂(mean, log_std)` into `d_mean` and `d_log_std`.
///
/// # Panics
/// If the slices differ in length.
pub fn add_log_prob_grad(
    (mean, log_std, action): (&[f32], &[f32], &[f32]),
    weight: f32,
    d_mean: &mut [f32],
    d_log_std: &mut [f32],
) {
    let n = action.len();
    assert!(
        [mean.len(), log_std.len(), d_mean.len(), d_log_std.len()].iter().all(|&k| k == n),
        "one entry per action"
    );
    for j in 0..n {
        let inv_std = (-log_std[j]).exp();
        let z = (action[j] - mean[j]) * inv_std;
        d_mean[j] += weight * z * inv_std;
        d_log_std[j] += weight * (z * z - 1.0);
    }
}

/// Entropy of the Gaussian, the same in every state.
pub fn entropy(log_std: &[f32]) -> f32 {
    log_std.iter().map(|&l| l + HALF_LN_TAU + 0.5).sum()
}

/// PPO's per-sample objective `min(ρ·A, clip(ρ, 1 − ε, 1 + ε)·A)` for the ratio `ρ`, and its
/// derivative with respect to `log π` (`ρ·A` where the unclipped term is the minimum, 0 where
/// the clip holds the ratio: the sample then pulls no further).
pub fn clipped_surrogate(ratio: f32, advantage: f32, clip: f32) -> (f32, f32) {
    let unclipped = ratio * advantage;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantage;
    if unclipped <= clipped { (unclipped, unclipped) } else { (clipped, 0.0) }
}

/// The samples of one policy step.
#[derive(Debug, Clone, Copy)]
pub struct PolicyBatch<'a> {
    /// Actions as sampled (before the environment clips them), one row each.
    pub action: &'a Matrix,
    /// `log π_old(a | s)` at sampling time.
    pub old_log_prob: &'a [f32],
    /// Advantages, normalised over the rollout.
    pub advantage: &'a [f32],
}

/// PPO's policy loss on one batch and its gradients.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyLoss {
    /// `−mean(surrogate) − entropy_coef · entropy`, to minimise.
    pub loss: f32,
    /// Its gradient with respect to the mean, one row per sample.
    pub d_mean: Matrix,
    /// Its gradient with respect to the log-std.
    pub d_log_std: Vec<f32>,
    /// Fraction of samples whose ratio the clip held.
    pub clip_fraction: f32,
}

/// The loss of the Gaussian with means `mean` (one row per sample) and `log_std` on `batch`,
/// with clip `clip` and entropy weight `entropy_coef`.
///
/// # Panics
/// If `mean`, `batch.action` and the per-sample slices disagree in shape.
pub fn policy_loss(
    mean: &Matrix,
    log_std: &[f32],
    batch: &PolicyBatch<'_>,
    clip: f32,
    entropy_coef: f32,
) -> PolicyLoss {
    let (n, ad) = (mean.rows, mean.cols);
    assert_eq!((batch.action.rows, batch.action.cols), (n, ad), "one action row per mean row");
    assert_eq!((batch.old_log_prob.len(), batch.advantage.len()), (n, n), "one value per sample");
    let mut d_mean = Matrix::zeros(n, ad);
    let mut d_log_std = vec![-entropy_coef; ad];
    let (mut objective, mut clipped) = (0.0f64, 0usize);
    let inv_n = 1.0 / n.max(1) as f32;
    for i in 0..n {
        let (m, a) = (mean.row(i), batch.action.row(i));
        let ratio = (log_prob(m, log_std, a) - batch.old_log_prob[i]).exp();
        let (s, ds) = clipped_surrogate(ratio, batch.advantage[i], clip);
        objective += f64::from(s);
        clipped += usize::from(ds == 0.0 && batch.advantage[i] != 0.0);
        add_log_prob_grad((m, log_std, a), -ds * inv_n, d_mean.row_mut(i), &mut d_log_std);
    }
    PolicyLoss {
        loss: -(objective as f32) * inv_n - entropy_coef * entropy(log_std),
        d_mean,
        d_log_std,
        clip_fraction: clipped as f32 * inv_n,
    }
}
