//! The int8 kernels, the inner loops of the monitor.
//!
//! Both kernels sum with wrapping `i32` arithmetic, which equals exact integer
//! arithmetic under the width and bias limits that model validation enforces
//! (see [`crate::qmlp`]). Wrapping addition is associative and commutative, so
//! every summation order gives the same bits: the [`portable`] kernels are the
//! reference, and an optimized kernel must equal them exactly, not nearly. The
//! property tests (`tests/kernel.rs`) hold the kernel of the build against the
//! portable one and both against a naive `i64` evaluation.
//!
//! # Backends
//! [`BACKEND`] names the implementation of [`matvec_i8`] in this build. It is
//! chosen at compile time; the crate is `no_std` and detects no CPU at run time.
//! - [`Backend::Portable`]: [`portable::matvec_i8`]. Every target, and every
//!   build without the `simd` or `arm-dsp` feature.
//! - [`Backend::Avx2`]: the `simd` feature on `x86_64` with AVX2 enabled at
//!   compile time (`-C target-cpu=native` on such a CPU, or
//!   `-C target-feature=+avx2`).
//! - [`Backend::AvxVnni`]: as [`Backend::Avx2`], where the target also enables
//!   AVX-VNNI, or AVX-512 VNNI with AVX-512 VL: the multiply-adds of the
//!   non-negative path become single `vpdpbusd` instructions.
//!
//! - [`Backend::ArmDsp`]: the `arm-dsp` feature on `arm` targets with the
//!   DSP extension (Cortex-M4, M7, M33 with DSP): `sxtb16` and `smlad`, two
//!   multiply-accumulates per instruction. The host cannot run it; the
//!   bit-exact firmware replay on QEMU (`tests/firmware_bit_exact.rs`) holds
//!   it equal to the portable kernel.
//!
//! A binary built with AVX2 enabled faults with an illegal instruction on a CPU
//! without AVX2: that is the contract of `target-feature`.
//!
//! [`dot_i8`] is the portable kernel, or with [`Backend::ArmDsp`] four
//! products per two `smlad`: the monitor calls it on the short rows of
//! layer 0 only.

#[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
mod arm;
pub mod portable;
#[cfg(all(feature = "simd", target_arch = "x86_64", target_feature = "avx2"))]
mod x86;

/// `Σ w[i] · x[i]`, where each byte of `w` is an `i8` bit pattern; extra
/// elements of the longer slice are ignored, and each addition wraps. Equal
/// to [`portable::dot_i8`] bit for bit; with [`Backend::ArmDsp`], four
/// columns per two `sxtb16` of each operand and two `smlad`.
///
/// # Examples
/// ```
/// use monitor_core::kernel::dot_i8;
/// // The weight byte 0xFF is -1.
/// assert_eq!(dot_i8(&[2, 0xFF, 3, 1, 1], &[10, 20, -1, 4, 5]), 2 * 10 - 20 - 3 + 4 + 5);
/// ```
#[inline]
pub fn dot_i8(w: &[u8], x: &[i8]) -> i32 {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::dot_i8(w, x);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    portable::dot_i8(w, x)
}

/// An implementation of [`matvec_i8`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Backend {
    /// [`portable::matvec_i8`].
    Portable,
    /// AVX2: `vpmaddubsw` and `vpmaddwd` on 32 bytes at a time.
    Avx2,
    /// AVX2 with 256-bit VNNI: `vpdpbusd` on 32 bytes at a time.
    AvxVnni,
    /// Cortex-M DSP extension: `sxtb16` and `smlad` on 4 bytes at a time.
    ArmDsp,
}

/// The implementation of [`matvec_i8`] in this build; see the
/// [module documentation](self).
pub const BACKEND: Backend = if cfg!(all(feature = "arm-dsp", target_arch = "arm")) {
    Backend::ArmDsp
} else if cfg!(not(all(feature = "simd", target_arch = "x86_64", target_feature = "avx2"))) {
    Backend::Portable
} else if cfg!(any(
    target_feature = "avxvnni",
    all(target_feature = "avx512vnni", target_feature = "avx512vl")
)) {
    Backend::AvxVnni
} else {
    Backend::Avx2
};

/// `acc[o] += Σ_i w[o·n + i] · x[i]` for every whole row `o` of the row-major
/// `weights`, `n` wide, where each byte of `weights` is an `i8` bit pattern.
/// Rows past `acc` are ignored, and so are row elements past the end of a
/// shorter `x`. Each addition wraps.
///
/// The result equals [`portable::matvec_i8`] bit for bit on every input,
/// whichever [`BACKEND`] runs. With [`Backend::Avx2`] or [`Backend::AvxVnni`]:
/// - when every `x[i]` is in `0..=127` (hidden activations always are: they
///   leave a ReLU and saturate to `0..=127`), the bytes of `x` are multiplied
///   as unsigned by the signed weights, 32 at a time (`vpmaddubsw`, whose
///   pair sums `|2 · 127 · 128| = 32 512` cannot saturate `i16`, then
///   `vpmaddwd`; or one `vpdpbusd`);
/// - otherwise both operands are widened to `i16` (`vpmovsxbw`, `vpmaddwd`).
///
/// Deciding between the two costs one OR over `x`. Rows `n = 32, 64, 96, 128`
/// wide have unrolled kernels that reduce eight rows at a time; other widths
/// take a row at a time, with a portable tail for the last `n mod 32` columns.
///
/// # Examples
/// ```
/// use monitor_core::kernel::matvec_i8;
/// let weights = [1, 2, 0xFE, 0]; // rows [1, 2] and [-2, 0]
/// let mut acc = [100, 0];
/// matvec_i8(&weights, 2, &[3, 4], &mut acc);
/// assert_eq!(acc, [100 + 3 + 8, -6]);
/// ```
#[inline]
pub fn matvec_i8(weights: &[u8], n: usize, x: &[i8], acc: &mut [i32]) {
    #[cfg(all(feature = "simd", target_arch = "x86_64", target_feature = "avx2"))]
    x86::matvec_i8(weights, n, x, acc);
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    arm::matvec_i8(weights, n, x, acc);
    #[cfg(not(any(
        all(feature = "simd", target_arch = "x86_64", target_feature = "avx2"),
        all(feature = "arm-dsp", target_arch = "arm")
    )))]
    portable::matvec_i8(weights, n, x, acc);
}

/// [`matvec_i8`] of one weight matrix against two inputs: the result equals
/// `matvec_i8(weights, n, x[0], acc[0])` followed by
/// `matvec_i8(weights, n, x[1], acc[1])`, bit for bit, on every input.
///
/// With [`Backend::ArmDsp`], inputs of equal length into accumulators of
/// equal length share one pass over the weights: each weight word is loaded
/// and split into `i16` pairs once for both inputs, which saves a third of
/// the instructions of the two calls. Every other case, and every other
/// backend, makes the two calls.
///
/// # Examples
/// ```
/// use monitor_core::kernel::matvec2_i8;
/// let weights = [1, 2, 0xFE, 0]; // rows [1, 2] and [-2, 0]
/// let (mut a, mut b) = ([100, 0], [0, 0]);
/// matvec2_i8(&weights, 2, [&[3, 4], &[-1, 1]], [&mut a, &mut b]);
/// assert_eq!((a, b), ([100 + 3 + 8, -6], [-1 + 2, 2]));
/// ```
#[inline]
pub fn matvec2_i8(weights: &[u8], n: usize, x: [&[i8]; 2], acc: [&mut [i32]; 2]) {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    arm::matvec2_i8(weights, n, x, acc);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let [acc0, acc1] = acc;
        matvec_i8(weights, n, x[0], acc0);
        matvec_i8(weights, n, x[1], acc1);
    }
}

/// `acc + w.lo · g.lo + w.hi · g.hi` on two `i16` halves per word (`lo` in
/// bits 0..16), each addition wrapping: layer 0's two goal columns against
/// the goal vector. Equal to [`portable::pair_mac`] bit for bit; one `smlad`
/// with [`Backend::ArmDsp`].
#[inline(always)]
pub fn pair_mac(acc: i32, weights: u32, goal: u32) -> i32 {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::pair_mac(acc, weights, goal);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    portable::pair_mac(acc, weights, goal)
}

/// A hidden layer as [`dense2_relu_i8`] reads it: little-endian bytes, as
/// the model stores them.
#[derive(Debug, Clone, Copy)]
pub struct DenseRelu<'a> {
    /// Row-major `rows × columns` int8 weights.
    pub weights: &'a [u8],
    /// The row width `n`.
    pub columns: usize,
    /// `rows` little-endian `i32` biases.
    pub bias: &'a [u8],
    /// `rows` little-endian `i32` fixed-point multipliers.
    pub multiplier: &'a [u8],
    /// `rows` right shifts; the row count is their count.
    pub shift: &'a [u8],
}

/// A whole hidden layer for two inputs at once, if this build has a fused
/// kernel for its shape: `out[k][o] = relu_requantize(bias[o] + Σ_i
/// w[o·columns + i] · x[k][i], multiplier[o], shift[o])` for both inputs `k` and
/// every row `o`, bit for bit, and `true`. Otherwise it writes nothing and
/// returns `false`, and the caller takes [`matvec2_i8`] and the
/// requantization apart.
///
/// With [`Backend::ArmDsp`] the fused kernel serves layers 64 columns wide
/// whose shifts are all on the 32-bit path of
/// [`relu_requantize`](crate::requant::relu_requantize) (`33..=62`), as the
/// shipped models' hidden layers are: the sums start from the biases and
/// leave the registers only as activations, with three rows per pass over
/// the inputs. Every other build returns `false`.
///
/// # Examples
/// ```
/// use monitor_core::kernel::{DenseRelu, dense2_relu_i8};
/// let (weights, bias, multiplier) = ([1; 192], [0; 12], [0, 0, 0, 64].repeat(3));
/// let layer = DenseRelu { weights: &weights, columns: 64, bias: &bias, multiplier: &multiplier, shift: &[40; 3] };
/// let (mut a, mut b) = ([0i8; 3], [0i8; 3]);
/// let fused = dense2_relu_i8(layer, [&[1; 64], &[2; 64]], [&mut a, &mut b]);
/// assert_eq!(fused, cfg!(all(feature = "arm-dsp", target_arch = "arm")));
/// ```
#[inline]
pub fn dense2_relu_i8(layer: DenseRelu<'_>, x: [&[i8]; 2], out: [&mut [i8]; 2]) -> bool {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::dense2_relu(layer, x, out);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let _ = (layer, x, out);
        false
    }
}

/// Layer 0 of two evaluations from its shared part, straight into the
/// activations, if this build has a fused kernel for it: `out[k][o] =
/// relu_requantize(pair_mac(channels[o][0], channels[o][1], goals[k]),
/// multiplier[o], shift[o])` for both packed goal inputs `k` and every
/// output `o < channels.len()`, bit for bit, and `true`. `channels[o]` holds
/// the shared sum's bits and the packed goal weights
/// ([`crate::Partial`]); `multiplier` the little-endian `i32` multipliers.
/// Otherwise it writes nothing and returns `false`.
///
/// With [`Backend::ArmDsp`] the kernel serves layers whose shifts are all
/// on the 32-bit path of [`relu_requantize`](crate::requant::relu_requantize)
/// (`33..=62`): one `asm!` loop, per output one `ldrd` of the shared words,
/// two `smlad` and the requantization of both sums in registers. Every
/// other build returns `false`.
///
/// # Examples
/// ```
/// use monitor_core::kernel::first_pair_relu;
/// let mut out = ([0i8; 1], [0i8; 1]);
/// let fused = first_pair_relu(&[[5, 1]], [2, 3], (&[0, 0, 0, 64], &[40]), [&mut out.0, &mut out.1]);
/// assert_eq!(fused, cfg!(all(feature = "arm-dsp", target_arch = "arm")));
/// ```
#[inline]
pub fn first_pair_relu(
    channels: &[[u32; 2]],
    goals: [u32; 2],
    (multiplier, shift): (&[u8], &[u8]),
    out: [&mut [i8]; 2],
) -> bool {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::first_pair_relu(channels, goals, (multiplier, shift), out);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let _ = (channels, goals, multiplier, shift, out);
        false
    }
}

/// Points per block of [`min_dist2_blocks`].
#[cfg(all(feature = "arm-dsp", target_arch = "arm", target_abi = "eabihf"))]
pub use arm::DIST_BLOCK;

/// `min(m, dist2(h, p))` over every point `h` of `blocks`, with
/// [`crate::geometry::dist2`]'s order and roundings, `m` when there is
/// none: the hazard scan's inner loop on Cortex-M4F (FPv4-SP, which has no
/// `vmin`), one `vldm` per eight points. The minimum of non-NaN values
/// other than `-0` is one value whatever the order, so the bits equal a
/// sequential scan. Only in `arm-dsp` builds for `eabihf` targets, which
/// have the FPU.
#[cfg(all(feature = "arm-dsp", target_arch = "arm", target_abi = "eabihf"))]
#[inline]
pub fn min_dist2_blocks(blocks: &[[crate::Point; DIST_BLOCK]], p: &crate::Point, m: f32) -> f32 {
    arm::min_dist2_blocks(blocks, p, m)
}

/// [`dense2_relu_i8`] for one input: `out[o] = relu_requantize(bias[o] +
/// Σ_i w[o·columns + i] · x[i], multiplier[o], shift[o])` for every row `o`,
/// bit for bit, and `true`, if this build has a fused kernel for the
/// layer's shape; otherwise nothing written and `false`.
///
/// With [`Backend::ArmDsp`]: the shape of [`dense2_relu_i8`] with at least
/// six rows, six rows per pass over the input. Every other build returns
/// `false`.
///
/// # Examples
/// ```
/// use monitor_core::kernel::{DenseRelu, dense_relu_i8};
/// let (weights, bias, multiplier) = ([1; 384], [0; 24], [0, 0, 0, 64].repeat(6));
/// let layer = DenseRelu { weights: &weights, columns: 64, bias: &bias, multiplier: &multiplier, shift: &[40; 6] };
/// let mut out = [0i8; 6];
/// let fused = dense_relu_i8(layer, &[1; 64], &mut out);
/// assert_eq!(fused, cfg!(all(feature = "arm-dsp", target_arch = "arm")));
/// ```
#[inline]
pub fn dense_relu_i8(layer: DenseRelu<'_>, x: &[i8], out: &mut [i8]) -> bool {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::dense_relu(layer, x, out);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let _ = (layer, x, out);
        false
    }
}

/// Layer 0 of two evaluations as [`first_pair_relu`] reads it: the shared
/// part, the two packed goal inputs and the layer's requantization.
#[derive(Debug, Clone, Copy)]
pub struct FirstRelu<'a> {
    /// Per output, the shared sum's bits and the packed goal weights.
    pub channels: &'a [[u32; 2]],
    /// The two packed goal inputs.
    pub goals: [u32; 2],
    /// Little-endian `i32` multipliers, one per output.
    pub multiplier: &'a [u8],
    /// Shifts, one per output.
    pub shift: &'a [u8],
}

/// Layer 0 ([`first_pair_relu`]) and the hidden layer after it
/// ([`dense2_relu_i8`]) of two evaluations in one call, if this build has a
/// fused kernel for both: then `out` holds the second layer's activations,
/// bit for bit those of the two calls, and the result is `true`; otherwise
/// nothing is written and it is `false`.
///
/// With [`Backend::ArmDsp`], for a layer 0 of 64 outputs and a next layer
/// that [`dense2_relu_i8`] fuses: layer 0's activations go straight into the
/// widened, interleaved pairs the next layer's loop loads, so neither the
/// int8 activations nor their widening exist. Every other build returns
/// `false`.
///
/// # Examples
/// ```
/// use monitor_core::kernel::{DenseRelu, FirstRelu, pair_layers_relu};
/// let first = FirstRelu { channels: &[[0, 0]; 64], goals: [0, 0], multiplier: &[64; 256], shift: &[40; 64] };
/// let (weights, bias, multiplier) = ([1; 192], [0; 12], [0, 0, 0, 64].repeat(3));
/// let next = DenseRelu { weights: &weights, columns: 64, bias: &bias, multiplier: &multiplier, shift: &[40; 3] };
/// let (mut a, mut b) = ([0i8; 3], [0i8; 3]);
/// let fused = pair_layers_relu(first, next, [&mut a, &mut b]);
/// assert_eq!(fused, cfg!(all(feature = "arm-dsp", target_arch = "arm")));
/// ```
#[inline]
pub fn pair_layers_relu(first: FirstRelu<'_>, next: DenseRelu<'_>, out: [&mut [i8]; 2]) -> bool {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    return arm::pair_layers_relu(first, next, out);
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let _ = (first, next, out);
        false
    }
}
