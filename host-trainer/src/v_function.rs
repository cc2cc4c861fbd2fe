//! V as the monitor forms it: a float network on raw observations and the
//! [`LyapunovForm`] that turns its output into V (`monitor_core::form`).
//!
//! Every host measure of V (Table III, the radius table, the quantization
//! error, the independent check) goes through [`VFunction::forward`], which
//! forms each value with the same [`LyapunovForm::value`] the monitor calls,
//! on the goal vector in the first two columns.

use monitor_core::LyapunovForm;
use serde::{Deserialize, Serialize};

use crate::nn::{Matrix, Mlp};

/// A float V network and its form; `v.json` of a saved model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VFunction {
    /// The network on raw observations, `V(s_o) = 0` folded in.
    #[serde(flatten)]
    pub net: Mlp,
    /// How V is formed from its output; models saved before the form existed
    /// are [`LyapunovForm::Network`].
    #[serde(default)]
    pub form: LyapunovForm,
}

impl VFunction {
    /// V of the network's output as it is.
    pub fn network(net: Mlp) -> Self {
        Self { net, form: LyapunovForm::Network }
    }

    /// V on the rows of `x`, one column.
    pub fn forward(&self, x: &Matrix) -> Matrix {
        let mut out = self.net.forward(x);
        self.form_in_place(x, &mut out.data);
        out
    }

    /// Forms the network outputs `net` of the rows of `x` into V.
    pub fn form_in_place(&self, x: &Matrix, net: &mut [f32]) {
        for (r, n) in net.iter_mut().enumerate() {
            let row = x.row(r);
            *n = self.form.value(*n, row[0] * row[0] + row[1] * row[1]);
        }
    }

    /// `∂V/∂n` at the network output `net` ([`net_slope`]).
    pub fn net_slope(&self, net: f32) -> f32 {
        net_slope(self.form, net)
    }

    /// `∂V/∂g` of the cone's `k·‖g‖` at the goal vector `g` (0 at the sink).
    pub fn goal_gradient(&self, g: [f32; 2]) -> [f32; 2] {
        let LyapunovForm::Cone { slope } = self.form else { return [0.0; 2] };
        let norm = g[0].hypot(g[1]);
        if norm > 0.0 { [slope * g[0] / norm, slope * g[1] / norm] } else { [0.0; 2] }
    }
}

/// `∂V/∂n` of `form` at the network output `net`: the sign the cone's `|n|` gives it (+1 at
/// 0, where either side serves a descent or an ascent).
pub fn net_slope(form: LyapunovForm, net: f32) -> f32 {
    match form {
        LyapunovForm::Cone { .. } if net < 0.0 => -1.0,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Activation;

    fn net(rng_seed: u64) -> Mlp {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(rng_seed);
        Mlp::new(&[3, 8, 1], Activation::Relu, Activation::Identity, &mut rng)
    }

    #[test]
    fn the_cone_is_formed_on_the_goal_columns() {
        let v = VFunction { net: net(1), form: LyapunovForm::Cone { slope: 5.0 } };
        let x = Matrix::from_rows(2, 3, vec![0.3, 0.4, 1.0, 0.0, 0.0, -2.0]);
        let raw = v.net.forward(&x);
        let formed = v.forward(&x);
        assert!((formed.data[0] - (raw.data[0].abs() + 2.5)).abs() < 1e-6);
        assert_eq!(formed.data[1], raw.data[1].abs());
    }

    #[test]
    fn gradients_match_finite_differences() {
        let v = VFunction { net: net(2), form: LyapunovForm::Cone { slope: 3.0 } };
        let x = [0.2f32, -0.5, 0.7];
        let at = |x: &[f32]| v.forward(&Matrix::from_rows(1, 3, x.to_vec())).data[0];
        let n = v.net.forward(&Matrix::from_rows(1, 3, x.to_vec())).data[0];
        let g = v.goal_gradient([x[0], x[1]]);
        for k in 0..2 {
            let (mut up, mut net_up) = (x, x);
            up[k] += 1e-3;
            net_up[k] += 1e-3;
            let dn = v.net.forward(&Matrix::from_rows(1, 3, net_up.to_vec())).data[0] - n;
            let fd = (at(&up) - at(&x)) / 1e-3;
            let analytic = v.net_slope(n) * dn / 1e-3 + g[k];
            assert!((fd - analytic).abs() < 1e-2, "dim {k}: fd {fd} analytic {analytic}");
        }
    }

    #[test]
    fn a_model_saved_without_a_form_reads_as_the_network() {
        let text = serde_json::to_string(&net(3)).expect("serialises");
        let v: VFunction = serde_json::from_str(&text).expect("reads");
        assert_eq!(v, VFunction::network(net(3)));
        let back: VFunction =
            serde_json::from_str(&serde_json::to_string(&v).expect("serialises")).expect("reads");
        assert_eq!(back, v);
    }
}
