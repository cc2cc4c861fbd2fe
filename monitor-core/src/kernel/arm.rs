//! The Cortex-M DSP kernel behind [`super::matvec_i8`] and
//! [`super::pair_mac`]: compiled only with the `arm-dsp` feature on `arm`
//! targets, the CMSIS-NN way: four int8 weights per 32-bit load, `sxtb16`
//! to split them into two pairs of `i16`, and `smlad` for two
//! multiply-accumulates per instruction.
//!
//! # Arithmetic
//! - `sxtb16 d, w` sign-extends bytes 0 and 2 of `w` into the two halves of
//!   `d`; with `ror #8`, bytes 1 and 3. So the activations are widened once
//!   per call into the matching pairs: `(x0, x2)` and `(x1, x3)` per group
//!   of four.
//! - `smlad d, a, b, c` is `c + a.lo·b.lo + a.hi·b.hi`, each product exact
//!   and the sum wrapping modulo 2^32 (it sets the sticky Q flag on overflow,
//!   which nothing reads). That is the wrapping sum of
//!   [`portable`](super::portable), in another order, so the bits are equal.
//!
//! The host cannot run this code: the bit-exact replay of the firmware on
//! QEMU's Cortex-M4 (`tests/firmware_bit_exact.rs`, whose firmware enables
//! this feature) is the test that holds it equal to the portable kernel.
//!
//! # Safety
//! Each `unsafe` block is one `asm!` instruction on registers only: no
//! memory access, no stack, no control flow. The assembler rejects the
//! instructions on a core without the DSP extension, so the feature cannot
//! build into a binary that would fault.
#![allow(unsafe_code)]

use core::arch::asm;

use super::portable;

/// Int8 inputs widened per block: a multiple of 4.
const BLOCK: usize = 64;
/// Pairs of widened inputs per block.
const PAIRS: usize = BLOCK / 2;

/// `acc + a.lo·b.lo + a.hi·b.hi` (`smlad`), wrapping.
#[inline(always)]
fn smlad(a: u32, b: u32, acc: i32) -> i32 {
    let out: i32;
    // SAFETY: one register-only instruction; it writes `out` and the Q flag,
    // which Rust code never reads (so `preserves_flags` is not claimed).
    unsafe {
        asm!("smlad {out}, {a}, {b}, {acc}", out = lateout(reg) out, a = in(reg) a,
             b = in(reg) b, acc = in(reg) acc, options(pure, nomem, nostack));
    }
    out
}

/// Bytes 0 and 2 of `w`, sign-extended into the halves of the result (`sxtb16`).
#[inline(always)]
fn sxtb16(w: u32) -> u32 {
    let out: u32;
    // SAFETY: one register-only instruction that writes `out` alone.
    unsafe {
        asm!("sxtb16 {out}, {w}", out = lateout(reg) out, w = in(reg) w,
             options(pure, nomem, nostack, preserves_flags));
    }
    out
}

/// Bytes 1 and 3 of `w`, sign-extended into the halves of the result
/// (`sxtb16` with `ror #8`).
#[inline(always)]
fn sxtb16_ror8(w: u32) -> u32 {
    let out: u32;
    // SAFETY: one register-only instruction that writes `out` alone.
    unsafe {
        asm!("sxtb16 {out}, {w}, ror #8", out = lateout(reg) out, w = in(reg) w,
             options(pure, nomem, nostack, preserves_flags));
    }
    out
}

/// Two `i8` as the halves of a word, `lo` in bits 0..16.
#[inline(always)]
fn pack(lo: i8, hi: i8) -> u32 {
    u32::from(i16::from(lo) as u16) | (u32::from(i16::from(hi) as u16) << 16)
}

/// [`super::pair_mac`] with one `smlad`.
#[inline(always)]
pub(super) fn pair_mac(acc: i32, weights: u32, goal: u32) -> i32 {
    smlad(weights, goal, acc)
}

/// [`super::matvec_i8`]: inputs in blocks of [`BLOCK`] widened once, then
/// two rows at a time against them (the widened pairs stay in registers
/// across both rows), and the last `n mod 4` columns of every row with the
/// portable kernel.
pub(super) fn matvec_i8(weights: &[u8], n: usize, x: &[i8], acc: &mut [i32]) {
    if n == 0 {
        return;
    }
    let x = x.get(..n).unwrap_or(x);
    let rows = (weights.len() / n).min(acc.len());
    let (Some(weights), Some(acc)) = (weights.get(..rows * n), acc.get_mut(..rows)) else {
        return;
    };
    let body = x.len() - x.len() % 4;
    let mut start = 0;
    while start < body {
        let end = (start + BLOCK).min(body);
        let mut pairs = [0u32; PAIRS];
        let groups = x.get(start..end).unwrap_or(&[]).as_chunks::<4>().0;
        for (slot, &[x0, x1, x2, x3]) in pairs.as_chunks_mut::<2>().0.iter_mut().zip(groups) {
            *slot = [pack(x0, x2), pack(x1, x3)];
        }
        let pairs = pairs.get(..(end - start) / 2).unwrap_or(&[]);
        block(weights, n, start, end, pairs, acc);
        start = end;
    }
    if body < x.len() {
        let tail = x.get(body..).unwrap_or(&[]);
        for (row, a) in weights.chunks_exact(n).zip(acc.iter_mut()) {
            *a = a.wrapping_add(portable::dot_i8(row.get(body..).unwrap_or(&[]), tail));
        }
    }
}

/// Columns `start..end` of every row against their widened inputs `pairs`.
#[inline(always)]
fn block(weights: &[u8], n: usize, start: usize, end: usize, pairs: &[u32], acc: &mut [i32]) {
    let Some(two_rows) = n.checked_mul(2) else { return };
    let mut row_pairs = weights.chunks_exact(two_rows);
    let mut acc_pairs = acc.chunks_exact_mut(2);
    for (a, rows) in (&mut acc_pairs).zip(&mut row_pairs) {
        let Some((r0, r1)) = rows.split_at_checked(n) else { continue };
        let (c0, c1) = (columns(r0, start, end), columns(r1, start, end));
        let (w0, w1) = (c0.as_chunks::<4>().0, c1.as_chunks::<4>().0);
        let (mut s0, mut s1) = (0i32, 0i32);
        let pairs = pairs.as_chunks::<2>().0;
        // One counted loop over equal lengths: a zip of three slices costs
        // the compiler a length check per iteration.
        for i in 0..w0.len().min(w1.len()).min(pairs.len()) {
            if let (Some(g0), Some(g1), Some(p)) = (w0.get(i), w1.get(i), pairs.get(i)) {
                s0 = mac4(s0, g0, p);
                s1 = mac4(s1, g1, p);
            }
        }
        if let [a0, a1] = a {
            *a0 = a0.wrapping_add(s0);
            *a1 = a1.wrapping_add(s1);
        }
    }
    let pairs = pairs.as_chunks::<2>().0;
    let last = row_pairs.remainder().get(..n).into_iter();
    for (a, row) in acc_pairs.into_remainder().iter_mut().zip(last) {
        let groups = columns(row, start, end).as_chunks::<4>().0;
        *a = a.wrapping_add(groups.iter().zip(pairs).fold(0i32, |s, (g, p)| mac4(s, g, p)));
    }
}

/// Columns `start..end` of `row`.
#[inline(always)]
fn columns(row: &[u8], start: usize, end: usize) -> &[u8] {
    row.get(start..end).unwrap_or(&[])
}

/// `acc` plus four weights times their widened inputs: two `smlad`.
#[inline(always)]
fn mac4(acc: i32, weights: &[u8; 4], pairs: &[u32; 2]) -> i32 {
    let w = u32::from_le_bytes(*weights);
    smlad(sxtb16_ror8(w), pairs[1], smlad(sxtb16(w), pairs[0], acc))
}
