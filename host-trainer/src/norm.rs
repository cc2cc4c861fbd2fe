//! Fixed per-dimension input scaling, folded into the first layer before a network is saved.
//!
//! The statistics are measured once, on the uniform-random warm-up transitions, and then frozen:
//! a running normaliser would move the input of every network under the critics' feet, and a
//! frozen affine map folds exactly into the first layer (`W' = W·diag(1/σ)`,
//! `b' = b − W'·μ`), so the saved networks take the raw observation as monitor-core expects.

use serde::{Deserialize, Serialize};

use crate::nn::{Matrix, Mlp};

/// Smallest standard deviation used for scaling: a dimension that hardly moved during warm-up
/// (the accelerometer's z at rest) must not get a huge first-layer weight after folding.
pub const MIN_STD: f32 = 0.1;

/// `x ↦ (x − mean) / std` per observation dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObsNorm {
    /// Per-dimension mean.
    pub mean: Vec<f32>,
    /// Per-dimension standard deviation, at least [`MIN_STD`].
    pub std: Vec<f32>,
}

impl ObsNorm {
    /// The identity map on `dim` dimensions.
    pub fn identity(dim: usize) -> ObsNorm {
        ObsNorm { mean: vec![0.0; dim], std: vec![1.0; dim] }
    }

    /// Statistics of the rows of `samples` (`dim` values each).
    ///
    /// # Panics
    /// If `samples` is empty or not a multiple of `dim` long.
    pub fn fit(samples: &[f32], dim: usize) -> ObsNorm {
        assert!(!samples.is_empty() && samples.len().is_multiple_of(dim), "rows of {dim} values");
        let n = (samples.len() / dim) as f64;
        let mut mean = vec![0.0f64; dim];
        let mut sq = vec![0.0f64; dim];
        for row in samples.chunks_exact(dim) {
            for (j, &x) in row.iter().enumerate() {
                mean[j] += f64::from(x);
                sq[j] += f64::from(x) * f64::from(x);
            }
        }
        let mean: Vec<f64> = mean.iter().map(|m| m / n).collect();
        let std = sq
            .iter()
            .zip(&mean)
            .map(|(s, m)| ((s / n - m * m).max(0.0).sqrt() as f32).max(MIN_STD));
        ObsNorm { mean: mean.iter().map(|&m| m as f32).collect(), std: std.collect() }
    }

    /// Dimensions.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Scales the first `dim()` columns of every row of `x`, leaving any further columns (the
    /// action part of a critic's input) unchanged.
    pub fn apply(&self, x: &Matrix) -> Matrix {
        let mut y = x.clone();
        for row in y.data.chunks_exact_mut(x.cols) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
        y
    }

    /// `net` rewritten to take raw inputs: `fold(net)(x) == net(apply(x))` up to rounding.
    pub fn fold_into(&self, net: &Mlp) -> Mlp {
        let mut out = net.clone();
        let first = &mut out.layers[0];
        let cols = first.inputs;
        for o in 0..first.outputs {
            let row = &mut first.weight[o * cols..(o + 1) * cols];
            let mut shift = 0.0f64;
            for ((w, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *w /= s;
                shift += f64::from(*w) * f64::from(*m);
            }
            first.bias[o] = (f64::from(first.bias[o]) - shift) as f32;
        }
        out
    }
}

/// `[a | b]`, row by row.
///
/// # Panics
/// If the row counts differ.
pub fn concat(a: &Matrix, b: &Matrix) -> Matrix {
    assert_eq!(a.rows, b.rows, "concatenating {} rows with {}", a.rows, b.rows);
    let mut data = Vec::with_capacity(a.rows * (a.cols + b.cols));
    for r in 0..a.rows {
        data.extend_from_slice(a.row(r));
        data.extend_from_slice(b.row(r));
    }
    Matrix::from_rows(a.rows, a.cols + b.cols, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Activation;
    use rand::SeedableRng;

    #[test]
    fn folding_matches_scaling() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let net = Mlp::new(&[3, 8, 1], Activation::Relu, Activation::Identity, &mut rng);
        let samples = [1.0, 9.8, -2.0, 3.0, 9.81, 4.0, -1.0, 9.79, 0.5];
        let norm = ObsNorm::fit(&samples, 3);
        assert!((norm.mean[1] - 9.8).abs() < 1e-4);
        assert_eq!(norm.std[1], MIN_STD);
        let x = Matrix::from_rows(2, 3, vec![0.3, 9.7, 1.0, -4.0, 10.0, 2.0]);
        let want = net.forward(&norm.apply(&x));
        let got = norm.fold_into(&net).forward(&x);
        for (a, b) in want.data.iter().zip(&got.data) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }
}
