//! Where the V error comes from: the int8 weights, the int8 inputs, or the
//! int8 hidden activations.
//!
//! Two float evaluations sit between `V_f` and `V_q`, each adding one
//! rounding to the last: `V_w`, the network with the int8 weights and biases
//! dequantized, on the real input; `V_wx`, the same on the input rounded to
//! its int8 grid; then `V_q`, which also rounds every hidden activation (and
//! saturates it at 127, and scales it by the fixed-point multipliers). The cone form's goal term takes the
//! unrounded goal throughout, as the monitor does. The split says which
//! precision a smaller bound b would need: it is a diagnosis, never part of b.

use model_bundle::NetArrays;
use monitor_core::ObservationScaling;
use rayon::prelude::*;

use crate::export::error::CertifyError;
use crate::nn::{Dense, Matrix};
use crate::quantize::eval::QuantEval;
use crate::v_function::VFunction;

/// The largest error each rounding adds, in turn, over some states.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ErrorSplit {
    /// States measured.
    pub samples: usize,
    /// `max |V_w − V_f|`: weight and bias rounding.
    pub weights: f32,
    /// `max |V_wx − V_w|`: input rounding.
    pub inputs: f32,
    /// `max |V_q − V_wx|`: hidden-activation rounding and saturation.
    pub activations: f32,
}

/// The split of `q`'s error against `v` on the rows of `x`; `net` and
/// `scaling` are the arrays `q` evaluates.
///
/// # Errors
/// [`CertifyError::Input`] for a row that does not quantize.
pub fn measure_split(
    q: &QuantEval<'_>,
    v: &VFunction,
    net: &NetArrays,
    scaling: &ObservationScaling<'_>,
    x: &Matrix,
) -> Result<ErrorSplit, CertifyError> {
    let dequantized = VFunction { net: dequantize(v, net, scaling), form: v.form };
    let v_f = v.forward(x);
    let v_w = dequantized.forward(x);
    let rounded = round_inputs(x, scaling)?;
    let mut v_wx = dequantized.net.forward(&rounded);
    dequantized.form_in_place(x, &mut v_wx.data);
    let v_q = q.values(x)?;
    let worst = |a: &[f32], b: &[f32]| {
        a.par_iter().zip(b).map(|(a, b)| (a - b).abs()).reduce(|| 0.0, f32::max)
    };
    Ok(ErrorSplit {
        samples: x.rows,
        weights: worst(&v_w.data, &v_f.data),
        inputs: worst(&v_wx.data, &v_w.data),
        activations: worst(&v_q, &v_wx.data),
    })
}

/// `v`'s network with the weights and biases of `net` in real units on the
/// raw observation: `w_q · s_w[o]` (layer 0 also `· inv_step[i]`, the input
/// steps folded into it) and `b_q · s_in · s_w[o]`.
fn dequantize(v: &VFunction, net: &NetArrays, scaling: &ObservationScaling<'_>) -> crate::nn::Mlp {
    let mut mlp = v.net.clone();
    for (l, (dense, layer)) in mlp.layers.iter_mut().zip(&net.0).enumerate() {
        let q = layer.view();
        let Dense { inputs, weight, bias, .. } = dense;
        for (o, (row, b)) in weight.chunks_exact_mut(*inputs).zip(bias.iter_mut()).enumerate() {
            let s_w = q.weight_scale.channel(o).unwrap_or(0.0);
            for (i, w) in row.iter_mut().enumerate() {
                let fold = if l == 0 { scaling.inv_step.get(i).unwrap_or(0.0) } else { 1.0 };
                let w_q = q.weights.get(o * *inputs + i).unwrap_or(0);
                *w = f32::from(w_q) * s_w * fold;
            }
            *b = q.bias.get(o).unwrap_or(0) as f32 * q.input_scale * s_w;
        }
    }
    mlp
}

/// `x` with every value on its int8 grid, `round(x · inv_step) / inv_step`.
fn round_inputs(x: &Matrix, scaling: &ObservationScaling<'_>) -> Result<Matrix, CertifyError> {
    let mut y = x.clone();
    for row in y.data.chunks_exact_mut(x.cols.max(1)) {
        for (dim, value) in row.iter_mut().enumerate() {
            let q = scaling.quantize(dim, *value).map_err(|source| CertifyError::Input {
                dim,
                value: *value,
                source,
            })?;
            *value = f32::from(q) / scaling.inv_step.get(dim).unwrap_or(1.0);
        }
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::robot::RobotSpec;
    use crate::nn::{Activation, Mlp};
    use crate::quantize::state_box::StateBox;
    use crate::quantize::{QuantizeConfig, quantize_model};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use sim_harness::robot::RobotKind;

    /// A net whose weights sit on their int8 grids dequantizes to itself, on
    /// an asymmetric box (distinct input steps) with distinct rows and
    /// non-zero biases, and each rounding shows up in its own column.
    #[test]
    fn each_rounding_is_measured_in_its_own_column() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut net = Mlp::new(&[3, 4, 1], Activation::Relu, Activation::Identity, &mut rng);
        // Layer 0 sees `x · inv_step`: its weights on x are multiples of
        // `inv_step[i] / 127` of each row's largest, so exact in int8.
        let bx = StateBox::new(vec![-1.0, -2.0, -0.5], vec![1.0, 2.0, 0.5]).expect("box");
        let inv_step = bx.inv_step();
        let steps =
            [[127.0, -64.0, 32.0], [-16.0, 127.0, 8.0], [100.0, 50.0, -127.0], [1.0, 2.0, 127.0]];
        for (row, k) in net.layers[0].weight.chunks_exact_mut(3).zip(steps) {
            for ((w, k), s) in row.iter_mut().zip(k).zip(&inv_step) {
                *w = k * s / 127.0;
            }
        }
        // Layer 0's bias grid is one weight step, 1/127: these are on it.
        net.layers[0].bias.copy_from_slice(&[32.0 / 127.0, -13.0 / 127.0, 51.0 / 127.0, 0.0]);
        net.layers[1].weight.copy_from_slice(&[1.0, 64.0 / 127.0, -1.0, 32.0 / 127.0]);
        net.layers[1].bias[0] = 0.3;
        let v = VFunction::network(net);
        let x = bx.sample_matrix(&mut rng, 4096);
        let geometry = RobotSpec::new(RobotKind::Sweeping).geometry;
        let arrays = quantize_model(&v, &v.net, &bx, &x, geometry, QuantizeConfig::default())
            .expect("quantizes");
        let q = QuantEval::new(&arrays).expect("valid");
        let view = arrays.view();
        let split = measure_split(&q, &v, &arrays.lyapunov, &view.scaling, &x).expect("split");
        // Only layer 1's bias is off its grid `s_in · s_w`, by half a step at most.
        let out = arrays.lyapunov.0[1].view();
        let grid = out.input_scale * out.weight_scale.channel(0).expect("scale");
        assert!(split.weights > 0.0 && split.weights <= 0.5 * grid + 1e-6, "{split:?}, {grid}");
        assert!(split.inputs > 1e-3, "uniform inputs round: {split:?}");
        assert!(split.activations > 1e-4, "hidden activations round: {split:?}");
        let rounded = round_inputs(&x, &view.scaling).expect("round");
        let again = measure_split(&q, &v, &arrays.lyapunov, &view.scaling, &rounded).expect("x");
        assert_eq!(again.inputs, 0.0, "inputs already on the grid do not move");
    }
}
