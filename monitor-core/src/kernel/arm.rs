//! The Cortex-M DSP kernels behind [`super::matvec_i8`],
//! [`super::matvec2_i8`], [`super::dense2_relu_i8`],
//! [`super::dense_relu_i8`], [`super::first_pair_relu`], [`super::dot_i8`]
//! and [`super::pair_mac`], and the hazard scan's loop
//! [`super::min_dist2_blocks`]: compiled only with the `arm-dsp` feature on
//! `arm` targets, the CMSIS-NN way: four int8 weights per 32-bit load,
//! `sxtb16` to split them into two pairs of `i16`, and `smlad` for two
//! multiply-accumulates per instruction.
//!
//! # Arithmetic
//! - `sxtb16 d, w` sign-extends bytes 0 and 2 of `w` into the two halves of
//!   `d`; with `ror #8`, bytes 1 and 3. So the activations are widened once
//!   per call into the matching pairs: `(x0, x2)` and `(x1, x3)` per group
//!   of four, which one `ldm` loads beside each weight word.
//! - `smlad d, a, b, c` is `c + a.lo·b.lo + a.hi·b.hi`, each product exact
//!   and the sum wrapping modulo 2^32 (it sets the sticky Q flag on overflow,
//!   which nothing reads). That is the wrapping sum of
//!   [`portable`](super::portable), in another order, so the bits are equal.
//! - The fused layers requantize as
//!   [`relu_requantize_high`](crate::requant::relu_requantize_high)
//!   compiles: `smmul` (the high word of the product), `asr` by
//!   `shift − 33`, plus one, and `usat #7` of half of it.
//!
//! # Loops
//! - [`row_pairs`], one input: two rows per pass share each `ldm` of the
//!   widened inputs; 46 instructions for 32 multiply-accumulates.
//! - [`row_pairs_x2`], two inputs: two rows per pass, each weight word split
//!   once for both inputs and each `ldm` shared by both rows; 62
//!   instructions for 64 multiply-accumulates. [`rows_x2`] does an odd last
//!   row.
//! - [`row_triples_relu`], the fused hidden layer of two inputs
//!   ([`super::dense2_relu_i8`]) 64 columns wide: three rows per pass, each
//!   `ldm` of the inputs' pairs shared by three rows; 23 instructions for 24
//!   multiply-accumulates, the sums started from the biases and requantized
//!   in registers. [`row_sextets_relu`] is the same for one input, six rows
//!   per pass.
//! - [`first_pair_relu`]: layer 0 of two evaluations from the shared sums,
//!   18 instructions per output.
//! - [`min_dist2_blocks`]: eight hazards per `vldm`, a single minimum.
//!
//! The host cannot run this code: the bit-exact replay of the firmware on
//! QEMU's Cortex-M4 (`tests/firmware_bit_exact.rs`, whose firmware enables
//! this feature) and `firmware/src/bin/kernel_check.rs` are the tests that
//! hold it equal to the portable code.
//!
//! # Safety
//! The helpers [`smlad`], [`sxtb16`] and [`sxtb16_ror8`] are one `asm!`
//! instruction each, on registers only: no memory access, no stack, no
//! control flow. Each of the loops above is one `asm!` block, because
//! LLVM kept about 20 instructions of loop control and address arithmetic
//! around every 8 `smlad` of the same loop written with those helpers, and
//! spilled the pointers of the requantization loops. A loop reads only the
//! weight rows, biases, multipliers, shifts, widened inputs and
//! accumulators that its slices hold, and writes only those accumulators or
//! activations and its own loop state; [`row_pairs_x2`] and
//! [`row_triples_relu`] also save and restore four registers on the stack,
//! [`row_sextets_relu`] two. Each block's `// SAFETY:` comment derives every
//! pointer range from the lengths checked just before it. The assembler
//! rejects the DSP instructions on a core without the DSP extension, so the
//! feature cannot build into a binary that would fault; the hazard scan's
//! FPU loop is built only for `eabihf` targets.
#![allow(unsafe_code)]

use core::arch::asm;

/// Int8 inputs widened per block: a multiple of [`PASS`].
const BLOCK: usize = 64;
/// Columns per pass of the inner loops: four groups of four, so that a
/// loop's branch is taken once per 32 or 64 multiply-accumulates.
const PASS: usize = 16;
/// Widened words per pass: the pairs `(x0, x2)`, `(x1, x3)` of each group.
const PASS_WORDS: usize = PASS / 2;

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

/// [`super::pair_mac`] with one `smlad`.
#[inline(always)]
pub(super) fn pair_mac(acc: i32, weights: u32, goal: u32) -> i32 {
    smlad(weights, goal, acc)
}

/// [`super::matvec_i8`]: inputs in blocks of [`BLOCK`] widened once, then
/// two rows at a time against them in one `asm!` loop ([`row_pairs`]), and the
/// last `n mod 16` columns of every row one product at a time.
///
/// Never inlined: one copy of the loop serves every layer, which keeps the
/// flash small at the cost of one call per layer.
#[inline(never)]
pub(super) fn matvec_i8(weights: &[u8], n: usize, x: &[i8], acc: &mut [i32]) {
    if n == 0 {
        return;
    }
    let x = x.get(..n).unwrap_or(x);
    let rows = (weights.len() / n).min(acc.len());
    let (Some(weights), Some(acc)) = (weights.get(..rows * n), acc.get_mut(..rows)) else {
        return;
    };
    let body = x.len() - x.len() % PASS;
    for start in (0..body).step_by(BLOCK) {
        let end = (start + BLOCK).min(body);
        let groups = x.get(start..end).unwrap_or(&[]).as_chunks::<PASS>().0;
        let mut pairs = [[0; PASS_WORDS]; BLOCK / PASS];
        for (slot, group) in pairs.iter_mut().zip(groups) {
            *slot = widen(group);
        }
        block(weights, n, (start, end), pairs.get(..groups.len()).unwrap_or(&[]), acc);
    }
    if body < x.len() {
        tail(weights, n, body, x, acc);
    }
}

/// [`super::matvec2_i8`]: as [`matvec_i8`], with the widened pairs of both
/// inputs interleaved group by group, so that one `asm!` loop
/// ([`row_pairs_x2`]) splits each weight word once for both inputs and
/// loads each input pair once for two rows. Inputs or accumulators of
/// unequal lengths take two [`matvec_i8`] calls.
#[inline(never)]
pub(super) fn matvec2_i8(weights: &[u8], n: usize, x: [&[i8]; 2], acc: [&mut [i32]; 2]) {
    let [acc0, acc1] = acc;
    let x = x.map(|x| x.get(..n).unwrap_or(x));
    let [x0, x1] = x;
    if n == 0 || x0.len() != x1.len() || acc0.len() != acc1.len() {
        matvec_i8(weights, n, x0, acc0);
        matvec_i8(weights, n, x1, acc1);
        return;
    }
    let rows = (weights.len() / n).min(acc0.len());
    let (Some(weights), Some(acc0), Some(acc1)) =
        (weights.get(..rows * n), acc0.get_mut(..rows), acc1.get_mut(..rows))
    else {
        return;
    };
    if let ([a0], [a1]) = (&mut *acc0, &mut *acc1) {
        // One row (an output layer): widening the inputs would cost more
        // than the products.
        let [d0, d1] = dot_x2(weights, x);
        (*a0, *a1) = (a0.wrapping_add(d0), a1.wrapping_add(d1));
        return;
    }
    let body = x0.len() - x0.len() % PASS;
    for start in (0..body).step_by(BLOCK) {
        let end = (start + BLOCK).min(body);
        let [g0, g1] = x.map(|x| x.get(start..end).unwrap_or(&[]).as_chunks::<PASS>().0);
        let mut pairs = [[0; 2 * PASS_WORDS]; BLOCK / PASS];
        for (slot, (a, b)) in pairs.iter_mut().zip(g0.iter().zip(g1)) {
            *slot = interleave(widen(a), widen(b));
        }
        block_x2(weights, n, start, pairs.get(..g0.len()).unwrap_or(&[]), [acc0, acc1]);
    }
    if body < x0.len() {
        for (acc, x) in [(acc0, x0), (acc1, x1)] {
            tail(weights, n, body, x, acc);
        }
    }
}

/// Columns `start..` of every row, for both inputs, against their
/// interleaved widened inputs `pairs`: the row pairs in [`row_pairs_x2`], an
/// odd last row in [`rows_x2`].
#[inline(always)]
fn block_x2(
    weights: &[u8],
    n: usize,
    start: usize,
    pairs: &[[u32; 2 * PASS_WORDS]],
    acc: [&mut [i32]; 2],
) {
    let [acc0, acc1] = acc;
    row_pairs_x2(weights, n, start, pairs, [&mut *acc0, &mut *acc1]);
    let Some(two_rows) = n.checked_mul(2) else { return };
    let last = weights.chunks_exact(two_rows).remainder();
    let [last0, last1] = [acc0, acc1].map(|acc| acc.chunks_exact_mut(2).into_remainder());
    rows_x2(last, n, start, pairs, [last0, last1]);
}

/// The pairs of two inputs' pass of [`PASS`] columns, group by group: for each group
/// of four columns, the two pairs of `a`, then the two of `b`.
#[inline(always)]
fn interleave(a: [u32; PASS_WORDS], b: [u32; PASS_WORDS]) -> [u32; 2 * PASS_WORDS] {
    let mut out = [0; 2 * PASS_WORDS];
    let groups = a.as_chunks::<2>().0.iter().zip(b.as_chunks::<2>().0);
    for (slot, (&[a0, a1], &[b0, b1])) in out.as_chunks_mut::<4>().0.iter_mut().zip(groups) {
        *slot = [a0, a1, b0, b1];
    }
    out
}

/// [`super::dot_i8`]: per four columns one word of each operand, split by
/// `sxtb16` into the matching pairs, and two `smlad`; the last `len mod 4`
/// columns one product at a time.
#[inline]
pub(super) fn dot_i8(w: &[u8], x: &[i8]) -> i32 {
    let len = w.len().min(x.len());
    let (Some(w), Some(x)) = (w.get(..len), x.get(..len)) else { return 0 };
    let word = |four: &[i8; 4]| u32::from_le_bytes(four.map(|b| b as u8));
    let groups = w.as_chunks::<4>().0.iter().zip(x.as_chunks::<4>().0);
    let sum = groups.fold(0i32, |s, (w, x)| {
        let (w, x) = (u32::from_le_bytes(*w), word(x));
        smlad(sxtb16_ror8(w), sxtb16_ror8(x), smlad(sxtb16(w), sxtb16(x), s))
    });
    let body = len - len % 4;
    let rest = w.get(body..).unwrap_or(&[]).iter().zip(x.get(body..).unwrap_or(&[]));
    rest.fold(sum, |s, (&w, &x)| s.wrapping_add(i32::from(w as i8) * i32::from(x)))
}

/// `Σ_i row[i] · x[k][i]` for both inputs, each addition wrapping: per
/// four columns, the weight word split once (`sxtb16`) for both inputs and
/// each input word split in place; the last `len mod 4` columns one product
/// at a time.
#[inline(always)]
fn dot_x2(row: &[u8], x: [&[i8]; 2]) -> [i32; 2] {
    let [x0, x1] = x;
    let len = row.len().min(x0.len()).min(x1.len());
    let (Some(row), Some(x0), Some(x1)) = (row.get(..len), x0.get(..len), x1.get(..len)) else {
        return [0, 0];
    };
    let word = |four: &[i8; 4]| u32::from_le_bytes(four.map(|b| b as u8));
    let groups =
        row.as_chunks::<4>().0.iter().zip(x0.as_chunks::<4>().0.iter().zip(x1.as_chunks::<4>().0));
    let mut sums = [0i32; 2];
    for (w, (a, b)) in groups {
        let w = u32::from_le_bytes(*w);
        let (lo, hi) = (sxtb16(w), sxtb16_ror8(w));
        for (sum, x) in sums.iter_mut().zip([word(a), word(b)]) {
            *sum = smlad(hi, sxtb16_ror8(x), smlad(lo, sxtb16(x), *sum));
        }
    }
    let body = len - len % 4;
    for (sum, x) in sums.iter_mut().zip([x0, x1]) {
        let rest = row.get(body..).unwrap_or(&[]).iter().zip(x.get(body..).unwrap_or(&[]));
        *sum = rest.fold(*sum, |s, (&w, &x)| s.wrapping_add(i32::from(w as i8) * i32::from(x)));
    }
    sums
}

/// Columns `body..` of every row against `x[body..]`, one product at a time.
#[inline(never)]
fn tail(weights: &[u8], n: usize, body: usize, x: &[i8], acc: &mut [i32]) {
    let x = x.get(body..).unwrap_or(&[]);
    for (row, a) in weights.chunks_exact(n).zip(acc.iter_mut()) {
        let row = row.get(body..).unwrap_or(&[]);
        *a = row
            .iter()
            .zip(x)
            .fold(*a, |s, (&w, &x)| s.wrapping_add(i32::from(w as i8) * i32::from(x)));
    }
}

/// A pass of [`PASS`] inputs as the `i16` pairs that [`row_pairs`] multiplies
/// with `sxtb16`'s split of the weights: `(x0, x2)`, `(x1, x3)`, `(x4, x6)`,
/// `(x5, x7)`, and so on for each group of four.
#[inline(always)]
fn widen(group: &[i8; PASS]) -> [u32; PASS_WORDS] {
    let mut out = [0; PASS_WORDS];
    for (slot, four) in out.as_chunks_mut::<2>().0.iter_mut().zip(group.as_chunks::<4>().0) {
        let w = u32::from_le_bytes(four.map(|b| b as u8));
        *slot = [sxtb16(w), sxtb16_ror8(w)];
    }
    out
}

/// Columns `start..end` of every row against their widened inputs `pairs`:
/// the row pairs in one `asm!` loop ([`row_pairs`]), an odd last row here.
#[inline(always)]
fn block(
    weights: &[u8],
    n: usize,
    (start, end): (usize, usize),
    pairs: &[[u32; PASS_WORDS]],
    acc: &mut [i32],
) {
    row_pairs(weights, n, start, pairs, acc);
    let Some(two_rows) = n.checked_mul(2) else { return };
    let last = weights.chunks_exact(two_rows).remainder().get(..n).into_iter();
    let pairs = pairs.as_flattened().as_chunks::<2>().0;
    for (a, row) in acc.chunks_exact_mut(2).into_remainder().iter_mut().zip(last) {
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

/// What the outer loop of [`row_pairs`] keeps in memory, at `r11`: the
/// inner loop needs every other register.
#[repr(C)]
struct RowLoop {
    /// The accumulators of the next row pair.
    acc: *mut i32,
    /// Row pairs still to do.
    left: usize,
    /// The widened inputs, from the first.
    pairs: *const u32,
    /// Passes of [`PASS`] columns per row.
    passes: usize,
    /// From the end of a row's columns to the same column two rows down.
    skip: usize,
}

// The asm addresses the fields by these offsets (`[r11, #k]`).
const _: () = {
    use core::mem::offset_of;
    assert!(offset_of!(RowLoop, acc) == 0 && offset_of!(RowLoop, left) == 4);
    assert!(offset_of!(RowLoop, pairs) == 8 && offset_of!(RowLoop, passes) == 12);
    assert!(offset_of!(RowLoop, skip) == 16);
};

/// `acc[o] += Σ_c w[o·n + start + c] · x[start + c]` for the columns `c` of
/// the whole passes in `pairs`, for every row pair `o, o + 1` that both
/// `weights` and `acc` hold, in one `asm!` loop: per pass of [`PASS`]
/// columns and two rows, 46 instructions for 32 multiply-accumulates, the
/// widened inputs loaded once for both rows.
///
/// The registers are fixed because `ldm` loads its list in ascending
/// register order: `r2`, `r3` must receive the pairs `(x0, x2)`, `(x1, x3)`.
/// `r6` and `r7` are not used: Rust does not hand them to `asm!` (LLVM's
/// base and frame pointers on Thumb), and the loop fits in the other
/// registers, so it saves nothing on the stack.
#[inline(always)]
fn row_pairs(weights: &[u8], n: usize, start: usize, pairs: &[[u32; PASS_WORDS]], acc: &mut [i32]) {
    let passes = pairs.len();
    let cols = passes * PASS;
    let pair_count = (acc.len() / 2).min(weights.len().checked_div(n).unwrap_or(0) / 2);
    let Some(end) = start.checked_add(cols) else { return };
    let (Some(first), Some(second)) =
        (weights.get(start..), weights.get(n.saturating_add(start)..))
    else {
        return;
    };
    if passes == 0 || pair_count == 0 || end > n {
        return;
    }
    let mut state = RowLoop {
        acc: acc.as_mut_ptr(),
        left: pair_count,
        pairs: pairs.as_flattened().as_ptr(),
        passes,
        skip: 2 * n - cols,
    };
    // SAFETY: row pair `k < pair_count` reads bytes `start..end` of rows
    // `2k` and `2k + 1`: `r4` walks `2k·n + start .. 2k·n + end` of
    // `weights` and `r5` the same plus `n`, then both advance by `skip` to
    // the next pair. With `end ≤ n` and `2·pair_count·n ≤ weights.len()`
    // (both checked above) every byte lies in `weights`. Each pass reads
    // PASS_WORDS words at `r8`, reset to `pairs` for every row pair, and
    // there are `passes = pairs.len()` of them. It reads and writes
    // `acc[2k]`, `acc[2k + 1]`, in `acc` since `pair_count ≤ acc.len() / 2`,
    // and `state`, through `r11`. `passes ≥ 1` and `pair_count ≥ 1` (checked),
    // so neither count wraps at its `subs`. `ldm` and `ldrd`/`strd` need
    // word-aligned addresses, which `u32`, `i32` and `RowLoop` are;
    // `ldr` of the weights may be unaligned, which ARMv7-M permits for
    // single loads (the firmware leaves `CCR.UNALIGN_TRP` clear). No stack;
    // the flags (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "1:",
            "ldr    r2, [r11]",
            "ldrd   r0, r1, [r2]",
            "ldrd   r8, r9, [r11, #8]",
            "2:",
            ".rept  4",
            "ldm    r8!, {{r2, r3}}",
            "ldr    r10, [r4], #4",
            "ldr    r12, [r5], #4",
            "sxtb16 lr, r10",
            "sxtb16 r10, r10, ror #8",
            "smlad  r0, lr, r2, r0",
            "smlad  r0, r10, r3, r0",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r1, lr, r2, r1",
            "smlad  r1, r12, r3, r1",
            ".endr",
            "subs   r9, r9, #1",
            "bne    2b",
            "ldrd   r2, r3, [r11]",
            "ldr    r10, [r11, #16]",
            "strd   r0, r1, [r2], #8",
            "add    r4, r10",
            "add    r5, r10",
            "subs   r3, r3, #1",
            "strd   r2, r3, [r11]",
            "bne    1b",
            out("r0") _,
            out("r1") _,
            out("r2") _,
            out("r3") _,
            inout("r4") first.as_ptr() => _,
            inout("r5") second.as_ptr() => _,
            out("r8") _,
            out("r9") _,
            out("r10") _,
            in("r11") &raw mut state,
            out("r12") _,
            out("lr") _,
            options(nostack),
        );
    }
}

/// The loop state of [`rows_x2`], at `r11`, as in [`RowLoop`].
#[repr(C)]
struct RowLoop2 {
    /// The accumulators of the next row, one per input.
    acc: [*mut i32; 2],
    /// Rows still to do.
    left: usize,
    /// The interleaved widened inputs, from the first.
    pairs: *const u32,
    /// Passes of [`PASS`] columns per row.
    passes: usize,
    /// From the end of a row's columns to the same column of the next row.
    skip: usize,
}

// As for [`RowLoop`].
const _: () = {
    use core::mem::offset_of;
    assert!(offset_of!(RowLoop2, acc) == 0 && offset_of!(RowLoop2, left) == 8);
    assert!(offset_of!(RowLoop2, pairs) == 12 && offset_of!(RowLoop2, passes) == 16);
    assert!(offset_of!(RowLoop2, skip) == 20);
};

/// `acc[k][o] += Σ_c w[o·n + start + c] · x_k[start + c]` for both inputs
/// `k`, over the columns `c` of the whole passes in `pairs` (interleaved by
/// [`interleave`]), for every row that `weights` and both accumulators hold,
/// in one `asm!` loop: per pass of [`PASS`] columns, 34 instructions for 32
/// multiply-accumulates, each weight word split once for both inputs.
///
/// The registers are fixed because `ldm` loads its list in ascending
/// register order: `r2`, `r3` receive the first input's pairs of a group and
/// `r4`, `r5` the second's. `r6` and `r7` are not used, as in [`row_pairs`].
#[inline(always)]
fn rows_x2(
    weights: &[u8],
    n: usize,
    start: usize,
    pairs: &[[u32; 2 * PASS_WORDS]],
    acc: [&mut [i32]; 2],
) {
    let [acc0, acc1] = acc;
    let passes = pairs.len();
    let cols = passes * PASS;
    let rows = acc0.len().min(acc1.len()).min(weights.len().checked_div(n).unwrap_or(0));
    let (Some(end), Some(first)) = (start.checked_add(cols), weights.get(start..)) else { return };
    if passes == 0 || rows == 0 || end > n {
        return;
    }
    let mut state = RowLoop2 {
        acc: [acc0.as_mut_ptr(), acc1.as_mut_ptr()],
        left: rows,
        pairs: pairs.as_flattened().as_ptr(),
        passes,
        skip: n - cols,
    };
    // SAFETY: row `o < rows` reads bytes `start..end` of row `o`: `r8` walks
    // `o·n + start .. o·n + end` of `weights`, then advances by `skip` to the
    // next row. With `end ≤ n` and `rows·n ≤ weights.len()` (both checked
    // above) every byte lies in `weights`. Each pass reads 2·PASS_WORDS words
    // at `r9`, reset to `pairs` for every row, and there are
    // `passes = pairs.len()` of them. It reads and writes `acc0[o]` and
    // `acc1[o]`, in bounds since `rows ≤ acc0.len(), acc1.len()`, and
    // `state`, through `r11`. `passes ≥ 1` and `rows ≥ 1` (checked), so
    // neither count wraps at its `subs`. `ldm`, `ldrd` and `strd` need
    // word-aligned addresses, which `u32`, `i32` and `RowLoop2` are; `ldr`
    // of the weights may be unaligned, which ARMv7-M permits for single loads
    // (the firmware leaves `CCR.UNALIGN_TRP` clear). No stack; the flags
    // (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "1:",
            "ldrd   r2, r3, [r11]",
            "ldr    r0, [r2]",
            "ldr    r1, [r3]",
            "ldrd   r9, r10, [r11, #12]",
            "2:",
            ".rept  4",
            "ldm    r9!, {{r2, r3, r4, r5}}",
            "ldr    r12, [r8], #4",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r0, lr, r2, r0",
            "smlad  r0, r12, r3, r0",
            "smlad  r1, lr, r4, r1",
            "smlad  r1, r12, r5, r1",
            ".endr",
            "subs   r10, r10, #1",
            "bne    2b",
            "ldrd   r2, r3, [r11]",
            "str    r0, [r2], #4",
            "str    r1, [r3], #4",
            "strd   r2, r3, [r11]",
            "ldr    r4, [r11, #20]",
            "add    r8, r4",
            "ldr    r4, [r11, #8]",
            "subs   r4, r4, #1",
            "str    r4, [r11, #8]",
            "bne    1b",
            out("r0") _,
            out("r1") _,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            inout("r8") first.as_ptr() => _,
            out("r9") _,
            out("r10") _,
            in("r11") &raw mut state,
            out("r12") _,
            out("lr") _,
            options(nostack),
        );
    }
}

/// As [`rows_x2`], two rows at a time: per pass of [`PASS`] columns, two
/// rows and both inputs, 62 instructions for 64 multiply-accumulates, each
/// weight word split once for both inputs and each `ldm` of the inputs'
/// pairs shared by both rows.
///
/// The loop needs 14 registers, `r6` and `r7` among them, which Rust does
/// not hand to `asm!` (LLVM's base and frame pointers): the block saves them
/// on the stack with `r11` (the loop state, reloaded from there) and
/// restores them before it ends. Nothing addresses memory through them
/// meanwhile.
#[inline(always)]
fn row_pairs_x2(
    weights: &[u8],
    n: usize,
    start: usize,
    pairs: &[[u32; 2 * PASS_WORDS]],
    acc: [&mut [i32]; 2],
) {
    let [acc0, acc1] = acc;
    let passes = pairs.len();
    let cols = passes * PASS;
    let rows = acc0.len().min(acc1.len()).min(weights.len().checked_div(n).unwrap_or(0));
    let pair_count = rows / 2;
    let Some(end) = start.checked_add(cols) else { return };
    let (Some(first), Some(second)) =
        (weights.get(start..), weights.get(n.saturating_add(start)..))
    else {
        return;
    };
    if passes == 0 || pair_count == 0 || end > n {
        return;
    }
    let mut state = RowLoop2 {
        acc: [acc0.as_mut_ptr(), acc1.as_mut_ptr()],
        left: pair_count,
        pairs: pairs.as_flattened().as_ptr(),
        passes,
        skip: 2 * n - cols,
    };
    // SAFETY: row pair `k < pair_count` reads bytes `start..end` of rows
    // `2k` and `2k + 1`: `r8` walks `2k·n + start .. 2k·n + end` of
    // `weights` and `r10` the same plus `n`, then both advance by `skip` to
    // the next pair. With `end ≤ n` and `2·pair_count·n ≤ weights.len()`
    // (both checked above) every byte lies in `weights`. Each pass reads
    // 2·PASS_WORDS words at `r9`, reset to `pairs` for every row pair, and
    // there are `passes = pairs.len()` of them. It reads and writes
    // `acc0[2k..2k + 2]` and `acc1[2k..2k + 2]`, in bounds since
    // `2·pair_count ≤ acc0.len(), acc1.len()`, and `state`, whose address it
    // keeps in the stack slot of `r11`. `passes ≥ 1` and `pair_count ≥ 1`
    // (checked), so neither count wraps at its `subs`. The 16 bytes it pushes
    // are popped before the end, which restores `r6`, `r7` and `r11`
    // (`lr`'s slot only keeps the stack 8-byte aligned). `ldm`, `ldrd` and
    // `strd` need word-aligned addresses, which `u32`, `i32`, `RowLoop2` and
    // the stack are; `ldr` of the weights may be unaligned, which ARMv7-M
    // permits for single loads (the firmware leaves `CCR.UNALIGN_TRP`
    // clear). The flags (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "push   {{r6, r7, r11, lr}}",
            "1:",
            "ldr    lr, [sp, #8]",
            "ldrd   r2, r3, [lr]",
            "ldrd   r0, r1, [r2]",
            "ldrd   r6, r7, [r3]",
            "ldrd   r9, r11, [lr, #12]",
            "2:",
            ".rept  4",
            "ldm    r9!, {{r2, r3, r4, r5}}",
            "ldr    r12, [r8], #4",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r0, lr, r2, r0",
            "smlad  r0, r12, r3, r0",
            "smlad  r6, lr, r4, r6",
            "smlad  r6, r12, r5, r6",
            "ldr    r12, [r10], #4",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r1, lr, r2, r1",
            "smlad  r1, r12, r3, r1",
            "smlad  r7, lr, r4, r7",
            "smlad  r7, r12, r5, r7",
            ".endr",
            "subs   r11, r11, #1",
            "bne    2b",
            "ldr    lr, [sp, #8]",
            "ldrd   r2, r3, [lr]",
            "strd   r0, r1, [r2], #8",
            "strd   r6, r7, [r3], #8",
            "strd   r2, r3, [lr]",
            "ldr    r4, [lr, #20]",
            "add    r8, r4",
            "add    r10, r4",
            "ldr    r4, [lr, #8]",
            "subs   r4, r4, #1",
            "str    r4, [lr, #8]",
            "bne    1b",
            "pop    {{r6, r7, r11, lr}}",
            out("r0") _,
            out("r1") _,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            inout("r8") first.as_ptr() => _,
            out("r9") _,
            inout("r10") second.as_ptr() => _,
            in("r11") &raw mut state,
            out("r12") _,
            out("lr") _,
        );
    }
}

/// Columns of the layer that [`dense2_relu`] runs fully unrolled: the
/// hidden width of the shipped models.
const FUSED_COLUMNS: usize = 64;

/// What the loop of [`row_triples_relu`] keeps in memory: it needs every
/// register for the sums of three rows and two inputs.
#[repr(C)]
struct TripleLoop {
    /// The little-endian `i32` biases of the next row triple.
    bias: *const u8,
    /// The little-endian `i32` multipliers of the next row triple.
    multiplier: *const u8,
    /// The shifts of the next row triple.
    shift: *const u8,
    /// Where the next triple's activations go, one pointer per input.
    out: [*mut i8; 2],
    /// Row triples still to do.
    left: usize,
}

// The asm addresses the fields by these offsets (`[lr, #k]`).
const _: () = {
    use core::mem::offset_of;
    assert!(offset_of!(TripleLoop, bias) == 0 && offset_of!(TripleLoop, multiplier) == 4);
    assert!(offset_of!(TripleLoop, shift) == 8 && offset_of!(TripleLoop, out) == 12);
    assert!(offset_of!(TripleLoop, left) == 20);
};

/// [`super::dense2_relu_i8`] on its fast shape: [`FUSED_COLUMNS`] columns,
/// every shift on the 32-bit path of
/// [`relu_requantize`](crate::requant::relu_requantize). Returns `false`,
/// having written nothing, on any other shape.
///
/// The row triples run in one `asm!` loop ([`row_triples_relu`]), which
/// starts the sums from the biases and requantizes them in registers; the
/// last `rows mod 3` rows take [`rows_x2`] over the same widened inputs.
/// Fewer than three rows are not its shape.
#[inline(never)]
pub(super) fn dense2_relu<'a>(
    layer: super::DenseRelu<'_>,
    x: [&'a [i8]; 2],
    out: [&mut [i8]; 2],
) -> bool {
    let passes = |x: &'a [i8]| x.get(..FUSED_COLUMNS).map(|x| x.as_chunks::<PASS>().0);
    let (Some(p0), Some(p1)) = (passes(x[0]), passes(x[1])) else { return false };
    if !dense2_fits(&layer, &out) {
        return false;
    }
    let widened: Widened2 = core::array::from_fn(|p| match (p0.get(p), p1.get(p)) {
        (Some(a), Some(b)) => interleave(widen(a), widen(b)),
        _ => [0; 2 * PASS_WORDS],
    });
    dense2_widened(layer, &widened, out);
    true
}

/// Two inputs of [`FUSED_COLUMNS`] columns as [`row_triples_relu`] reads
/// them: per pass of [`PASS`] columns, [`interleave`] of their [`widen`].
type Widened2 = [[u32; 2 * PASS_WORDS]; FUSED_COLUMNS / PASS];

/// Whether [`dense2_relu`] takes `layer` into `out`: its fast shape, at
/// least three rows, room for every row.
fn dense2_fits(layer: &super::DenseRelu<'_>, out: &[&mut [i8]; 2]) -> bool {
    let rows = layer.shift.len();
    rows >= 3
        && layer.columns == FUSED_COLUMNS
        && layer.weights.len() == rows * FUSED_COLUMNS
        && layer.bias.len() == 4 * rows
        && layer.multiplier.len() == 4 * rows
        && out.iter().all(|o| o.len() >= rows)
        && crate::requant::all_high_word(layer.shift)
}

/// [`dense2_relu`] from the widened inputs, on a layer that
/// [`dense2_fits`].
#[inline(always)]
fn dense2_widened(layer: super::DenseRelu<'_>, widened: &Widened2, out: [&mut [i8]; 2]) {
    let super::DenseRelu { weights, bias, multiplier, shift, .. } = layer;
    let rows = shift.len();
    let [out0, out1] = out;
    let triples = rows / 3;
    row_triples_relu(
        weights,
        (bias, multiplier, shift),
        widened,
        [&mut *out0, &mut *out1],
        triples,
    );
    // The last `rows mod 3` rows, one or two: a row at a time over the same
    // widened pairs (`rows_x2`), from the biases, then requantized.
    let done = 3 * triples;
    let (Some(w), Some(b), Some(m), Some(s)) = (
        weights.get(done * FUSED_COLUMNS..),
        bias.get(4 * done..),
        multiplier.get(4 * done..),
        shift.get(done..),
    ) else {
        return;
    };
    let mut acc = [[0i32; 2]; 2];
    for (a, b) in acc.iter_mut().flat_map(|a| a.iter_mut().zip(b.as_chunks::<4>().0)) {
        *a = i32::from_le_bytes(*b);
    }
    let rest = rows - done;
    let [a0, a1] = &mut acc;
    if let (Some(a0), Some(a1)) = (a0.get_mut(..rest), a1.get_mut(..rest)) {
        rows_x2(w, FUSED_COLUMNS, 0, widened, [a0, a1]);
    }
    let channels = m.as_chunks::<4>().0.iter().zip(s).take(rest);
    let outputs = out0.get_mut(done..).unwrap_or(&mut []).iter_mut();
    let outputs = outputs.zip(out1.get_mut(done..).unwrap_or(&mut []).iter_mut());
    for (((o0, o1), (m, &s)), (&a0, &a1)) in outputs.zip(channels).zip(acc[0].iter().zip(&acc[1])) {
        let (m, k) = (i32::from_le_bytes(*m), s.wrapping_sub(crate::requant::FAST_SHIFT));
        *o0 = crate::requant::relu_requantize_high(a0, m, k);
        *o1 = crate::requant::relu_requantize_high(a1, m, k);
    }
}

/// `out[k][o] = relu_requantize_high(bias[o] + Σ_c w[o·64 + c] · x_k[c], m[o],
/// shift[o] − 33)` for both inputs `k` and the rows `o < 3·triples`, in one
/// `asm!` loop over row triples, fully unrolled over the [`FUSED_COLUMNS`]
/// columns: per group of four columns, 23 instructions for 24
/// multiply-accumulates, each `ldm` of the inputs' pairs shared by three
/// rows and each weight word split once for both inputs. The sums start from
/// the biases and are requantized in registers (`smmul`, `asr`, `usat`, as
/// [`relu_requantize_high`](crate::requant::relu_requantize_high) compiles),
/// so no accumulator touches memory.
///
/// The loop needs 14 registers; `r6` and `r7` (LLVM's base and frame
/// pointers, which Rust does not hand to `asm!`) are saved on the stack with
/// `r11` and restored before the block ends, as in [`row_pairs_x2`].
#[inline(always)]
fn row_triples_relu(
    weights: &[u8],
    (bias, multiplier, shift): (&[u8], &[u8], &[u8]),
    pairs: &[[u32; 2 * PASS_WORDS]; FUSED_COLUMNS / PASS],
    out: [&mut [i8]; 2],
    triples: usize,
) {
    let [out0, out1] = out;
    let rows = 3 * triples;
    let fits = weights.len() >= rows * FUSED_COLUMNS
        && bias.len() >= 4 * rows
        && multiplier.len() >= 4 * rows
        && shift.len() >= rows
        && out0.len() >= rows
        && out1.len() >= rows;
    if triples == 0 || !fits {
        return;
    }
    let mut state = TripleLoop {
        bias: bias.as_ptr(),
        multiplier: multiplier.as_ptr(),
        shift: shift.as_ptr(),
        out: [out0.as_mut_ptr(), out1.as_mut_ptr()],
        left: triples,
    };
    // SAFETY: row triple `t < triples` reads bytes `192·t .. 192·t + 192` of
    // `weights` (`r8`, rows `3t`, `3t + 1`, `3t + 2` at offsets 0, 64 and 128,
    // the first row's pointer advancing by 4 per group and then by 128 to the
    // next triple), bytes `12·t .. 12·t + 12` of `bias` and `multiplier`,
    // bytes `3·t .. 3·t + 3` of `shift`, and writes bytes `3·t .. 3·t + 3` of
    // both outputs: all in bounds, since `3·triples` rows fit in every slice
    // (checked above). Each triple reads the 64 words of `pairs` at `r9`,
    // which it steps back to the start after the triple. `triples ≥ 1`
    // (checked), so the count does not wrap at its `subs`. It reads and writes
    // `state`, whose address it keeps in the stack slot of `r11`. The 16
    // bytes it pushes are popped before the end, which restores `r6`, `r7`
    // and `r11` (`lr`'s slot only keeps the stack 8-byte aligned). `ldm`
    // needs a word-aligned address, which `pairs` (`u32`) has; the `ldr` of
    // weights, biases and multipliers may be unaligned, which ARMv7-M permits
    // for single loads (the firmware leaves `CCR.UNALIGN_TRP` clear). Every
    // shift is in `33..=62` (the caller's `all_high_word`), so each `asr` is
    // by `0..=29`. The flags (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "push   {{r6, r7, r11, lr}}",
            "1:",
            "ldr    lr, [sp, #8]",
            "ldr    r12, [lr]",
            "ldr    r0, [r12], #4",
            "ldr    r1, [r12], #4",
            "ldr    r10, [r12], #4",
            "str    r12, [lr]",
            "mov    r6, r0",
            "mov    r7, r1",
            "mov    r11, r10",
            ".rept  16",
            "ldm    r9!, {{r2, r3, r4, r5}}",
            "ldr    r12, [r8, #64]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r1, lr, r2, r1",
            "smlad  r1, r12, r3, r1",
            "smlad  r7, lr, r4, r7",
            "smlad  r7, r12, r5, r7",
            "ldr    r12, [r8, #128]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r10, lr, r2, r10",
            "smlad  r10, r12, r3, r10",
            "smlad  r11, lr, r4, r11",
            "smlad  r11, r12, r5, r11",
            "ldr    r12, [r8], #4",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r0, lr, r2, r0",
            "smlad  r0, r12, r3, r0",
            "smlad  r6, lr, r4, r6",
            "smlad  r6, r12, r5, r6",
            ".endr",
            "sub    r9, r9, #256",
            "add    r8, r8, #128",
            "ldr    lr, [sp, #8]",
            "ldr    r2, [lr, #4]",
            "ldr    r3, [lr, #8]",
            // Row 0 (r0, r6), row 1 (r1, r7), row 2 (r10, r11): the high
            // word of sum·m, shifted by shift − 33, plus one, halved and
            // saturated to 0..=127.
            "ldr    r4, [r2], #4",
            "ldrb   r5, [r3], #1",
            "sub    r5, r5, #33",
            "smmul  r12, r0, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r0, #7, r12, asr #1",
            "smmul  r12, r6, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r6, #7, r12, asr #1",
            "ldr    r4, [r2], #4",
            "ldrb   r5, [r3], #1",
            "sub    r5, r5, #33",
            "smmul  r12, r1, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r1, #7, r12, asr #1",
            "smmul  r12, r7, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r7, #7, r12, asr #1",
            "ldr    r4, [r2], #4",
            "ldrb   r5, [r3], #1",
            "sub    r5, r5, #33",
            "smmul  r12, r10, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r10, #7, r12, asr #1",
            "smmul  r12, r11, r4",
            "asr    r12, r12, r5",
            "add    r12, r12, #1",
            "usat   r11, #7, r12, asr #1",
            "str    r2, [lr, #4]",
            "str    r3, [lr, #8]",
            "ldrd   r2, r3, [lr, #12]",
            "strb   r0, [r2], #1",
            "strb   r1, [r2], #1",
            "strb   r10, [r2], #1",
            "strb   r6, [r3], #1",
            "strb   r7, [r3], #1",
            "strb   r11, [r3], #1",
            "strd   r2, r3, [lr, #12]",
            "ldr    r2, [lr, #20]",
            "subs   r2, r2, #1",
            "str    r2, [lr, #20]",
            "bne    1b",
            "pop    {{r6, r7, r11, lr}}",
            out("r0") _,
            out("r1") _,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            inout("r8") weights.as_ptr() => _,
            inout("r9") pairs.as_flattened().as_ptr() => _,
            out("r10") _,
            in("r11") &raw mut state,
            out("r12") _,
            out("lr") _,
        );
    }
}

/// [`super::first_pair_relu`]: `false`, having written nothing, unless
/// every slice holds `channels.len()` outputs and every shift is on the
/// 32-bit path.
///
/// One `asm!` loop, 18 instructions per output for both evaluations, in 12
/// registers: `r6` and `r7` are not used, as in [`row_pairs`].
#[inline(never)]
pub(super) fn first_pair_relu(
    channels: &[[u32; 2]],
    goals: [u32; 2],
    (multiplier, shift): (&[u8], &[u8]),
    out: [&mut [i8]; 2],
) -> bool {
    let [out0, out1] = out;
    let m = channels.len();
    let fits = multiplier.len() == 4 * m
        && shift.len() == m
        && out0.len() >= m
        && out1.len() >= m
        && crate::requant::all_high_word(shift);
    if m == 0 || !fits {
        return false;
    }
    // SAFETY: output `o < m` reads the two words of `channels[o]` (`r0`, by
    // 8 bytes per output), bytes `4·o .. 4·o + 4` of `multiplier` (`r2`) and
    // byte `o` of `shift` (`r3`), and writes byte `o` of both outputs (`r4`,
    // `r5`): all in bounds, since every slice holds `m` outputs (checked
    // above). `m ≥ 1` (checked), so the count does not wrap at its `subs`.
    // `ldrd` needs a word-aligned address, which `[u32; 2]` has; the `ldr`
    // of the multipliers may be unaligned, which ARMv7-M permits for single
    // loads (the firmware leaves `CCR.UNALIGN_TRP` clear). Every shift is in
    // `33..=62` (`all_high_word`), so each `asr` is by `0..=29`. No stack; the
    // flags (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "1:",
            "ldrd   r10, r11, [r0], #8",
            "smlad  r12, r11, r8, r10",
            "smlad  r11, r11, r9, r10",
            "ldr    r10, [r2], #4",
            "ldrb   lr, [r3], #1",
            "sub    lr, lr, #33",
            "smmul  r12, r12, r10",
            "smmul  r11, r11, r10",
            "asr    r12, r12, lr",
            "asr    r11, r11, lr",
            "add    r12, r12, #1",
            "add    r11, r11, #1",
            "usat   r12, #7, r12, asr #1",
            "usat   r11, #7, r11, asr #1",
            "strb   r12, [r4], #1",
            "strb   r11, [r5], #1",
            "subs   r1, r1, #1",
            "bne    1b",
            inout("r0") channels.as_ptr() => _,
            inout("r1") m => _,
            inout("r2") multiplier.as_ptr() => _,
            inout("r3") shift.as_ptr() => _,
            inout("r4") out0.as_mut_ptr() => _,
            inout("r5") out1.as_mut_ptr() => _,
            in("r8") goals[0],
            in("r9") goals[1],
            out("r10") _,
            out("r11") _,
            out("r12") _,
            out("lr") _,
            options(nostack),
        );
    }
    true
}

/// Points per block of [`super::min_dist2_blocks`]: one `vldm` of 16 registers.
#[cfg(target_abi = "eabihf")]
pub const DIST_BLOCK: usize = 8;

// The asm reads a point as two consecutive `f32`, `x` first.
#[cfg(target_abi = "eabihf")]
const _: () = {
    assert!(core::mem::size_of::<crate::Point>() == 8);
    assert!(core::mem::align_of::<crate::Point>() == 4);
};

/// [`super::min_dist2_blocks`]: `min(m, dist2(h, p))` over the points `h`
/// of `blocks`, in one `asm!` loop: per block one `vldm` of the 16
/// coordinates, then per point `vsub`, `vsub`, `vmul`, `vmul`, `vadd` (the
/// order and roundings of [`crate::geometry::dist2`]) and a compare and
/// select, with no lane bookkeeping. Only with a hardware FPU (`eabihf`).
#[cfg(target_abi = "eabihf")]
#[inline(never)]
pub(super) fn min_dist2_blocks(
    blocks: &[[crate::Point; DIST_BLOCK]],
    p: &crate::Point,
    m: f32,
) -> f32 {
    if blocks.is_empty() {
        return m;
    }
    let min_bits: u32;
    // SAFETY: block `b < blocks.len()` reads the 16 words of `blocks[b]`
    // (`r0`, by 64 bytes per block), which hold its eight points' `x` and `y`
    // in that order (the layout checked above). `blocks` is not empty
    // (checked), so the count does not wrap at its `subs`. `vldm` needs a
    // word-aligned address, which `Point` (`f32`) has. The minimum and the
    // point pass through core registers (Rust hands `s` registers to `asm!`
    // only with double-precision VFP, which the Cortex-M4F lacks); `s0`–`s18`
    // and the flags (`subs`, `vmrs`) are clobbered. No stack.
    unsafe {
        asm!(
            "vmov   s16, r2",
            "vmov   s17, r3",
            "vmov   s18, r12",
            "1:",
            "vldm   r0!, {{s0-s15}}",
            "vsub.f32 s0, s0, s17",
            "vsub.f32 s1, s1, s18",
            "vmul.f32 s0, s0, s0",
            "vmul.f32 s1, s1, s1",
            "vadd.f32 s0, s0, s1",
            "vcmp.f32 s0, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s0",
            "vsub.f32 s2, s2, s17",
            "vsub.f32 s3, s3, s18",
            "vmul.f32 s2, s2, s2",
            "vmul.f32 s3, s3, s3",
            "vadd.f32 s2, s2, s3",
            "vcmp.f32 s2, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s2",
            "vsub.f32 s4, s4, s17",
            "vsub.f32 s5, s5, s18",
            "vmul.f32 s4, s4, s4",
            "vmul.f32 s5, s5, s5",
            "vadd.f32 s4, s4, s5",
            "vcmp.f32 s4, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s4",
            "vsub.f32 s6, s6, s17",
            "vsub.f32 s7, s7, s18",
            "vmul.f32 s6, s6, s6",
            "vmul.f32 s7, s7, s7",
            "vadd.f32 s6, s6, s7",
            "vcmp.f32 s6, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s6",
            "vsub.f32 s8, s8, s17",
            "vsub.f32 s9, s9, s18",
            "vmul.f32 s8, s8, s8",
            "vmul.f32 s9, s9, s9",
            "vadd.f32 s8, s8, s9",
            "vcmp.f32 s8, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s8",
            "vsub.f32 s10, s10, s17",
            "vsub.f32 s11, s11, s18",
            "vmul.f32 s10, s10, s10",
            "vmul.f32 s11, s11, s11",
            "vadd.f32 s10, s10, s11",
            "vcmp.f32 s10, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s10",
            "vsub.f32 s12, s12, s17",
            "vsub.f32 s13, s13, s18",
            "vmul.f32 s12, s12, s12",
            "vmul.f32 s13, s13, s13",
            "vadd.f32 s12, s12, s13",
            "vcmp.f32 s12, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s12",
            "vsub.f32 s14, s14, s17",
            "vsub.f32 s15, s15, s18",
            "vmul.f32 s14, s14, s14",
            "vmul.f32 s15, s15, s15",
            "vadd.f32 s14, s14, s15",
            "vcmp.f32 s14, s16",
            "vmrs   APSR_nzcv, fpscr",
            "it     mi",
            "vmovmi.f32 s16, s14",
            "subs   r1, r1, #1",
            "bne    1b",
            "vmov   r2, s16",
            inout("r0") blocks.as_ptr() => _,
            inout("r1") blocks.len() => _,
            inout("r2") m.to_bits() => min_bits,
            in("r3") p.x.to_bits(),
            in("r12") p.y.to_bits(),
            out("s16") _,
            out("s17") _,
            out("s18") _,
            out("s0") _,
            out("s1") _,
            out("s2") _,
            out("s3") _,
            out("s4") _,
            out("s5") _,
            out("s6") _,
            out("s7") _,
            out("s8") _,
            out("s9") _,
            out("s10") _,
            out("s11") _,
            out("s12") _,
            out("s13") _,
            out("s14") _,
            out("s15") _,
            options(nostack),
        );
    }
    f32::from_bits(min_bits)
}

/// What the loop of [`row_sextets_relu`] keeps in memory: it needs every
/// register but the stack slot's for the sums of six rows.
#[repr(C)]
struct SextetLoop {
    /// The little-endian `i32` biases of the next six rows.
    bias: *const u8,
    /// The little-endian `i32` multipliers of the next six rows.
    multiplier: *const u8,
    /// The shifts of the next six rows.
    shift: *const u8,
    /// Where the next six activations go.
    out: *mut i8,
    /// Passes of six rows still to do.
    left: usize,
}

// The asm addresses the fields by these offsets (`[lr, #k]`).
const _: () = {
    use core::mem::offset_of;
    assert!(offset_of!(SextetLoop, bias) == 0 && offset_of!(SextetLoop, multiplier) == 4);
    assert!(offset_of!(SextetLoop, shift) == 8 && offset_of!(SextetLoop, out) == 12);
    assert!(offset_of!(SextetLoop, left) == 16);
};

/// [`super::dense_relu_i8`] on the fast shape of [`dense2_relu`], for one
/// input: six rows per pass in one `asm!` loop ([`row_sextets_relu`]), the
/// last `rows mod 6` rows as a pass over the last six. Returns `false`,
/// having written nothing, on any other shape, or fewer than six rows.
#[inline(never)]
pub(super) fn dense_relu(layer: super::DenseRelu<'_>, x: &[i8], out: &mut [i8]) -> bool {
    let super::DenseRelu { weights, columns, bias, multiplier, shift } = layer;
    let rows = shift.len();
    let shapes = rows >= 6
        && columns == FUSED_COLUMNS
        && weights.len() == rows * FUSED_COLUMNS
        && bias.len() == 4 * rows
        && multiplier.len() == 4 * rows
        && out.len() >= rows
        && crate::requant::all_high_word(shift);
    let Some(passes) = x.get(..FUSED_COLUMNS).map(|x| x.as_chunks::<PASS>().0) else {
        return false;
    };
    if !shapes {
        return false;
    }
    let widened: [[u32; PASS_WORDS]; FUSED_COLUMNS / PASS] =
        core::array::from_fn(|p| passes.get(p).map_or([0; PASS_WORDS], widen));
    let sextets = rows / 6;
    row_sextets_relu(weights, (bias, multiplier, shift), &widened, &mut *out, sextets);
    // The rows it repeats get the same bits again.
    let last = rows - 6;
    if !rows.is_multiple_of(6) {
        let (Some(w), Some(b), Some(m), Some(s), Some(o)) = (
            weights.get(last * FUSED_COLUMNS..),
            bias.get(4 * last..),
            multiplier.get(4 * last..),
            shift.get(last..),
            out.get_mut(last..),
        ) else {
            return true;
        };
        row_sextets_relu(w, (b, m, s), &widened, o, 1);
    }
    true
}

/// As [`row_triples_relu`], for one input and six rows per pass: per group
/// of four columns, 31 instructions for 24 multiply-accumulates, each `ldm`
/// of the input's pairs shared by six rows. `r6` and `r7` are not used, as
/// in [`row_pairs`]; `r11` is saved with `lr` and holds a sum meanwhile.
#[inline(always)]
fn row_sextets_relu(
    weights: &[u8],
    (bias, multiplier, shift): (&[u8], &[u8], &[u8]),
    pairs: &[[u32; PASS_WORDS]; FUSED_COLUMNS / PASS],
    out: &mut [i8],
    sextets: usize,
) {
    let rows = 6 * sextets;
    let fits = weights.len() >= rows * FUSED_COLUMNS
        && bias.len() >= 4 * rows
        && multiplier.len() >= 4 * rows
        && shift.len() >= rows
        && out.len() >= rows;
    if sextets == 0 || !fits {
        return;
    }
    let mut state = SextetLoop {
        bias: bias.as_ptr(),
        multiplier: multiplier.as_ptr(),
        shift: shift.as_ptr(),
        out: out.as_mut_ptr(),
        left: sextets,
    };
    // SAFETY: pass `t < sextets` reads bytes `384·t .. 384·t + 384` of
    // `weights` (`r8`, rows `6t .. 6t + 6` at offsets 0, 64, …, 320, the
    // first row's pointer advancing by 4 per group and then by 320 to the
    // next pass), bytes `24·t .. 24·t + 24` of `bias` and `multiplier`,
    // bytes `6·t .. 6·t + 6` of `shift`, and writes bytes `6·t .. 6·t + 6` of
    // `out`: all in bounds, since `6·sextets` rows fit in every slice
    // (checked above). Each pass reads the 32 words of `pairs` at `r9`, which
    // it steps back to the start after the pass. `sextets ≥ 1` (checked), so
    // the count does not wrap at its `subs`. It reads and writes `state`,
    // whose address it keeps in the stack slot of `r11`; the 8 bytes it
    // pushes are popped before the end, which restores `r11`. `ldm` needs a
    // word-aligned address, which `pairs` (`u32`) has; the `ldr` of weights,
    // biases and multipliers may be unaligned, which ARMv7-M permits for
    // single loads (the firmware leaves `CCR.UNALIGN_TRP` clear). Every shift
    // is in `33..=62` (the caller's `all_high_word`), so each `asr` is by
    // `0..=29`. The flags (`subs`) and the Q flag (`smlad`) are clobbered.
    unsafe {
        asm!(
            "push   {{r11, lr}}",
            "1:",
            "ldr    lr, [sp]",
            "ldr    r12, [lr]",
            "ldr    r0, [r12], #4",
            "ldr    r1, [r12], #4",
            "ldr    r4, [r12], #4",
            "ldr    r5, [r12], #4",
            "ldr    r10, [r12], #4",
            "ldr    r11, [r12], #4",
            "str    r12, [lr]",
            ".rept  16",
            "ldm    r9!, {{r2, r3}}",
            "ldr    r12, [r8, #64]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r1, lr, r2, r1",
            "smlad  r1, r12, r3, r1",
            "ldr    r12, [r8, #128]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r4, lr, r2, r4",
            "smlad  r4, r12, r3, r4",
            "ldr    r12, [r8, #192]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r5, lr, r2, r5",
            "smlad  r5, r12, r3, r5",
            "ldr    r12, [r8, #256]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r10, lr, r2, r10",
            "smlad  r10, r12, r3, r10",
            "ldr    r12, [r8, #320]",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r11, lr, r2, r11",
            "smlad  r11, r12, r3, r11",
            "ldr    r12, [r8], #4",
            "sxtb16 lr, r12",
            "sxtb16 r12, r12, ror #8",
            "smlad  r0, lr, r2, r0",
            "smlad  r0, r12, r3, r0",
            ".endr",
            "sub    r9, r9, #128",
            "add    r8, r8, #320",
            "ldr    r2, [sp]",
            "ldr    r12, [r2, #4]",
            "ldr    lr, [r2, #8]",
            // Each sum: the high word of sum·m, shifted by shift − 33, plus
            // one, halved and saturated to 0..=127.
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r0, r0, r2",
            "asr    r0, r0, r3",
            "add    r0, r0, #1",
            "usat   r0, #7, r0, asr #1",
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r1, r1, r2",
            "asr    r1, r1, r3",
            "add    r1, r1, #1",
            "usat   r1, #7, r1, asr #1",
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r4, r4, r2",
            "asr    r4, r4, r3",
            "add    r4, r4, #1",
            "usat   r4, #7, r4, asr #1",
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r5, r5, r2",
            "asr    r5, r5, r3",
            "add    r5, r5, #1",
            "usat   r5, #7, r5, asr #1",
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r10, r10, r2",
            "asr    r10, r10, r3",
            "add    r10, r10, #1",
            "usat   r10, #7, r10, asr #1",
            "ldr    r2, [r12], #4",
            "ldrb   r3, [lr], #1",
            "sub    r3, r3, #33",
            "smmul  r11, r11, r2",
            "asr    r11, r11, r3",
            "add    r11, r11, #1",
            "usat   r11, #7, r11, asr #1",
            "ldr    r2, [sp]",
            "str    r12, [r2, #4]",
            "str    lr, [r2, #8]",
            "ldr    r12, [r2, #12]",
            "strb   r0, [r12], #1",
            "strb   r1, [r12], #1",
            "strb   r4, [r12], #1",
            "strb   r5, [r12], #1",
            "strb   r10, [r12], #1",
            "strb   r11, [r12], #1",
            "str    r12, [r2, #12]",
            "ldr    r3, [r2, #16]",
            "subs   r3, r3, #1",
            "str    r3, [r2, #16]",
            "bne    1b",
            "pop    {{r11, lr}}",
            out("r0") _,
            out("r1") _,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            inout("r8") weights.as_ptr() => _,
            inout("r9") pairs.as_flattened().as_ptr() => _,
            out("r10") _,
            in("r11") &raw mut state,
            out("r12") _,
            out("lr") _,
        );
    }
}

/// [`super::pair_layers_relu`]: `false`, having written nothing, unless
/// layer 0 has [`FUSED_COLUMNS`] outputs, its shifts are all on the 32-bit
/// path, and [`dense2_fits`] the next layer.
#[inline(never)]
pub(super) fn pair_layers_relu(
    first: super::FirstRelu<'_>,
    next: super::DenseRelu<'_>,
    out: [&mut [i8]; 2],
) -> bool {
    let super::FirstRelu { channels, goals, multiplier, shift } = first;
    let first_fits = channels.len() == FUSED_COLUMNS
        && multiplier.len() == 4 * FUSED_COLUMNS
        && shift.len() == FUSED_COLUMNS
        && crate::requant::all_high_word(shift);
    if !(first_fits && dense2_fits(&next, &out)) {
        return false;
    }
    let mut widened: Widened2 = [[0; 2 * PASS_WORDS]; FUSED_COLUMNS / PASS];
    // SAFETY: group `q < 16` of four outputs reads the eight words of
    // `channels[4q .. 4q + 4]` (`r0`, by 8 bytes per output), bytes
    // `16q .. 16q + 16` of `multiplier` (`r2`) and `4q .. 4q + 4` of `shift`
    // (`r3`), all of which hold 64 outputs (checked above), and writes the
    // halfwords at bytes `16q .. 16q + 16` of `widened` (`r4`), whose 256
    // bytes hold the 16 groups: output `4q + j` of input `k` is the half
    // `j >> 1` of word `4q + 2k + (j & 1)`, the pairs `(x0, x2)`, `(x1, x3)`
    // of [`widen`] interleaved as [`interleave`] does. The count starts at
    // 16, so it does not wrap at its `subs`. `ldrd` and `strh` need aligned
    // addresses, which `[u32; 2]` and `u32` have; the `ldr` of the
    // multipliers may be unaligned, which ARMv7-M permits for single loads.
    // Every shift is in `33..=62` (`all_high_word`), so each `asr` is by
    // `0..=29`. No stack; the flags (`subs`) and the Q flag are clobbered.
    unsafe {
        asm!(
            "1:",
            "ldrd   r10, r11, [r0], #8",
            "smlad  r12, r11, r8, r10",
            "smlad  r11, r11, r9, r10",
            "ldr    r10, [r2], #4",
            "ldrb   lr, [r3], #1",
            "sub    lr, lr, #33",
            "smmul  r12, r12, r10",
            "smmul  r11, r11, r10",
            "asr    r12, r12, lr",
            "asr    r11, r11, lr",
            "add    r12, r12, #1",
            "add    r11, r11, #1",
            "usat   r12, #7, r12, asr #1",
            "usat   r11, #7, r11, asr #1",
            "strh   r12, [r4, #0]",
            "strh   r11, [r4, #8]",
            "ldrd   r10, r11, [r0], #8",
            "smlad  r12, r11, r8, r10",
            "smlad  r11, r11, r9, r10",
            "ldr    r10, [r2], #4",
            "ldrb   lr, [r3], #1",
            "sub    lr, lr, #33",
            "smmul  r12, r12, r10",
            "smmul  r11, r11, r10",
            "asr    r12, r12, lr",
            "asr    r11, r11, lr",
            "add    r12, r12, #1",
            "add    r11, r11, #1",
            "usat   r12, #7, r12, asr #1",
            "usat   r11, #7, r11, asr #1",
            "strh   r12, [r4, #4]",
            "strh   r11, [r4, #12]",
            "ldrd   r10, r11, [r0], #8",
            "smlad  r12, r11, r8, r10",
            "smlad  r11, r11, r9, r10",
            "ldr    r10, [r2], #4",
            "ldrb   lr, [r3], #1",
            "sub    lr, lr, #33",
            "smmul  r12, r12, r10",
            "smmul  r11, r11, r10",
            "asr    r12, r12, lr",
            "asr    r11, r11, lr",
            "add    r12, r12, #1",
            "add    r11, r11, #1",
            "usat   r12, #7, r12, asr #1",
            "usat   r11, #7, r11, asr #1",
            "strh   r12, [r4, #2]",
            "strh   r11, [r4, #10]",
            "ldrd   r10, r11, [r0], #8",
            "smlad  r12, r11, r8, r10",
            "smlad  r11, r11, r9, r10",
            "ldr    r10, [r2], #4",
            "ldrb   lr, [r3], #1",
            "sub    lr, lr, #33",
            "smmul  r12, r12, r10",
            "smmul  r11, r11, r10",
            "asr    r12, r12, lr",
            "asr    r11, r11, lr",
            "add    r12, r12, #1",
            "add    r11, r11, #1",
            "usat   r12, #7, r12, asr #1",
            "usat   r11, #7, r11, asr #1",
            "strh   r12, [r4, #6]",
            "strh   r11, [r4, #14]",
            "add    r4, r4, #16",
            "subs   r1, r1, #1",
            "bne    1b",
            inout("r0") channels.as_ptr() => _,
            inout("r1") FUSED_COLUMNS / 4 => _,
            inout("r2") multiplier.as_ptr() => _,
            inout("r3") shift.as_ptr() => _,
            inout("r4") widened.as_flattened_mut().as_mut_ptr() => _,
            in("r8") goals[0],
            in("r9") goals[1],
            out("r10") _,
            out("r11") _,
            out("r12") _,
            out("lr") _,
            options(nostack),
        );
    }
    dense2_widened(next, &widened, out);
    true
}
