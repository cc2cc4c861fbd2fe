//! The quantized multi-layer perceptron: int8 weights, `i32` accumulators,
//! ReLU hidden layers requantized to int8, and a linear `f32` output.
//!
//! # Number format
//! - Layer `l` sees int8 activations `x_q` whose real value is `x_q · s_in(l)`.
//!   Layer 0 sees the scaled observation (see [`crate::ObservationScaling`]),
//!   whose per-dimension scales are folded into the layer-0 weights, so
//!   `s_in(0) = 1`.
//! - Weights are int8 with a per-output-channel scale `s_w[o]` (or one per-layer
//!   scale, broadcast); biases are `i32` in accumulator units `s_in · s_w[o]`.
//! - The accumulator is `acc[o] = bias[o] + Σ_i w[o][i] · x_q[i]`, summed in
//!   index order (the shared-first-layer split below changes no bit: integer
//!   addition is associative).
//! - A hidden layer applies [`crate::requant::relu_requantize`]: round to
//!   nearest, ties away from zero, saturate to `0..=127`.
//! - The output layer returns `(acc as f32) · (s_in · s_w[o])`: the integer
//!   converts to `f32` rounding to nearest-even, and the product of the two
//!   scales is taken first, then the product with the accumulator, each
//!   rounding to nearest-even.
//!
//! # Overflow
//! Validation bounds every layer to at most [`MAX_FAN_IN`] inputs and every
//! bias to `|b| ≤ 2^30`, so `|acc| ≤ 2^30 + 128 · 127 · 65 535 < 2^31`: the wrapping
//! sums in [`crate::kernel`] never wrap.

use crate::error::ModelError;
use crate::kernel::{dot_i8, matvec_i8, pair_mac};
use crate::le::LeSlice;
use crate::requant::relu_requantize;

/// Largest layer fan-in that validation accepts.
pub const MAX_FAN_IN: usize = 65_535;
/// Largest number of layers in one network.
pub const MAX_LAYERS: usize = 6;
/// Largest bias magnitude that validation accepts.
pub const MAX_BIAS: i32 = 1 << 30;
/// Smallest fixed-point mantissa: multipliers are normalised into `[2^30, 2^31)`.
pub const MIN_MULTIPLIER: i32 = 1 << 30;
/// Inputs of layer 0 that carry the goal vector `sink − position`: the first two.
pub const GOAL_DIMS: usize = 2;

/// How a layer's accumulators leave it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LayerOutput<'a> {
    /// Hidden layer: ReLU, then requantize to int8 with the fixed-point
    /// multiplier `multiplier[o] · 2^-shift[o] ≈ s_in · s_w[o] / s_out`.
    Requantize {
        /// Real value of one output step, `s_out`, which is the next layer's `s_in`.
        output_scale: f32,
        /// Per-channel (or one broadcast) fixed-point mantissas, in `[2^30, 2^31)`.
        #[cfg_attr(feature = "serde", serde(borrow))]
        multiplier: LeSlice<'a, i32>,
        /// Right shifts in `1..=62`, as many as `multiplier`.
        #[cfg_attr(feature = "serde", serde(borrow))]
        shift: LeSlice<'a, u8>,
    },
    /// Output layer: linear, dequantized to `f32`.
    Linear,
}

/// One quantized dense layer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct QLayer<'a> {
    /// Input width.
    pub inputs: u16,
    /// Output width.
    pub outputs: u16,
    /// Row-major `outputs × inputs` int8 weights.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub weights: LeSlice<'a, i8>,
    /// `outputs` biases in accumulator units.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub bias: LeSlice<'a, i32>,
    /// Per-channel (or one broadcast) weight scales `s_w`.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub weight_scale: LeSlice<'a, f32>,
    /// Real value of one input step, `s_in`.
    pub input_scale: f32,
    /// What happens to the accumulators.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub output: LayerOutput<'a>,
}

/// A quantized MLP: hidden layers [`LayerOutput::Requantize`], the last
/// [`LayerOutput::Linear`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct QMlp<'a> {
    /// The layers, input first.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub layers: heapless::Vec<QLayer<'a>, MAX_LAYERS>,
}

/// Activation and accumulator buffers for one evaluation, `W` wide.
#[derive(Debug, Clone)]
pub struct Scratch<const W: usize> {
    front: [i8; W],
    back: [i8; W],
    acc: [i32; W],
}

impl<const W: usize> Default for Scratch<W> {
    fn default() -> Self {
        Self { front: [0; W], back: [0; W], acc: [0; W] }
    }
}

/// Layer 0 of one step, `W` wide: what every candidate sink shares.
///
/// `sums[o] = bias[o] + Σ_{i ≥ 2} w[o][i] · x_q[i]` (the intrinsic
/// observation's part of the accumulator), and layer 0's two goal columns
/// stored contiguously, `w[o][0]` and `w[o][1]` as the `i16` halves of one
/// word, so that each candidate's layer-0 update is one multiply-add of a
/// pair per output ([`crate::kernel::pair_mac`], one `smlad` on Cortex-M).
#[derive(Debug, Clone)]
pub struct Partial<const W: usize> {
    sums: [i32; W],
    goal_weights: [u32; W],
}

impl<const W: usize> Default for Partial<W> {
    fn default() -> Self {
        Self { sums: [0; W], goal_weights: [0; W] }
    }
}

impl<const W: usize> Partial<W> {
    /// The shared accumulator part of output `o`, or `None` past the width.
    pub fn sum(&self, o: usize) -> Option<i32> {
        self.sums.get(o).copied()
    }
}

/// Two `i8` as the `i16` halves of a word, `lo` in bits 0..16.
#[inline]
pub(crate) fn pack_pair(lo: i8, hi: i8) -> u32 {
    u32::from(i16::from(lo) as u16) | (u32::from(i16::from(hi) as u16) << 16)
}

impl<'a> QMlp<'a> {
    /// A network from its layers, input first.
    pub const fn new<const L: usize>(layers: [QLayer<'a>; L]) -> Self {
        Self { layers: heapless::Vec::from_array(layers) }
    }

    /// Input width, or 0 for a network without layers.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| usize::from(l.inputs))
    }

    /// Output width, or 0 for a network without layers.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| usize::from(l.outputs))
    }

    /// Widest layer output.
    pub fn max_width(&self) -> usize {
        self.layers.iter().map(|l| usize::from(l.outputs)).max().unwrap_or(0)
    }

    /// Checks shapes, scales, shifts and bias ranges.
    ///
    /// # Errors
    /// The first [`ModelError`] found, naming the layer.
    pub fn validate(&self) -> Result<(), ModelError> {
        let last = self.layers.len().checked_sub(1).ok_or(ModelError::EmptyNetwork)?;
        let mut width = self.inputs();
        for (index, layer) in self.layers.iter().enumerate() {
            if usize::from(layer.inputs) != width {
                return Err(ModelError::LayerShape { layer: index });
            }
            layer.validate(index, index == last)?;
            width = usize::from(layer.outputs);
        }
        Ok(())
    }

    /// The part of layer 0 that does not depend on the goal vector, written
    /// to `partial`: the intrinsic products and biases, and the goal columns
    /// (see [`Partial`]).
    ///
    /// Every candidate sink shares it, so a step computes it once.
    /// `intrinsic` holds the inputs from index [`GOAL_DIMS`] on.
    pub fn first_layer_partial<const W: usize>(&self, intrinsic: &[i8], partial: &mut Partial<W>) {
        let Some(layer) = self.layers.first() else { return };
        let n = usize::from(layer.inputs);
        let rows = layer.weights.bytes().chunks_exact(n.max(1)).zip(layer.bias.iter());
        let slots = partial.sums.iter_mut().zip(partial.goal_weights.iter_mut());
        for ((sum, goal_weights), (row, bias)) in slots.zip(rows) {
            *sum = bias.wrapping_add(dot_i8(row.get(GOAL_DIMS..).unwrap_or(&[]), intrinsic));
            let w = |i: usize| row.get(i).map_or(0, |&b| b as i8);
            *goal_weights = pack_pair(w(0), w(1));
        }
    }

    /// Evaluates the network on goal input `goal` and a precomputed
    /// [`QMlp::first_layer_partial`], writing the outputs to `out`.
    ///
    /// Bit-identical to evaluating the whole input in one pass.
    pub fn eval_with_partial<const W: usize>(
        &self,
        partial: &Partial<W>,
        goal: [i8; GOAL_DIMS],
        scratch: &mut Scratch<W>,
        out: &mut [f32],
    ) {
        let Some((first, rest)) = self.layers.split_first() else { return };
        let g = pack_pair(goal[0], goal[1]);
        let shared = partial.sums.iter().zip(&partial.goal_weights);
        for (a, (&sum, &w)) in scratch.acc.iter_mut().zip(shared).take(usize::from(first.outputs)) {
            *a = pair_mac(sum, w, g);
        }
        let Scratch { front, back, acc } = scratch;
        first.emit(acc, front, out);
        let (mut src, mut dst) = (front, back);
        for layer in rest {
            for (a, b) in acc.iter_mut().zip(layer.bias.iter()) {
                *a = b;
            }
            matvec_i8(layer.weights.bytes(), usize::from(layer.inputs), src.as_slice(), acc);
            layer.emit(acc, dst, out);
            core::mem::swap(&mut src, &mut dst);
        }
    }
}

impl QLayer<'_> {
    /// Writes the layer's outputs from the accumulators `acc`: int8
    /// activations into `hidden`, or `f32` values into `out`.
    #[inline]
    fn emit(&self, acc: &[i32], hidden: &mut [i8], out: &mut [f32]) {
        let m = usize::from(self.outputs);
        match self.output {
            LayerOutput::Requantize { multiplier, shift, .. } => {
                let hidden = hidden.iter_mut().zip(acc).take(m);
                match (multiplier.len(), shift.len()) {
                    (1, 1) => {
                        let (mult, s) = (multiplier.get(0).unwrap_or(0), shift.get(0).unwrap_or(0));
                        for (h, &a) in hidden {
                            *h = relu_requantize(a, mult, s);
                        }
                    }
                    _ => {
                        let channels = multiplier.iter().zip(shift.iter());
                        for ((h, &a), (mult, s)) in hidden.zip(channels) {
                            *h = relu_requantize(a, mult, s);
                        }
                    }
                }
            }
            LayerOutput::Linear => {
                for (o, (y, &a)) in out.iter_mut().zip(acc).take(m).enumerate() {
                    *y = a as f32 * self.dequant_scale(o);
                }
            }
        }
    }

    /// `s_in · s_w[o]`: the real value of one accumulator step of output `o`.
    pub fn dequant_scale(&self, o: usize) -> f32 {
        self.input_scale * self.weight_scale.channel(o).unwrap_or(0.0)
    }

    fn validate(&self, index: usize, is_last: bool) -> Result<(), ModelError> {
        let shape = ModelError::LayerShape { layer: index };
        let (n, m) = (usize::from(self.inputs), usize::from(self.outputs));
        let per_channel = |len: usize| len == 1 || len == m;
        let shapes_ok = n > 0
            && m > 0
            && n <= MAX_FAN_IN
            && self.weights.is_whole()
            && self.weights.len() == n * m
            && self.bias.is_whole()
            && self.bias.len() == m
            && self.weight_scale.is_whole()
            && per_channel(self.weight_scale.len());
        if !shapes_ok {
            return Err(shape);
        }
        if self.bias.iter().any(|b| !(-MAX_BIAS..=MAX_BIAS).contains(&b)) {
            return Err(shape);
        }
        if !positive(self.input_scale) || !self.weight_scale.iter().all(positive) {
            return Err(ModelError::BadScale);
        }
        // The product must stay a normal number, or V could dequantize to ±∞ or 0.
        if !(0..m).all(|o| self.dequant_scale(o).is_normal()) {
            return Err(ModelError::BadScale);
        }
        match (self.output, is_last) {
            (LayerOutput::Linear, true) => Ok(()),
            (LayerOutput::Requantize { output_scale, multiplier, shift }, false) => {
                let whole = multiplier.is_whole() && shift.is_whole();
                let same = multiplier.len() == shift.len();
                if !whole || !same || !per_channel(multiplier.len()) {
                    return Err(shape);
                }
                if !positive(output_scale) {
                    return Err(ModelError::BadScale);
                }
                if shift.iter().any(|s| !(1..=62).contains(&s)) {
                    return Err(ModelError::BadShift { layer: index });
                }
                if multiplier.iter().any(|m| m < MIN_MULTIPLIER) {
                    return Err(ModelError::BadScale);
                }
                Ok(())
            }
            _ => Err(shape),
        }
    }
}

/// Finite and strictly positive.
pub(crate) fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
}
