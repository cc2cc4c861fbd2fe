//! PPO's gradients with respect to the policy mean and the log-std, against central finite
//! differences of independent `f64` formulas, as `nn_gradients.rs` checks the MLP's.
//!
//! Tolerance `1e-4 · (1 + |fd|)`, as there: the finite differences run in `f64` with step
//! `1e-6`, so the error is the `f32` gradient's own, a few products of O(1) values.
//!
//! The clipped objective has kinks where a ratio crosses `1 ± ε`. The old log-likelihoods are
//! drawn so that every ratio is at least 0.02 away from both (its log at least ~0.016), and a
//! probe of `1e-6` moves a log-likelihood by far less, so no probe crosses a kink. The draws
//! put ratios on both sides of the clip with both signs of advantage, so the test covers the
//! clipped (zero gradient) and the unclipped branches.

use host_trainer::nn::Matrix;
use host_trainer::ppo::{PolicyBatch, add_log_prob_grad, log_prob, policy_loss};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod support;
use support::{assert_grads_close, central_differences};

const CLIP: f64 = 0.2;
const KINK_MARGIN: f64 = 0.02;

fn log_prob64(mean: &[f64], log_std: &[f64], action: &[f64]) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let entry = |j: usize| {
        let var = (2.0 * log_std[j]).exp();
        -(action[j] - mean[j]).powi(2) / (2.0 * var) - 0.5 * (two_pi * var).ln()
    };
    (0..action.len()).map(entry).sum()
}

/// `−mean_i min(ρ_i A_i, clip(ρ_i) A_i) − c · Σ_j (ℓ_j + ln(2πe)/2)`, written from the paper.
fn loss64(mean: &[f64], log_std: &[f64], s: &Samples, entropy_coef: f64) -> f64 {
    let (n, ad) = (s.old.len(), log_std.len());
    let mut sum = 0.0;
    for i in 0..n {
        let row = |v: &[f64]| v[i * ad..(i + 1) * ad].to_vec();
        let ratio = (log_prob64(&row(mean), log_std, &row(&s.action)) - s.old[i]).exp();
        let a = s.adv[i];
        sum += (ratio * a).min(ratio.clamp(1.0 - CLIP, 1.0 + CLIP) * a);
    }
    let h: f64 = log_std.iter().map(|l| l + 0.5 * (2.0 * std::f64::consts::PI).ln() + 0.5).sum();
    -sum / n as f64 - entropy_coef * h
}

fn to64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

/// A batch: means in (−1, 1) like tanh outputs, actions around them, log-stds around −0.5.
struct Samples {
    mean: Vec<f32>,
    log_std: Vec<f32>,
    action: Vec<f64>,
    action32: Vec<f32>,
    old: Vec<f64>,
    old32: Vec<f32>,
    adv: Vec<f64>,
    adv32: Vec<f32>,
}

fn samples(n: usize, ad: usize, seed: u64) -> Samples {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mean: Vec<f32> = (0..n * ad).map(|_| rng.random_range(-0.9..0.9)).collect();
    let log_std: Vec<f32> = (0..ad).map(|_| rng.random_range(-1.0..0.0)).collect();
    let action32: Vec<f32> = mean.iter().map(|m| m + rng.random_range(-0.8..0.8)).collect();
    let mut old32 = Vec::with_capacity(n);
    for i in 0..n {
        let rows = |v: &[f32]| v[i * ad..(i + 1) * ad].to_vec();
        let logp = log_prob(&rows(&mean), &log_std, &rows(&action32));
        // Ratios spread over [0.6, 1.4], redrawn until clear of 1 ± ε.
        let ratio = loop {
            let r: f64 = rng.random_range(0.6..1.4);
            if ((r - (1.0 - CLIP)).abs()).min((r - (1.0 + CLIP)).abs()) >= KINK_MARGIN {
                break r;
            }
        };
        old32.push(logp - ratio.ln() as f32);
    }
    let adv32: Vec<f32> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
    Samples {
        action: to64(&action32),
        old: to64(&old32),
        adv: to64(&adv32),
        mean,
        log_std,
        action32,
        old32,
        adv32,
    }
}

#[test]
fn log_likelihood_gradient_matches_finite_differences() {
    let s = samples(1, 3, 1);
    let (m64, l64) = (to64(&s.mean), to64(&s.log_std));
    assert!(
        (f64::from(log_prob(&s.mean, &s.log_std, &s.action32)) - log_prob64(&m64, &l64, &s.action))
            .abs()
            < 1e-5,
        "log-likelihood"
    );
    let (mut dm, mut dl) = (vec![0.0; 3], vec![0.0; 3]);
    add_log_prob_grad((&s.mean, &s.log_std, &s.action32), 1.0, &mut dm, &mut dl);
    assert_grads_close(
        "d/dmean",
        &to64(&dm),
        &central_differences(&m64, |m| log_prob64(m, &l64, &s.action)),
    );
    assert_grads_close(
        "d/dlogstd",
        &to64(&dl),
        &central_differences(&l64, |l| log_prob64(&m64, l, &s.action)),
    );
}

fn check_policy_loss(n: usize, ad: usize, entropy_coef: f32, seed: u64) {
    let s = samples(n, ad, seed);
    let mean = Matrix::from_rows(n, ad, s.mean.clone());
    let action = Matrix::from_rows(n, ad, s.action32.clone());
    let batch = PolicyBatch { action: &action, old_log_prob: &s.old32, advantage: &s.adv32 };
    let got = policy_loss(&mean, &s.log_std, &batch, CLIP as f32, entropy_coef);
    let (m64, l64, c) = (to64(&s.mean), to64(&s.log_std), f64::from(entropy_coef));
    let want = loss64(&m64, &l64, &s, c);
    assert!((f64::from(got.loss) - want).abs() <= 1e-5 * (1.0 + want.abs()), "loss");
    let fd_mean = central_differences(&m64, |m| loss64(m, &l64, &s, c));
    assert_grads_close("d/dmean", &to64(&got.d_mean.data), &fd_mean);
    let fd_log_std = central_differences(&l64, |l| loss64(&m64, l, &s, c));
    assert_grads_close("d/dlogstd", &to64(&got.d_log_std), &fd_log_std);
    assert!(got.clip_fraction > 0.0 && got.clip_fraction < 1.0, "both branches covered");
    assert!(got.d_mean.data.contains(&0.0), "a clipped sample has no gradient");
}

#[test]
fn clipped_objective_gradient_matches_finite_differences() {
    check_policy_loss(16, 2, 0.0, 2);
}

#[test]
fn clipped_objective_with_entropy_gradient_matches_finite_differences() {
    check_policy_loss(24, 3, 0.01, 3);
}
