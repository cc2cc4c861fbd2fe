//! The portable int8 kernels: plain Rust, every target, and the reference
//! that any optimized kernel must equal bit for bit.

/// Lane accumulators of [`dot_i8`].
pub const LANES: usize = if cfg!(target_pointer_width = "64") { 16 } else { 4 };

/// `Σ w[i] · x[i]`, where each byte of `w` is an `i8` bit pattern.
/// Extra elements of the longer slice are ignored.
///
/// Blocks of [`LANES`] go to as many lane accumulators: 16 on 64-bit targets,
/// a shape that compilers turn into paired multiply-adds (`pmaddwd` on x86),
/// and 4 on 32-bit microcontrollers, whose 13 usable registers would spill 16
/// lanes to the stack on every multiply. Wrapping `i32` addition is
/// associative, so the order of the sum changes no bit.
///
/// # Examples
/// ```
/// use monitor_core::kernel::portable::dot_i8;
/// // The weight byte 0xFF is -1.
/// assert_eq!(dot_i8(&[2, 0xFF, 3], &[10, 20, -1]), 2 * 10 - 20 - 3);
/// ```
#[inline]
pub fn dot_i8(w: &[u8], x: &[i8]) -> i32 {
    let n = w.len().min(x.len());
    let (w, x) = (w.get(..n).unwrap_or(&[]), x.get(..n).unwrap_or(&[]));
    let (w_blocks, w_tail) = w.as_chunks::<LANES>();
    let (x_blocks, x_tail) = x.as_chunks::<LANES>();
    let mut lanes = [0i32; LANES];
    for (wb, xb) in w_blocks.iter().zip(x_blocks) {
        for ((lane, &w), &x) in lanes.iter_mut().zip(wb).zip(xb) {
            *lane = lane.wrapping_add(i32::from(w as i8) * i32::from(x));
        }
    }
    let tail = w_tail
        .iter()
        .zip(x_tail)
        .fold(0i32, |acc, (&w, &x)| acc.wrapping_add(i32::from(w as i8) * i32::from(x)));
    lanes.iter().fold(tail, |acc, &l| acc.wrapping_add(l))
}

/// `acc[o] += Σ_i w[o·n + i] · x[i]` for every whole row `o` of the row-major
/// `weights`, `n` wide; rows past `acc` are ignored, and so are row elements
/// past the end of a shorter `x`. Each addition wraps.
///
/// # Examples
/// ```
/// use monitor_core::kernel::portable::matvec_i8;
/// let weights = [1, 2, 0xFE, 0]; // rows [1, 2] and [-2, 0]
/// let mut acc = [100, 0];
/// matvec_i8(&weights, 2, &[3, 4], &mut acc);
/// assert_eq!(acc, [100 + 3 + 8, -6]);
/// ```
#[inline]
pub fn matvec_i8(weights: &[u8], n: usize, x: &[i8], acc: &mut [i32]) {
    if n == 0 {
        return;
    }
    let x = x.get(..n).unwrap_or(x);
    for (row, a) in weights.chunks_exact(n).zip(acc.iter_mut()) {
        *a = a.wrapping_add(dot_i8(row, x));
    }
}

/// `acc + w.lo · g.lo + w.hi · g.hi`, where each word holds two `i16`
/// halves (`lo` in bits 0..16). Each addition wraps.
///
/// # Examples
/// ```
/// use monitor_core::kernel::portable::pair_mac;
/// let pack = |lo: i16, hi: i16| u32::from(lo as u16) | (u32::from(hi as u16) << 16);
/// assert_eq!(pair_mac(10, pack(3, -4), pack(-5, 7)), 10 - 15 - 28);
/// ```
#[inline]
pub fn pair_mac(acc: i32, weights: u32, goal: u32) -> i32 {
    let half = |word: u32, hi: bool| i32::from((if hi { word >> 16 } else { word }) as u16 as i16);
    acc.wrapping_add(half(weights, false) * half(goal, false))
        .wrapping_add(half(weights, true) * half(goal, true))
}
