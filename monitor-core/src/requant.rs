//! Integer requantization: the rule by which an `i32` accumulator becomes the
//! next layer's `i8` activation.
//!
//! A real multiplier `M = s_in · s_w / s_out` is stored as a fixed-point pair
//! `(m, shift)` with `M ≈ m · 2^-shift` and `m ∈ [2^30, 2^31)`. The product
//! `acc · m` is exact in `i64`, and the shift **rounds to nearest, ties away
//! from zero**. The activation then saturates to `0..=127` (ReLU).

/// `acc · m · 2^-shift`, rounded to nearest with ties away from zero.
///
/// Exact for every `acc: i32`, `m: i32` and `shift` in `1..=62`: the product
/// fits in 62 bits, and adding half of `2^shift` cannot overflow `i64`.
/// A `shift` outside that range (rejected by model validation) yields 0.
#[inline]
pub fn scale_round(acc: i32, m: i32, shift: u8) -> i64 {
    if !(1..=62).contains(&shift) {
        return 0;
    }
    let product = i64::from(acc) * i64::from(m);
    let half = 1i64 << (shift - 1);
    let magnitude = (product.unsigned_abs() + half.unsigned_abs()) >> shift;
    // `magnitude < 2^62`, so the conversion back is exact.
    let magnitude = magnitude as i64;
    if product < 0 { -magnitude } else { magnitude }
}

/// Smallest shift of the 32-bit path of [`relu_requantize`].
pub const FAST_SHIFT: u8 = 33;

/// ReLU and requantize: `clamp(scale_round(acc, m, shift), 0, 127)`.
///
/// Bit-identical to that expression for every input; the property tests hold
/// the two equal. A `shift` outside `1..=62` yields 0.
///
/// # The 32-bit path
/// For `shift ≥ 33` (a real multiplier below 1/4, as hidden layers have:
/// one accumulator step is a small fraction of an output step) only the high
/// word `h = ⌊acc·m / 2^32⌋` of the product is used, which one 32×32→64
/// multiply (`smull`, `imul`) yields without a 64-bit shift. With
/// `k = shift − 33`, round half up of `acc·m / 2^shift` is exactly
/// `((h >> k) + 1) >> 1`: the discarded low word and low bits only lower the
/// value below a half-step boundary that `2^shift` divides, never across it
/// (`⌊(⌊p / 2^(s−1)⌋ + 1) / 2⌋ = ⌊(p + 2^(s−1)) / 2^s⌋` for integers, and
/// `⌊p / 2^(s−1)⌋ = ⌊h / 2^k⌋`). A negative product rounds to a non-positive
/// value, which the ReLU clamps to 0, so no sign handling is needed.
///
/// Smaller shifts take the exact 64-bit path: the product clamped at 0, plus
/// half of `2^shift`, shifted right.
#[inline]
pub fn relu_requantize(acc: i32, m: i32, shift: u8) -> i8 {
    if (FAST_SHIFT..=62).contains(&shift) {
        return relu_requantize_high(acc, m, shift - FAST_SHIFT);
    }
    if !(1..=62).contains(&shift) {
        return 0;
    }
    let product = (i64::from(acc) * i64::from(m)).max(0);
    let rounded = (product + (1i64 << (shift - 1))) >> shift;
    // The clamp makes the narrowing exact.
    rounded.min(127) as i8
}

/// The 32-bit path of [`relu_requantize`] for `shift = FAST_SHIFT + k`:
/// equal to `relu_requantize(acc, m, FAST_SHIFT + k)` for every `acc`, `m`
/// and `k` in `0..=29`, the caller's to guarantee (a larger `k` is no panic
/// and yields a value of no meaning).
#[inline]
pub(crate) fn relu_requantize_high(acc: i32, m: i32, k: u8) -> i8 {
    // `|acc·m| < 2^62`, so `h` fits in i32 with room for the `+ 1`.
    let high = ((i64::from(acc) * i64::from(m)) >> 32) as i32;
    let rounded = (high.wrapping_shr(u32::from(k)) + 1) >> 1;
    rounded.clamp(0, 127) as i8
}

/// Whether every shift of `shifts` is on the 32-bit path of
/// [`relu_requantize`] (`FAST_SHIFT..=62`), tested four bytes at a time
/// without a branch per word.
///
/// A word passes when every byte less one, with bit 5 flipped, has its top
/// three bits clear (the byte is in `33..=64`), and every byte plus one has
/// its top two bits clear (the byte is at most 62). A byte 0 borrows from
/// the next one, but is itself `0xFF` after the subtraction and fails; with
/// no byte 0, and so no borrow, a byte `0xFF` fails the first test too, so
/// no carry of the addition can hide a failure.
/// Only the fused kernels of [`crate::kernel`] need it.
#[cfg(any(test, all(feature = "arm-dsp", target_arch = "arm")))]
pub(crate) fn all_high_word(shifts: &[u8]) -> bool {
    let (words, tail) = shifts.as_chunks::<4>();
    let failed = words.iter().fold(0u32, |failed, w| {
        let w = u32::from_le_bytes(*w);
        let less_one = (w.wrapping_sub(0x0101_0101) ^ 0x2020_2020) & 0xE0E0_E0E0;
        let plus_one = w.wrapping_add(0x0101_0101) & 0xC0C0_C0C0;
        failed | less_one | plus_one
    });
    failed == 0 && tail.iter().all(|s| (FAST_SHIFT..=62).contains(s))
}

/// The fixed-point pair `(m, shift)` of a positive real multiplier.
///
/// `m ∈ [2^30, 2^31)` and `real ≈ m · 2^-shift` with relative error at most
/// 2^-31 (round to nearest). Returns `None` for a multiplier that is not
/// finite and positive, or that needs a shift outside `1..=62`: about
/// `real ≥ 2^30` or `real < 2^-32`.
pub fn fixed_point_multiplier(real: f64) -> Option<(i32, u8)> {
    if !(real.is_finite() && real > 0.0) {
        return None;
    }
    const TWO_30: f64 = 1_073_741_824.0;
    const TWO_31: f64 = 2_147_483_648.0;
    let mut shift: i32 = 31;
    let mut mantissa = real * TWO_31;
    // Normalise into [2^30, 2^31); powers of two keep this exact.
    while mantissa >= TWO_31 {
        mantissa /= 2.0;
        shift -= 1;
    }
    while mantissa < TWO_30 {
        mantissa *= 2.0;
        shift += 1;
        if shift > 62 {
            return None;
        }
    }
    let mut m = round_half_away(mantissa);
    if m >= TWO_31 {
        m /= 2.0;
        shift -= 1;
    }
    if !(1..=62).contains(&shift) {
        return None;
    }
    // `m` is a whole number in [2^30, 2^31), so the conversion is exact.
    Some((m as i32, shift as u8))
}

fn round_half_away(x: f64) -> f64 {
    let floor = x as i64 as f64;
    if x - floor >= 0.5 { floor + 1.0 } else { floor }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_round_away_from_zero() {
        // m·2^-shift = 0.5 exactly.
        let (m, s) = (1 << 30, 31);
        assert_eq!(scale_round(1, m, s), 1);
        assert_eq!(scale_round(-1, m, s), -1);
        assert_eq!(scale_round(3, m, s), 2);
        assert_eq!(scale_round(-3, m, s), -2);
        assert_eq!(scale_round(2, m, s), 1);
    }

    #[test]
    fn relu_requantize_equals_clamped_scale_round() {
        let accs = [i32::MIN, -1_000_000, -3, -1, 0, 1, 2, 3, 77, 1_000_000, i32::MAX];
        let mults = [1 << 30, 1_234_567_890, i32::MAX];
        for &acc in &accs {
            for &m in &mults {
                for s in 0..=64u8 {
                    let expected = scale_round(acc, m, s).clamp(0, 127) as i8;
                    assert_eq!(relu_requantize(acc, m, s), expected, "{acc} {m} {s}");
                }
            }
        }
    }

    #[test]
    fn the_32_bit_path_rounds_like_the_64_bit_one_at_every_boundary() {
        // Accumulators on both sides of each half-step boundary of the output,
        // for every shift of the 32-bit path and a spread of mantissas.
        for s in FAST_SHIFT..=62 {
            for &m in &[1 << 30, (1 << 30) + 1, 1_518_500_250, i32::MAX - 1, i32::MAX] {
                for q in [0i128, 1, 2, 63, 126, 127, 128] {
                    // acc·m ≈ (q + ½)·2^s: the tie, and its neighbours.
                    let centre = ((2 * q + 1) << (s - 1)) / i128::from(m);
                    for acc in centre - 2..=centre + 2 {
                        let Ok(acc) = i32::try_from(acc) else { continue };
                        for acc in [acc, -acc] {
                            let expected = scale_round(acc, m, s).clamp(0, 127) as i8;
                            assert_eq!(relu_requantize(acc, m, s), expected, "{acc} {m} {s}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn all_high_word_equals_the_range_test_of_each_byte() {
        let interesting = [0u8, 1, 31, 32, 33, 34, 61, 62, 63, 64, 65, 127, 128, 255];
        for &a in &interesting {
            for &b in &interesting {
                for tail in 0..3 {
                    let shifts: Vec<u8> =
                        [a, 40, b, 33, 62, a, b].iter().copied().take(4 + tail).collect();
                    let expected = shifts.iter().all(|s| (FAST_SHIFT..=62).contains(s));
                    assert_eq!(all_high_word(&shifts), expected, "{shifts:?}");
                }
            }
        }
        let every: Vec<u8> = (0..=255).collect();
        for w in every.windows(4) {
            let expected = w.iter().all(|s| (FAST_SHIFT..=62).contains(s));
            assert_eq!(all_high_word(w), expected, "{w:?}");
        }
    }

    #[test]
    fn relu_saturates() {
        let (m, s) = (1 << 30, 30); // 1.0
        assert_eq!(relu_requantize(-5, m, s), 0);
        assert_eq!(relu_requantize(100, m, s), 100);
        assert_eq!(relu_requantize(1000, m, s), 127);
        assert_eq!(relu_requantize(i32::MAX, i32::MAX, 1), 127);
        assert_eq!(relu_requantize(i32::MIN, i32::MAX, 1), 0);
    }

    #[test]
    fn multiplier_round_trips() {
        for &real in &[1.0, 0.5, 0.003_906_25, 0.123_456_7, 3.999, 1e-9, 1000.0] {
            let (m, s) = fixed_point_multiplier(real).expect("representable");
            assert!((1 << 30..=i32::MAX).contains(&m));
            let back = f64::from(m) * 2f64.powi(-i32::from(s));
            assert!((back - real).abs() <= real * 2f64.powi(-30), "{real} -> {back}");
        }
        assert_eq!(fixed_point_multiplier(0.0), None);
        assert_eq!(fixed_point_multiplier(f64::NAN), None);
        assert_eq!(fixed_point_multiplier(1e-12), None);
    }
}
