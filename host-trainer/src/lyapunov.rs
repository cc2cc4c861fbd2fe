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
//! Its `V(s_o)²` term is identically zero at the structural sink and drops out there; it is kept,
//! with weight `w`, at the robot's real rest states `r_j` (goal reached, at rest, random headings):
//! `+ w · mean_j V̂(r_j)²`. The sink's magnetometer follows the authors' convention of 0, but a
//! resting robot reads `|m| = 0.5` in some heading, and a V that is zero only at `s_o` sits far
//! above zero where the monitor needs it small (`results/point-shipped.md`). The positivity hinge is applied to `s′`
//! as well, because Table III counts `V(s′) > 0`. With the network form positivity is not
//! structural: the int8 network's last layer is linear.
//! The decrease hinge is the paper's, on `V(s′) − V(s)`, not the authors' constant target of 0.2
//! (REFERENCE.md, bug 1).
//!
//! **Goal floor.** Optionally, `+ mean_j relu(k·‖g_j‖ − V̂(x_j))` over states `x_j` drawn
//! uniformly from the box the radius table is certified over (goal vector `g_j`). Trajectory data
//! say nothing about most of that box (a magnetometer off its circle, speeds no run reached), and
//! wherever V dips low far from the goal, the level set's projection, hence every radius, grows.
//! With the floor, `{V ≤ C}` lies within `‖g‖ ≤ C / k` wherever the hinge holds.
//!
//! **Cone form.** Optionally ([`Tnlf::with_cone`]), V is `|V̂(s)| + k·‖g‖`
//! (`monitor_core::form`, which the monitor applies in `f32` after the int8 network): `V ≥ 0`,
//! `V(s_o) = 0` and `V ≥ k·‖g‖` then hold on every state, so `{V ≤ C}` lies within
//! `‖g‖ ≤ C / k` with no loss over the box, and the network need not carry the rise with the
//! goal distance, which narrows its range and so its int8 error. The risk above is taken on
//! the formed values; its gradient passes through `|·|` by the sign of `V̂`.
//!
//! **Blind inputs.** V may ignore chosen observation columns: their first-layer weights start at
//! zero and never receive a gradient. A Lyapunov function is a function of the state; the
//! accelerometer reads the applied force, not the state, and its coarse int8 step would enter
//! the quantization error of every candidate.
//!
//! **Lyapunov-Q.** `LQ(s, a)` regresses `V̂(s′)` with V held fixed (Eq. 6); its Polyak target
//! network feeds the policy loss.

use serde::{Deserialize, Serialize};

use monitor_core::LyapunovForm;

use crate::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use crate::norm::{ObsNorm, concat};
use crate::v_function::{VFunction, net_slope};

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

/// Lyapunov risk of `out`, the raw network on the stacked rows
/// `[s (n); s′ (n); s_o (1); r (m)]` with `m` rest states weighted by `rest_weight`; writes
/// dL/d`out` into `grad`.
///
/// # Panics
/// If `out` is not one column of at least `2n + 1` rows.
pub fn lyapunov_risk(
    out: &Matrix,
    n: usize,
    margins: RiskMargins,
    rest_weight: f32,
    grad: &mut Matrix,
) -> Risk {
    assert!(out.cols == 1 && out.rows > 2 * n, "stacked V outputs");
    *grad = Matrix::zeros(out.rows, 1);
    let sink = out.data[2 * n];
    let w = 1.0 / n as f32;
    let rest_loss = rest_risk(out, 2 * n, rest_weight, grad);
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
    Risk { loss: (loss / n as f64) as f32 + rest_loss, satisfied: ok as f32 / n as f32 }
}

/// `weight · mean_j V̂(r_j)²` over the rows after the sink row `sink_row`, and its gradient.
fn rest_risk(out: &Matrix, sink_row: usize, weight: f32, grad: &mut Matrix) -> f32 {
    let m = out.rows - sink_row - 1;
    if m == 0 || weight == 0.0 {
        return 0.0;
    }
    let sink = out.data[sink_row];
    let w = weight / m as f32;
    let mut loss = 0.0f64;
    for j in sink_row + 1..out.rows {
        let v = out.data[j] - sink;
        loss += f64::from(w * v * v);
        grad.data[j] += 2.0 * w * v;
        grad.data[sink_row] -= 2.0 * w * v;
    }
    loss as f32
}

/// `mean_j relu(slope·norm_j − V̂_j)` of `out`, the raw network on `[s_o (1); x (m)]` with goal
/// norms `norms` (m); writes dL/d`out` into `grad`.
///
/// # Panics
/// If `out` does not have `norms.len() + 1` rows.
pub fn floor_risk(out: &Matrix, norms: &[f32], slope: f32, grad: &mut Matrix) -> f32 {
    assert_eq!((out.rows, out.cols), (norms.len() + 1, 1), "stacked V outputs");
    *grad = Matrix::zeros(out.rows, 1);
    let w = 1.0 / norms.len().max(1) as f32;
    let mut loss = 0.0f64;
    for (j, &norm) in norms.iter().enumerate() {
        let h = slope * norm - (out.data[j + 1] - out.data[0]);
        if h > 0.0 {
            loss += f64::from(w * h);
            grad.data[j + 1] -= w;
            grad.data[0] += w;
        }
    }
    loss as f32
}

/// Box states on which V must rise at least `slope` per metre of goal distance (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalFloor {
    /// Raw box states, one row each, cycled through in order.
    pub pool: Matrix,
    /// V per metre of goal distance.
    pub slope: f32,
    /// Rows per update.
    pub batch: usize,
}

/// Losses of one TNLF update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TnlfStats {
    /// V's risk and satisfaction (before its step).
    pub risk: Risk,
    /// Mean squared error of the Lyapunov-Q.
    pub lq_loss: f32,
    /// The goal-floor loss (0 without a floor).
    pub floor_loss: f32,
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
    /// Raw anchor rows: the sink observation `s_o`, then the rest states.
    anchors_raw: Matrix,
    /// The anchor rows under the current input scaling.
    anchors: Matrix,
    /// Hinge margins.
    pub margins: RiskMargins,
    /// Weight of the rest-state term.
    pub rest_weight: f32,
    /// Observation columns V ignores.
    blind: Vec<usize>,
    /// The goal floor, if any.
    floor: Option<GoalFloor>,
    /// Its pool under the current input scaling.
    floor_norm: Matrix,
    /// The pool row the next update starts at.
    floor_cursor: usize,
    /// How V is formed from `V̂`'s network difference (module docs).
    #[serde(default)]
    form: LyapunovForm,
    /// Mean and standard deviation of the two goal columns, to read raw goal vectors back
    /// from normalised rows.
    #[serde(default = "identity_goal_scale")]
    goal_scale: [(f32, f32); 2],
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
    /// Fresh networks; `sink` is the raw sink observation. No rest states: see
    /// [`Tnlf::with_rest`].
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
            anchors: norm.apply(&Matrix::from_rows(1, sink.len(), sink.to_vec())),
            anchors_raw: Matrix::from_rows(1, sink.len(), sink.to_vec()),
            margins,
            rest_weight: 0.0,
            blind: Vec::new(),
            floor: None,
            floor_norm: Matrix::zeros(0, 0),
            floor_cursor: 0,
            form: LyapunovForm::Network,
            goal_scale: goal_scale(norm),
        }
    }

    /// Forms V as the cone `|V̂| + slope·‖g‖` (module docs).
    ///
    /// # Panics
    /// With a goal floor (see [`Tnlf::with_floor`]).
    pub fn with_cone(mut self, slope: f32) -> Tnlf {
        assert!(self.floor.is_none(), "the goal floor and the cone form exclude each other");
        self.form = LyapunovForm::Cone { slope };
        self
    }

    /// Adds the goal floor (module docs).
    ///
    /// # Panics
    /// With the cone form: the floor hinges the network's `V̂`, and would make it carry the
    /// rise with the goal distance that the cone already adds.
    pub fn with_floor(mut self, floor: GoalFloor, norm: &ObsNorm) -> Tnlf {
        assert_eq!(
            self.form,
            LyapunovForm::Network,
            "the goal floor and the cone form exclude each other"
        );
        self.floor = Some(floor);
        self.set_norm(norm);
        self
    }

    /// Makes V ignore the observation columns `cols` (module docs).
    ///
    /// # Panics
    /// If a column is not below the observation length.
    pub fn with_blind_inputs(mut self, cols: &[usize]) -> Tnlf {
        self.blind = cols.to_vec();
        if let Some(first) = self.v.layers.first_mut() {
            first.zero_inputs(cols);
        }
        self
    }

    /// Adds the raw rest states `rest` (rows of the observation length) with `weight`.
    pub fn with_rest(mut self, rest: &[Vec<f32>], weight: f32, norm: &ObsNorm) -> Tnlf {
        for row in rest {
            self.anchors_raw.data.extend_from_slice(row);
            self.anchors_raw.rows += 1;
        }
        self.rest_weight = weight;
        self.set_norm(norm);
        self
    }

    /// Rescales the anchors to a new input scaling.
    pub fn set_norm(&mut self, norm: &ObsNorm) {
        self.goal_scale = goal_scale(norm);
        self.anchors = norm.apply(&self.anchors_raw);
        if let Some(f) = &self.floor {
            self.floor_norm = norm.apply(&f.pool);
        }
    }

    /// The normalised sink observation, one row.
    pub fn sink(&self) -> Matrix {
        Matrix::from_rows(1, self.anchors.cols, self.anchors.data[..self.anchors.cols].to_vec())
    }

    /// V on normalised observations, one column.
    pub fn value(&self, nobs: &Matrix) -> Matrix {
        let sink = self.v.forward(&self.sink()).data[0];
        let mut out = self.v.forward(nobs);
        for (r, v) in out.data.iter_mut().enumerate() {
            *v = self.form.value(*v - sink, self.goal2(nobs.row(r)));
        }
        out
    }

    /// `‖g‖²` of the raw goal vector of the normalised row `row`.
    fn goal2(&self, row: &[f32]) -> f32 {
        let [(m0, s0), (m1, s1)] = self.goal_scale;
        let (gx, gy) = (row[0] * s0 + m0, row[1] * s1 + m1);
        gx * gx + gy * gy
    }

    /// The risk of the stacked network outputs `out` (rows of `stacked`, the sink at
    /// `sink_row`) under the form: the risk functions see `V + net(s_o)` in place of each
    /// output, and their gradient is chained back through `|·|` and the cone.
    fn formed<R>(
        &self,
        stacked: &Matrix,
        out: &Matrix,
        sink_row: usize,
        grad: &mut Matrix,
        risk: impl FnOnce(&Matrix, &mut Matrix) -> R,
    ) -> R {
        let sink = out.data[sink_row];
        let mut shown = out.clone();
        let mut signs = vec![1.0f32; out.rows];
        for (r, (v, sign)) in shown.data.iter_mut().zip(&mut signs).enumerate() {
            if r != sink_row {
                let h = *v - sink;
                *sign = net_slope(self.form, h);
                *v = self.form.value(h, self.goal2(stacked.row(r))) + sink;
            }
        }
        let result = risk(&shown, grad);
        let mut to_sink = 0.0;
        for (r, (g, sign)) in grad.data.iter_mut().zip(&signs).enumerate() {
            if r != sink_row {
                to_sink += *g * (1.0 - sign);
                *g *= sign;
            }
        }
        grad.data[sink_row] += to_sink;
        result
    }

    /// One step of V on the Lyapunov risk, then one of the Lyapunov-Q towards the updated
    /// `V̂(s′)`; all inputs normalised.
    pub fn update(&mut self, nobs: &Matrix, action: &Matrix, nnext: &Matrix) -> TnlfStats {
        let n = nobs.rows;
        let mut stacked = nobs.clone();
        stacked.data.extend_from_slice(&nnext.data);
        stacked.data.extend_from_slice(&self.anchors.data);
        stacked.rows = 2 * n + self.anchors.rows;
        let (mut tape, mut grad) = (Tape::default(), Matrix::zeros(0, 0));
        let mut grads = Grads::zeros_like(&self.v);
        let out = self.v.forward_train(&stacked, &mut tape).clone();
        let (margins, rest_weight) = (self.margins, self.rest_weight);
        let risk = self.formed(&stacked, &out, 2 * n, &mut grad, |shown, grad| {
            lyapunov_risk(shown, n, margins, rest_weight, grad)
        });
        self.v.backward(&tape, &grad, &mut grads, None);
        let floor_loss = self.add_floor_grads(&mut tape, &mut grads);
        grads.zero_inputs(&self.blind);
        self.v_opt.step(&mut self.v, &grads);

        let target = self.value(nnext);
        let input = concat(nobs, action);
        let mut grads = Grads::zeros_like(&self.lq);
        let lq_loss = mse_grad(self.lq.forward_train(&input, &mut tape), &target, &mut grad);
        self.lq.backward(&tape, &grad, &mut grads, None);
        self.lq_opt.step(&mut self.lq, &grads);
        TnlfStats { risk, lq_loss, floor_loss }
    }

    /// The goal floor's gradient on the next pool rows, added to `grads`; returns its loss.
    fn add_floor_grads(&mut self, tape: &mut Tape, grads: &mut Grads) -> f32 {
        let Some(floor) = &self.floor else { return 0.0 };
        let (rows, cols) = (floor.pool.rows, floor.pool.cols);
        let take: Vec<usize> =
            (0..floor.batch.min(rows)).map(|k| (self.floor_cursor + k) % rows).collect();
        self.floor_cursor = (self.floor_cursor + take.len()) % rows.max(1);
        let mut stacked = self.sink();
        let mut norms = Vec::with_capacity(take.len());
        for &r in &take {
            stacked.data.extend_from_slice(&self.floor_norm.data[r * cols..(r + 1) * cols]);
            norms.push(floor.pool.data[r * cols].hypot(floor.pool.data[r * cols + 1]));
        }
        stacked.rows += take.len();
        let mut grad = Matrix::zeros(0, 0);
        let loss = floor_risk(self.v.forward_train(&stacked, tape), &norms, floor.slope, &mut grad);
        let mut floor_grads = Grads::zeros_like(&self.v);
        self.v.backward(tape, &grad, &mut floor_grads, None);
        grads.add(&floor_grads);
        loss
    }

    /// Polyak step of the Lyapunov-Q target.
    pub fn polyak(&mut self, tau: f32) {
        self.lq_target.polyak_from(&self.lq, tau);
    }

    /// V on raw observations with `V(s_o) = 0` folded in: input scaling into the first layer,
    /// `−net(s_o)` into the last bias.
    pub fn export_v(&self, norm: &ObsNorm) -> VFunction {
        let mut v = norm.fold_into(&self.v);
        let sink = self.v.forward(&self.sink()).data[0];
        let last = v.layers.last_mut().expect("V has layers");
        last.bias[0] -= sink;
        VFunction { net: v, form: self.form }
    }
}

/// The goal scaling of a checkpoint saved before the cone form existed; [`Tnlf::set_norm`]
/// replaces it.
fn identity_goal_scale() -> [(f32, f32); 2] {
    [(0.0, 1.0); 2]
}

/// Mean and standard deviation of the goal columns of `norm` (identity if it has fewer).
fn goal_scale(norm: &ObsNorm) -> [(f32, f32); 2] {
    let col = |i: usize| {
        (norm.mean.get(i).copied().unwrap_or(0.0), norm.std.get(i).copied().unwrap_or(1.0))
    };
    [col(0), col(1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn risk_gradient_matches_finite_differences() {
        let n = 3;
        let out = Matrix::from_rows(9, 1, vec![0.5, -0.2, 0.9, 0.4, 0.1, 1.2, 0.05, 0.3, -0.4]);
        let m = RiskMargins { decrease: 0.01, positive: 0.02 };
        let mut g = Matrix::zeros(0, 0);
        let base = lyapunov_risk(&out, n, m, 0.7, &mut g);
        let mut scratch = Matrix::zeros(0, 0);
        for k in 0..9 {
            let mut p = out.clone();
            p.data[k] += 1e-3;
            let up = lyapunov_risk(&p, n, m, 0.7, &mut scratch).loss;
            let fd = (up - base.loss) / 1e-3;
            assert!((fd - g.data[k]).abs() < 1e-2, "row {k}: fd {fd} analytic {}", g.data[k]);
        }
        // Row 0: V̂ = 0.45 > V̂′ = 0.35 > 0 holds; row 1 fails positivity; row 2 fails decrease.
        assert!((base.satisfied - 1.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn cone_risk_gradient_matches_finite_differences() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(6);
        let shape = TnlfShape { obs_dim: 3, action_dim: 1, hidden: vec![4], lr: 1e-3, clip: 0.0 };
        let m = RiskMargins { decrease: 0.01, positive: 0.02 };
        let norm = ObsNorm { mean: vec![0.1, -0.2, 0.0], std: vec![2.0, 0.5, 1.0] };
        let t = Tnlf::new(&shape, &[0.0; 3], &norm, m, &mut rng).with_cone(2.0);
        let (n, rows) = (2, 6);
        let stacked = Matrix::from_rows(
            rows,
            3,
            vec![
                0.3, 0.1, 1.0, -0.4, 0.2, 0.0, 0.2, 0.3, 1.0, -0.1, 0.1, 0.5, 0.0, 0.0, 0.0, 0.1,
                0.4, 0.0,
            ],
        );
        let out = Matrix::from_rows(rows, 1, vec![0.5, -0.9, 0.35, -0.2, 0.1, 0.3]);
        let risk = |o: &Matrix, g: &mut Matrix| {
            t.formed(&stacked, o, 2 * n, g, |shown, g| lyapunov_risk(shown, n, m, 0.7, g))
        };
        let mut g = Matrix::zeros(0, 0);
        let base = risk(&out, &mut g).loss;
        let mut scratch = Matrix::zeros(0, 0);
        for k in 0..rows {
            let mut p = out.clone();
            p.data[k] += 1e-3;
            let fd = (risk(&p, &mut scratch).loss - base) / 1e-3;
            assert!((fd - g.data[k]).abs() < 1e-2, "row {k}: fd {fd} analytic {}", g.data[k]);
        }
        // The cone: V of a row is |out − out(s_o)| + 2·‖g‖ on the raw goal vector.
        let v = t.value(&stacked);
        assert!(v.data.iter().all(|&x| x >= 0.0), "{v:?}");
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
        // The cone is formed on the raw goal column, in training as in the export.
        let t = t.with_cone(3.0);
        let (v, want) = (t.export_v(&norm), t.value(&norm.apply(&x)).data[0]);
        assert_eq!(v.form, LyapunovForm::Cone { slope: 3.0 });
        assert!((v.forward(&x).data[0] - want).abs() < 1e-4, "{} {want}", v.forward(&x).data[0]);
    }

    #[test]
    fn floor_gradient_matches_finite_differences() {
        // Sink 0.1; rows: V̂ 0.9 ≥ 2·0.3 holds, V̂ 0.1 < 2·0.5 and V̂ −0.3 < 2·0.2 fail.
        let out = Matrix::from_rows(4, 1, vec![0.1, 1.0, 0.2, -0.2]);
        let norms = [0.3, 0.5, 0.2];
        let mut g = Matrix::zeros(0, 0);
        let base = floor_risk(&out, &norms, 2.0, &mut g);
        assert!((base - (0.9 + 0.7) / 3.0).abs() < 1e-6, "{base}");
        let mut scratch = Matrix::zeros(0, 0);
        for k in 0..4 {
            let mut p = out.clone();
            p.data[k] += 1e-3;
            let fd = (floor_risk(&p, &norms, 2.0, &mut scratch) - base) / 1e-3;
            assert!((fd - g.data[k]).abs() < 1e-2, "row {k}: fd {fd} analytic {}", g.data[k]);
        }
    }

    #[test]
    fn blind_inputs_never_reach_v() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let norm = ObsNorm::identity(3);
        let shape = TnlfShape { obs_dim: 3, action_dim: 1, hidden: vec![8], lr: 1e-2, clip: 0.0 };
        let margins = RiskMargins { decrease: 0.01, positive: 0.01 };
        let rest = [vec![0.0, 0.0, 0.7], vec![0.0, 0.0, -0.4]];
        let mut t = Tnlf::new(&shape, &[0.0; 3], &norm, margins, &mut rng)
            .with_rest(&rest, 1.0, &norm)
            .with_blind_inputs(&[2]);
        let s = Matrix::from_rows(2, 3, vec![0.5, 0.1, 0.3, -0.2, 0.4, -0.9]);
        let next = Matrix::from_rows(2, 3, vec![0.4, 0.1, -0.5, -0.1, 0.3, 0.2]);
        for _ in 0..50 {
            t.update(&s, &Matrix::zeros(2, 1), &next);
        }
        let probe = |z: f32| t.value(&Matrix::from_rows(1, 3, vec![0.3, -0.2, z])).data[0];
        assert_eq!(probe(-5.0), probe(5.0));
        assert_ne!(t.value(&s).data[0], t.value(&next).data[0], "V still trains");
    }
}
