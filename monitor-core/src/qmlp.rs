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
use crate::kernel::{
    DenseRelu, FirstRelu, dense_relu_i8, dense2_relu_i8, dot_i8, first_pair_relu, matvec_i8,
    matvec2_i8, pair_layers_relu, pair_mac,
};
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
/// Each output's two words sit side by side (`[sum, goal weights]`), so
/// that one `ldrd` loads both.
#[derive(Debug, Clone)]
pub struct Partial<const W: usize> {
    channels: [[u32; 2]; W],
}

impl<const W: usize> Default for Partial<W> {
    fn default() -> Self {
        Self { channels: [[0; 2]; W] }
    }
}

impl<const W: usize> Partial<W> {
    /// The shared accumulator part of output `o`, or `None` past the width.
    pub fn sum(&self, o: usize) -> Option<i32> {
        self.channels.get(o).map(|&[sum, _]| sum as i32)
    }

    /// Each output's shared sum and packed goal weights.
    fn shared(&self) -> impl Iterator<Item = (i32, u32)> + '_ {
        self.channels.iter().map(|&[sum, w]| (sum as i32, w))
    }
}

/// Whether [`QLayer::emit_pair`] requantizes both evaluations in one loop
/// over the channels. On 32-bit microcontrollers the shared loads of each
/// multiplier and shift win (11 instructions per channel on Cortex-M4
/// against 23); on 64-bit targets one loop per evaluation costs less.
const PAIR_REQUANT: bool = cfg!(target_pointer_width = "32");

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
        for (slot, (row, bias)) in partial.channels.iter_mut().zip(rows) {
            let sum = bias.wrapping_add(dot_i8(row.get(GOAL_DIMS..).unwrap_or(&[]), intrinsic));
            let w = |i: usize| row.get(i).map_or(0, |&b| b as i8);
            *slot = [sum as u32, pack_pair(w(0), w(1))];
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
        scratch.first_sums(first, partial, goal);
        first.emit(&scratch.acc, &mut scratch.front, out);
        for (index, layer) in rest.iter().enumerate() {
            if let Some(fused) = layer.dense_relu() {
                let (src, dst) = scratch.activations(index);
                let n = usize::from(layer.inputs);
                if dense_relu_i8(fused, src.get(..n).unwrap_or(src), dst) {
                    continue;
                }
            }
            let (src, dst, acc) = scratch.layer(index, layer);
            matvec_i8(layer.weights.bytes(), usize::from(layer.inputs), src, acc);
            layer.emit(acc, dst, out);
        }
    }

    /// [`QMlp::eval_with_partial`] on two goal inputs at once, each with its
    /// own scratch and outputs: every weight matrix is read once for both
    /// ([`crate::kernel::matvec2_i8`]).
    ///
    /// Bit-identical to the two evaluations one after the other.
    pub fn eval_pair_with_partial<const W: usize>(
        &self,
        partial: &Partial<W>,
        goals: [[i8; GOAL_DIMS]; 2],
        scratch: &mut [Scratch<W>; 2],
        out: [&mut [f32]; 2],
    ) {
        let Some((first, rest)) = self.layers.split_first() else { return };
        let ([s0, s1], [out0, out1]) = (scratch, out);
        let [g0, g1] = goals.map(|g| pack_pair(g[0], g[1]));
        let chained =
            first.pair_chain(partial, [g0, g1], rest.first(), [&mut s0.back, &mut s1.back]);
        if chained {
            // Layers 0 and 1 in one call: layer 1's activations are in `back`,
            // where the loop below expects them after its first layer.
        } else if !first.first_fused_pair(partial, [g0, g1], [&mut s0.front, &mut s1.front]) {
            let accs = s0.acc.iter_mut().zip(s1.acc.iter_mut());
            for ((a0, a1), (sum, w)) in accs.zip(partial.shared()).take(usize::from(first.outputs))
            {
                *a0 = pair_mac(sum, w, g0);
                *a1 = pair_mac(sum, w, g1);
            }
            first.emit_pair([&s0.acc, &s1.acc], [&mut s0.front, &mut s1.front], [out0, out1]);
        }
        for (index, layer) in rest.iter().enumerate().skip(usize::from(chained)) {
            if layer.fused_pair(index, [&mut *s0, &mut *s1]) {
                continue;
            }
            let ((src0, dst0, acc0), (src1, dst1, acc1)) =
                (s0.layer(index, layer), s1.layer(index, layer));
            let n = usize::from(layer.inputs);
            matvec2_i8(layer.weights.bytes(), n, [src0, src1], [&mut *acc0, &mut *acc1]);
            layer.emit_pair([acc0, acc1], [dst0, dst1], [out0, out1]);
        }
    }
}

impl<const W: usize> Scratch<W> {
    /// Layer 0's accumulators from the shared `partial` and the goal input.
    #[inline]
    fn first_sums(&mut self, first: &QLayer<'_>, partial: &Partial<W>, goal: [i8; GOAL_DIMS]) {
        let g = pack_pair(goal[0], goal[1]);
        let shared = partial.shared();
        for (a, (sum, w)) in self.acc.iter_mut().zip(shared).take(usize::from(first.outputs)) {
            *a = pair_mac(sum, w, g);
        }
    }

    /// Hidden layer `index + 1`'s input and output activations, as
    /// [`Scratch::layer`] alternates them.
    #[inline]
    fn activations(&mut self, index: usize) -> (&[i8], &mut [i8]) {
        let Self { front, back, .. } = self;
        if index.is_multiple_of(2) { (front, back) } else { (back, front) }
    }

    /// Hidden layer `index + 1`'s input activations, output activations and
    /// accumulators, the accumulators set to its biases. The two activation
    /// buffers alternate: layer 0 writes `front`.
    #[inline]
    fn layer(&mut self, index: usize, layer: &QLayer<'_>) -> (&[i8], &mut [i8], &mut [i32]) {
        for (a, b) in self.acc.iter_mut().zip(layer.bias.iter()) {
            *a = b;
        }
        let Self { front, back, acc } = self;
        if index.is_multiple_of(2) { (front, back, acc) } else { (back, front, acc) }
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

    /// [`QLayer::emit`] of two evaluations; a per-channel requantization
    /// reads each channel's multiplier and shift once for both.
    #[inline]
    fn emit_pair(&self, acc: [&[i32]; 2], hidden: [&mut [i8]; 2], out: [&mut [f32]; 2]) {
        let ([acc0, acc1], [hidden0, hidden1], [out0, out1]) = (acc, hidden, out);
        match self.output {
            LayerOutput::Requantize { multiplier, shift, .. }
                if PAIR_REQUANT && (multiplier.len(), shift.len()) != (1, 1) =>
            {
                let m = usize::from(self.outputs);
                let acc = [acc0.get(..m).unwrap_or(acc0), acc1.get(..m).unwrap_or(acc1)];
                requantize_pair(acc, multiplier.bytes(), shift.bytes(), [hidden0, hidden1]);
            }
            _ => {
                self.emit(acc0, hidden0, out0);
                self.emit(acc1, hidden1, out1);
            }
        }
    }

    /// Layer 0 of two evaluations and the hidden layer `next` after it, in
    /// one call of the fused kernel ([`crate::kernel::pair_layers_relu`]) if
    /// this build has one for both: then `true`, and `hidden` holds `next`'s
    /// activations.
    #[inline]
    fn pair_chain<const W: usize>(
        &self,
        partial: &Partial<W>,
        goals: [u32; 2],
        next: Option<&QLayer<'_>>,
        hidden: [&mut [i8; W]; 2],
    ) -> bool {
        let LayerOutput::Requantize { multiplier, shift, .. } = self.output else { return false };
        let Some(next) = next.and_then(QLayer::dense_relu) else { return false };
        let m = usize::from(self.outputs);
        let Some(channels) = partial.channels.get(..m) else { return false };
        let first =
            FirstRelu { channels, goals, multiplier: multiplier.bytes(), shift: shift.bytes() };
        let [h0, h1] = hidden;
        pair_layers_relu(first, next, [h0, h1])
    }

    /// Layer 0 of two evaluations with packed goal inputs `goals`, from the
    /// shared `partial` straight into the activations `hidden`, by the fused
    /// kernel ([`crate::kernel::first_pair_relu`]) if this build has one for
    /// the layer: then `true`, and no accumulator is written.
    #[inline]
    fn first_fused_pair<const W: usize>(
        &self,
        partial: &Partial<W>,
        goals: [u32; 2],
        hidden: [&mut [i8; W]; 2],
    ) -> bool {
        let LayerOutput::Requantize { multiplier, shift, .. } = self.output else { return false };
        let m = usize::from(self.outputs);
        let (Some(channels), Some(multiplier), Some(shift)) =
            (partial.channels.get(..m), multiplier.bytes().get(..4 * m), shift.bytes().get(..m))
        else {
            return false;
        };
        let [h0, h1] = hidden;
        first_pair_relu(channels, goals, (multiplier, shift), [h0, h1])
    }

    /// The layer as the fused kernels read it, if it is a hidden layer with
    /// a multiplier, a shift and a bias per channel.
    #[inline]
    fn dense_relu(&self) -> Option<DenseRelu<'_>> {
        let LayerOutput::Requantize { multiplier, shift, .. } = self.output else { return None };
        let m = usize::from(self.outputs);
        if (multiplier.len(), shift.len(), self.bias.len()) != (m, m, m) {
            return None;
        }
        Some(DenseRelu {
            weights: self.weights.bytes(),
            columns: usize::from(self.inputs),
            bias: self.bias.bytes(),
            multiplier: multiplier.bytes(),
            shift: shift.bytes(),
        })
    }

    /// Hidden layer `index + 1` of two evaluations by the fused kernel
    /// ([`crate::kernel::dense2_relu_i8`]), if this build has one for its
    /// shape: then `true`, and no accumulator is written.
    #[inline]
    fn fused_pair<const W: usize>(&self, index: usize, scratch: [&mut Scratch<W>; 2]) -> bool {
        let Some(layer) = self.dense_relu() else { return false };
        let [s0, s1] = scratch;
        let ((src0, dst0), (src1, dst1)) = (s0.activations(index), s1.activations(index));
        let n = usize::from(self.inputs);
        let x = [src0.get(..n).unwrap_or(src0), src1.get(..n).unwrap_or(src1)];
        dense2_relu_i8(layer, x, [dst0, dst1])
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

/// [`relu_requantize`] of two evaluations' accumulators, each with its
/// channel's little-endian `i32` multiplier and shift, read once for both.
/// The slices are cut to one length first, so that the loop carries a
/// single bound.
#[inline(never)]
fn requantize_pair(acc: [&[i32]; 2], multiplier: &[u8], shift: &[u8], hidden: [&mut [i8]; 2]) {
    let multiplier = multiplier.as_chunks::<4>().0;
    let ([acc0, acc1], [hidden0, hidden1]) = (acc, hidden);
    let len = acc0.len().min(acc1.len()).min(multiplier.len()).min(shift.len());
    let len = len.min(hidden0.len()).min(hidden1.len());
    let (Some(acc0), Some(acc1), Some(multiplier), Some(shift)) =
        (acc0.get(..len), acc1.get(..len), multiplier.get(..len), shift.get(..len))
    else {
        return;
    };
    let (Some(hidden0), Some(hidden1)) = (hidden0.get_mut(..len), hidden1.get_mut(..len)) else {
        return;
    };
    let outputs = hidden0.iter_mut().zip(hidden1.iter_mut());
    let inputs = acc0.iter().zip(acc1).zip(multiplier.iter().zip(shift));
    for ((h0, h1), ((&a0, &a1), (m, &s))) in outputs.zip(inputs) {
        let m = i32::from_le_bytes(*m);
        *h0 = relu_requantize(a0, m, s);
        *h1 = relu_requantize(a1, m, s);
    }
}

/// Finite and strictly positive.
pub(crate) fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shared loop of the 32-bit targets, on the host too: each output
    /// equals `relu_requantize` of its own accumulator, on both the 32-bit
    /// path (`shift ≥ 33`) and the 64-bit one.
    #[test]
    fn requantize_pair_equals_each_channel_alone() {
        let acc0: Vec<i32> = (0..40).map(|i| (i - 20) * 77_777).collect();
        let acc1: Vec<i32> = acc0.iter().map(|a| a.wrapping_mul(-3).wrapping_add(12_345)).collect();
        let mults: Vec<i32> = (0..40).map(|i| MIN_MULTIPLIER + i * 13_421_772).collect();
        let shifts: Vec<u8> = (0..40).map(|i| [20, 32, 33, 40, 62][i % 5]).collect();
        let bytes: Vec<u8> = mults.iter().flat_map(|m| m.to_le_bytes()).collect();
        let (mut h0, mut h1) = ([0i8; 40], [0i8; 40]);
        requantize_pair([&acc0, &acc1], &bytes, &shifts, [&mut h0, &mut h1]);
        for (o, (&m, &s)) in mults.iter().zip(&shifts).enumerate() {
            assert_eq!(h0[o], relu_requantize(acc0[o], m, s), "channel {o}");
            assert_eq!(h1[o], relu_requantize(acc1[o], m, s), "channel {o}");
        }
    }
}
