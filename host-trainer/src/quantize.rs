//! Float [`Mlp`] → monitor-core's int8 format.
//!
//! # The format (monitor-core `qmlp`)
//! - Layer 0 sees the scaled observation `u_i = x_i · inv_step_i` rounded to
//!   int8, so its real weights on `u` are `w[o][i] / inv_step_i` and its input
//!   scale is 1.
//! - Weights are int8 with one scale per output channel, `s_w[o] =
//!   max_i |w[o][i]| / 127` (symmetric, round to nearest): the largest weight
//!   of each row lands on ±127.
//! - Biases are `i32` in accumulator units `s_in · s_w[o]`. A bias too large
//!   for monitor-core's `|b| ≤ 2^30` enlarges that channel's scale instead of
//!   failing, so every float network quantizes.
//! - A hidden layer's output scale is `headroom · max activation / 127`, the
//!   maximum taken over the calibration states (replay states, plus samples
//!   of the state box). One scale per layer, as monitor-core stores it.
//! - The last layer stays linear and dequantizes by `s_in · s_w[o]`.

pub mod eval;
pub mod state_box;

use model_bundle::{LayerArrays, ModelArrays, NetArrays};
use monitor_core::Geometry;
use monitor_core::qmlp::{MAX_BIAS, MAX_LAYERS};

use crate::export::error::CertifyError;
use crate::nn::{Activation, Dense, Matrix, Mlp};
use crate::quantize::state_box::StateBox;
use crate::v_function::VFunction;

/// Largest int8 weight magnitude.
const Q_MAX: f64 = 127.0;

/// V and the policy quantized on the input steps of `state_box`, as one
/// model with `geometry` and no table yet (keys, radii and the V error bound
/// come from [`crate::radius`] and [`crate::export`]).
///
/// # Errors
/// The [`CertifyError`] of [`quantize_net`] for either network.
pub fn quantize_model(
    v: &VFunction,
    policy: &Mlp,
    state_box: &StateBox,
    calib: &Matrix,
    geometry: Geometry,
    config: QuantizeConfig,
) -> Result<ModelArrays, CertifyError> {
    let inv_step = state_box.inv_step();
    let mut arrays = ModelArrays {
        lyapunov: quantize_net("lyapunov", &v.net, &inv_step, calib, config)?,
        policy: quantize_net("policy", policy, &inv_step, calib, config)?,
        inv_step: Vec::new(),
        keys: Vec::new(),
        radii: Vec::new(),
        geometry,
        v_error_bound: 0.0,
        lyapunov_form: v.form,
    };
    arrays.set_inv_step(&inv_step);
    Ok(arrays)
}

/// Quantization settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizeConfig {
    /// Factor on the largest calibration activation of each hidden layer that
    /// sets its output scale: above 1 leaves room for states beyond the
    /// calibration set before an activation saturates at 127.
    pub headroom: f32,
}

impl Default for QuantizeConfig {
    fn default() -> Self {
        Self { headroom: 1.1 }
    }
}

/// Quantizes `mlp` for inputs scaled by `inv_step`, calibrating the hidden
/// output scales on `calib` (one state per row).
///
/// # Errors
/// [`CertifyError::Unsupported`] for a network monitor-core cannot run (a
/// hidden activation other than ReLU, an output other than identity or tanh,
/// too many layers), [`CertifyError::Width`] when `inv_step` or `calib` do not
/// match its input, [`CertifyError::Format`] for a scale outside the
/// fixed-point range.
pub fn quantize_net(
    net: &'static str,
    mlp: &Mlp,
    inv_step: &[f32],
    calib: &Matrix,
    config: QuantizeConfig,
) -> Result<NetArrays, CertifyError> {
    check_form(net, mlp)?;
    for got in [inv_step.len(), calib.cols] {
        if got != mlp.inputs() {
            return Err(CertifyError::Width { net, expected: mlp.inputs(), got });
        }
    }
    let last = mlp.layers.len() - 1;
    let mut input_scale = 1.0f32;
    let mut layers = Vec::with_capacity(mlp.layers.len());
    for (l, dense) in mlp.layers.iter().enumerate() {
        let weights = if l == 0 { fold_input_steps(dense, inv_step) } else { dense.weight.clone() };
        let (w_q, b_q, s_w) = quantize_dense(dense, &weights, input_scale);
        let output_scale = (l < last).then(|| hidden_scale(mlp, l, calib, config.headroom));
        let shape = (dense.inputs, dense.outputs);
        let layer = LayerArrays::new(shape, &w_q, &b_q, &s_w, input_scale, output_scale)
            .map_err(|e| CertifyError::Format { net, layer: l, why: e.to_string() })?;
        layers.push(layer);
        input_scale = output_scale.unwrap_or(1.0);
    }
    Ok(NetArrays(layers))
}

fn check_form(net: &'static str, mlp: &Mlp) -> Result<(), CertifyError> {
    let unsupported = |why: String| Err(CertifyError::Unsupported { net, why });
    if let Err(e) = mlp.validate() {
        return unsupported(e.to_string());
    }
    if mlp.layers.len() > MAX_LAYERS {
        return unsupported(format!(
            "{} layers, monitor-core runs at most {MAX_LAYERS}",
            mlp.layers.len()
        ));
    }
    if mlp.layers.len() > 1 && mlp.hidden != Activation::Relu {
        return unsupported(format!("hidden activation {:?}, monitor-core runs ReLU", mlp.hidden));
    }
    if mlp.output == Activation::Relu {
        return unsupported("ReLU output, monitor-core's last layer is linear (or tanh)".into());
    }
    Ok(())
}

/// Layer 0's weights on the scaled input `u = x · inv_step`.
fn fold_input_steps(dense: &Dense, inv_step: &[f32]) -> Vec<f32> {
    let rows = dense.weight.chunks_exact(dense.inputs);
    rows.flat_map(|row| row.iter().zip(inv_step).map(|(w, s)| w / s)).collect()
}

/// Per-channel symmetric int8 weights, accumulator-unit biases and scales.
fn quantize_dense(
    dense: &Dense,
    weights: &[f32],
    input_scale: f32,
) -> (Vec<i8>, Vec<i32>, Vec<f32>) {
    let layer_max = weights.iter().fold(0.0f32, |m, w| m.max(w.abs()));
    let mut w_q = Vec::with_capacity(weights.len());
    let (mut b_q, mut s_w) = (Vec::new(), Vec::new());
    for (row, &bias) in weights.chunks_exact(dense.inputs).zip(&dense.bias) {
        let row_max = row.iter().fold(0.0f32, |m, w| m.max(w.abs()));
        // A zero row borrows the layer's scale; a large bias widens the scale.
        let weight_based =
            f64::from(if row_max > 0.0 { row_max } else { layer_max.max(1e-6) }) / Q_MAX;
        let bias_based = f64::from(bias.abs()) / (f64::from(input_scale) * f64::from(MAX_BIAS / 2));
        let scale = weight_based.max(bias_based) as f32;
        let step = f64::from(scale);
        w_q.extend(row.iter().map(|&w| round_away(f64::from(w) / step).clamp(-Q_MAX, Q_MAX) as i8));
        b_q.push(round_away(f64::from(bias) / (step * f64::from(input_scale))) as i32);
        s_w.push(scale);
    }
    (w_q, b_q, s_w)
}

/// Output scale of hidden layer `l`: its largest calibration activation times
/// `headroom`, over 127 steps.
fn hidden_scale(mlp: &Mlp, l: usize, calib: &Matrix, headroom: f32) -> f32 {
    let prefix = Mlp { layers: mlp.layers[..=l].to_vec(), hidden: mlp.hidden, output: mlp.hidden };
    let acts = prefix.forward(calib);
    let max = acts.data.iter().fold(0.0f32, |m, &a| m.max(a));
    // A layer that never activates still needs a valid positive scale.
    let max = if max > 0.0 { max } else { 1.0 };
    headroom * max / 127.0
}

/// Round to nearest, ties away from zero (the rule monitor-core uses).
fn round_away(x: f64) -> f64 {
    x.round()
}
