//! The Twin Neural Lyapunov Function: V and the Lyapunov-Q (Sec. III-A).
//!
//! **V.** A ReLU MLP with a linear scalar output, used as `V̂(s) = net(s) − net(s_o)`, so
//! `V̂(s_o) = 0` holds by construction; the saved network has `−net(s_o)` folded into its last
//! bias ([`Tnlf::export_v`]). The Lyapunov risk (Eq. 5) is then
//!
//! ```text
//! L = mean_i [ relu(m₊ − V̂(s_i)) + relu(m₊ − V̂(s′_i)) + relu(V̂(s′_i) − V̂(s_i) + m) ]
//! ```
//!
//! Its `V(s_o)²` term is identically zero and drops out. The positivity hinge is applied to `s′`
//! as well, because Table III counts `V(s′) > 0`. Positivity itself cannot be structural: the
//! monitor evaluates V with a linear last layer, so no output non-linearity may enforce it.
//! The decrease hinge is the paper's, on `V(s′) − V(s)`, not the authors' constant target of 0.2
//! (REFERENCE.md, bug 1).
//!
//! **Lyapunov-Q.** `LQ(s, a)` regresses `V̂(s′)` with V held fixed (Eq. 6); its Polyak target
//! network feeds the policy loss.

use serde::{Deserialize, Serialize};

use crate::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use crate::norm::{ObsNorm, concat};

/// Hinge margins of the Lyapunov risk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RiskMargins {
    /// `m` of the decrease hinge.
    pub decrease: f32,
    /// `m₊` of the positivity hinge.
    pub positive: f32,
}

/// The risk of one batch and what it satisfied.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Risk {
    /// The Lyapunov risk.
    pub loss: f32,
    /// Fraction of transitions with `V̂(s) > 0`, `V̂(s′) > 0` and `V̂(s′) < V̂(s)`.
    pub satisfied: f32,
}

/// Lyapunov risk of `out`, the raw network on the stacked rows `[s (n); s′ (n); s_o (1)]`;
/// writes dL/d`out` into `grad`.
///
/// # Panics
/// If `out` is not `(2n + 1) × 1`.
pub fn lyapunov_risk(out: &Matrix, n: usize, margins: RiskMargins, grad: &mut Matrix) -> Risk {
    assert_eq!((out.rows, out.cols), (2 * n + 1, 1), "stacked V outputs");
    *grad = Matrix::zeros(out.rows, 1);
    let sink = out.data[2 * n];
    let w = 1.0 / n as f32;
    let (mut loss, mut ok) = (0.0f64, 0usize);
    for i in 0..n {
        let (v, vn) = (out.data[i] - sink, out.data[n + i] - sink);
        for (row, val) in [(i, v), (n + i, vn)] {
            let h = margins.positive - val;
            if h > 0.0 {
                loss += f64::from(h);
                grad.data[row] -= w;
                grad.data[2 * n] += w;
            }
        }
        let d = vn - v + margins.decrease;
        if d > 0.0 {
            loss += f64::from(d);
            grad.data[n + i] += w;
            grad.data[i] -= w;
        }
        ok += usize::from(v > 0.0 && vn > 0.0 && vn < v);
    }
    Risk { loss: (loss / n as f64) as f32, satisfied: ok as f32 / n as f32 }
}

/// Losses of one TNLF update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TnlfStats {
    /// V's risk and satisfaction (before its step).
    pub risk: Risk,
    /// Mean squared error of the Lyapunov-Q.
    pub lq_loss: f32,
}

/// V, the Lyapunov-Q, its target, their optimisers and the sink.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Tnlf {
    /// The raw V network on normalised inputs (see the module docs for `V̂`).
    pub v: Mlp,
    /// The Lyapunov-Q on `[normalised s, a]`.
    pub lq: Mlp,
    /// Polyak target of `lq`.
    pub lq_target: Mlp,
    v_opt: Adam,
    lq_opt: Adam,
    /// The normalised sink observation, one row.
    pub sink: Matrix,
    /// Hinge margins.
    pub margins: RiskMargins,
}

/// Sizes and optimiser settings of a [`Tnlf`].
#[derive(Debug, Clone, PartialEq)]
pub struct TnlfShape {
    /// Observation length.
    pub obs_dim: usize,
    /// Action length.
    pub action_dim: usize,
    /// Hidden widths of both networks.
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f32,
    /// Gradient-norm clip (0 disables).
    pub clip: f32,
}

fn sizes(input: usize, hidden: &[usize], output: usize) -> Vec<usize> {
    std::iter::once(input).chain(hidden.iter().copied()).chain(std::iter::once(output)).collect()
}

/// Adam with the clip when it is positive.
pub(crate) fn adam(net: &Mlp, lr: f32, clip: f32) -> Adam {
    let a = Adam::new(net, lr);
    if clip > 0.0 { a.with_clip(clip) } else { a }
}

impl Tnlf {
    /// Fresh networks; `sink` is the raw sink observation.
    pub fn new(
        shape: &TnlfShape,
        sink: &[f32],
        norm: &ObsNorm,
        margins: RiskMargins,
        rng: &mut impl rand::Rng,
    ) -> Tnlf {
        let (relu, id) = (Activation::Relu, Activation::Identity);
        let v = Mlp::new(&sizes(shape.obs_dim, &shape.hidden, 1), relu, id, rng);
        let lq =
            Mlp::new(&sizes(shape.obs_dim + shape.action_dim, &shape.hidden, 1), relu, id, rng);
        Tnlf {
            v_opt: adam(&v, shape.lr, shape.clip),
            lq_opt: adam(&lq, shape.lr, shape.clip),
            lq_target: lq.clone(),
            v,
            lq,
            sink: norm.apply(&Matrix::from_rows(1, sink.len(), sink.to_vec())),
            margins,
        }
    }

    /// `V̂` on normalised observations, one column.
    pub fn value(&self, nobs: &Matrix) -> Matrix {
        let sink = self.v.forward(&self.sink).data[0];
        let mut out = self.v.forward(nobs);
        out.data.iter_mut().for_each(|v| *v -= sink);
        out
    }

    /// One step of V on the Lyapunov risk, then one of the Lyapunov-Q towards the updated
    /// `V̂(s′)`; all inputs normalised.
    pub fn update(&mut self, nobs: &Matrix, action: &Matrix, nnext: &Matrix) -> TnlfStats {
        let n = nobs.rows;
        let mut stacked = nobs.clone();
        stacked.data.extend_from_slice(&nnext.data);
        stacked.data.extend_from_slice(&self.sink.data);
        stacked.rows = 2 * n + 1;
        let (mut tape, mut grad) = (Tape::default(), Matrix::zeros(0, 0));
        let mut grads = Grads::zeros_like(&self.v);
        let risk =
            lyapunov_risk(self.v.forward_train(&stacked, &mut tape), n, self.margins, &mut grad);
        self.v.backward(&tape, &grad, &mut grads, None);
        self.v_opt.step(&mut self.v, &grads);

        let target = self.value(nnext);
        let input = concat(nobs, action);
        let mut grads = Grads::zeros_like(&self.lq);
        let lq_loss = mse_grad(self.lq.forward_train(&input, &mut tape), &target, &mut grad);
        self.lq.backward(&tape, &grad, &mut grads, None);
        self.lq_opt.step(&mut self.lq, &grads);
        TnlfStats { risk, lq_loss }
    }

    /// Polyak step of the Lyapunov-Q target.
    pub fn polyak(&mut self, tau: f32) {
        self.lq_target.polyak_from(&self.lq, tau);
    }

    /// V on raw observations with `V(s_o) = 0` folded in: input scaling into the first layer,
    /// `−net(s_o)` into the last bias.
    pub fn export_v(&self, norm: &ObsNorm) -> Mlp {
        let mut v = norm.fold_into(&self.v);
        let sink = self.v.forward(&self.sink).data[0];
        let last = v.layers.last_mut().expect("V has layers");
        last.bias[0] -= sink;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn risk_gradient_matches_finite_differences() {
        let n = 3;
        let out = Matrix::from_rows(7, 1, vec![0.5, -0.2, 0.9, 0.4, 0.1, 1.2, 0.05]);
        let m = RiskMargins { decrease: 0.01, positive: 0.02 };
        let mut g = Matrix::zeros(0, 0);
        let base = lyapunov_risk(&out, n, m, &mut g);
        let mut scratch = Matrix::zeros(0, 0);
        for k in 0..7 {
            let mut p = out.clone();
            p.data[k] += 1e-3;
            let up = lyapunov_risk(&p, n, m, &mut scratch).loss;
            let fd = (up - base.loss) / 1e-3;
            assert!((fd - g.data[k]).abs() < 1e-2, "row {k}: fd {fd} analytic {}", g.data[k]);
        }
        // Row 0: V̂ = 0.45 > V̂′ = 0.35 > 0 holds; row 1 fails positivity; row 2 fails decrease.
        assert!((base.satisfied - 1.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn exported_v_is_zero_at_the_sink() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(4);
        let norm = ObsNorm { mean: vec![0.1, 9.0], std: vec![2.0, 0.5] };
        let shape =
            TnlfShape { obs_dim: 2, action_dim: 2, hidden: vec![16, 16], lr: 1e-3, clip: 0.0 };
        let sink = [0.0, 9.81];
        let t =
            Tnlf::new(&shape, &sink, &norm, RiskMargins { decrease: 0.0, positive: 0.0 }, &mut rng);
        let v = t.export_v(&norm);
        let at_sink = v.forward(&Matrix::from_rows(1, 2, sink.to_vec())).data[0];
        assert!(at_sink.abs() < 1e-5, "{at_sink}");
        let x = Matrix::from_rows(1, 2, vec![0.7, 9.5]);
        let want = t.value(&norm.apply(&x)).data[0];
        assert!((v.forward(&x).data[0] - want).abs() < 1e-4);
    }
}
