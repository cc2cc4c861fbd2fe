//! The int8 kernels against each other and against a naive `i64` sum.
//!
//! `kernel::matvec_i8` is whichever backend the build selected
//! (`kernel::BACKEND`); `kernel::portable::matvec_i8` is the reference. Without
//! the `simd` feature, or on a target without AVX2, the two are the same code
//! and these tests hold the portable kernel against the naive sum. To test the
//! AVX2 kernels:
//! `RUSTFLAGS="-C target-cpu=native" cargo test -p monitor-core --features simd --test kernel`.

use monitor_core::kernel::{self, Backend, portable};
use proptest::prelude::*;

/// `acc[o] + Σ_i w[o·n + i] · x[i]` in `i64`, wrapped to `i32` at the end:
/// the contract of `matvec_i8`, written independently of it.
fn naive_matvec(weights: &[u8], n: usize, x: &[i8], acc: &[i32]) -> Vec<i32> {
    let mut out = acc.to_vec();
    if n == 0 {
        return out;
    }
    let width = n.min(x.len());
    for (o, a) in out.iter_mut().enumerate() {
        let Some(row) = weights.get(o * n..(o + 1) * n) else { break };
        let sum: i64 = (0..width).map(|i| i64::from(row[i] as i8) * i64::from(x[i])).sum::<i64>();
        *a = (i64::from(*a) + sum) as i32;
    }
    out
}

fn naive_dot(w: &[u8], x: &[i8]) -> i32 {
    w.iter().zip(x).map(|(&w, &x)| i64::from(w as i8) * i64::from(x)).sum::<i64>() as i32
}

/// Asserts that the build's kernel, the portable kernel and the naive sum agree.
fn check(weights: &[u8], n: usize, x: &[i8], acc: &[i32]) -> Result<(), TestCaseError> {
    let expected = naive_matvec(weights, n, x, acc);
    let mut portable_acc = acc.to_vec();
    portable::matvec_i8(weights, n, x, &mut portable_acc);
    prop_assert_eq!(&portable_acc, &expected, "portable, n = {}", n);
    let mut built_acc = acc.to_vec();
    kernel::matvec_i8(weights, n, x, &mut built_acc);
    prop_assert_eq!(&built_acc, &expected, "{:?}, n = {}", kernel::BACKEND, n);
    Ok(())
}

/// Asserts that the two-input kernel equals two calls of the portable one,
/// for inputs and accumulators of equal lengths and of unequal ones.
fn check_pair(
    weights: &[u8],
    n: usize,
    x: [&[i8]; 2],
    acc: [&[i32]; 2],
) -> Result<(), TestCaseError> {
    let mut expected = acc.map(<[i32]>::to_vec);
    for (x, a) in x.iter().zip(&mut expected) {
        portable::matvec_i8(weights, n, x, a);
    }
    let [mut a0, mut a1] = acc.map(<[i32]>::to_vec);
    kernel::matvec2_i8(weights, n, x, [&mut a0, &mut a1]);
    prop_assert_eq!([a0, a1], expected, "{:?}, n = {}", kernel::BACKEND, n);
    Ok(())
}

/// Widths up to 300, with the unrolled ones (whole vectors, up to 4) often.
fn width() -> impl Strategy<Value = usize> {
    prop_oneof![0usize..300, (1usize..=4).prop_map(|b| 32 * b), Just(14)]
}

/// Hidden activations: the output range of ReLU and requantization.
fn unsigned_7() -> impl Strategy<Value = i8> + Clone {
    prop_oneof![0i8..=127, Just(0), Just(127)]
}

/// Any `i8`, with the extremes often.
fn signed() -> impl Strategy<Value = i8> + Clone {
    prop_oneof![any::<i8>(), Just(-128), Just(127)]
}

/// Weight bytes, with the extremes `-128` and `127` often.
fn weight() -> impl Strategy<Value = u8> {
    prop_oneof![any::<u8>(), Just(0x80), Just(0x7F)]
}

/// `rows × n` weights (plus a few stray bytes of a partial row), `x` of
/// length `n` (or off by a little), and initial accumulators, some more or
/// fewer than the rows.
fn case(
    x_values: impl Strategy<Value = i8> + Clone,
) -> impl Strategy<Value = (Vec<u8>, usize, Vec<i8>, Vec<i32>)> {
    (width(), 0usize..20, 0usize..3, prop_oneof![4 => Just(0isize), 1 => -3isize..3]).prop_flat_map(
        move |(n, rows, stray, x_skew)| {
            let x_len = n.saturating_add_signed(x_skew);
            let acc_len = prop_oneof![4 => Just(rows), 1 => 0..rows + 4];
            (
                prop::collection::vec(weight(), rows * n + stray.min(n.saturating_sub(1))),
                Just(n),
                prop::collection::vec(x_values.clone(), x_len),
                acc_len.prop_flat_map(|len| prop::collection::vec(any::<i32>(), len)),
            )
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

    #[test]
    fn matvec_on_hidden_activations_matches((weights, n, x, acc) in case(unsigned_7())) {
        check(&weights, n, &x, &acc)?;
    }

    #[test]
    fn matvec_on_signed_inputs_matches((weights, n, x, acc) in case(signed())) {
        check(&weights, n, &x, &acc)?;
    }

    #[test]
    fn matvec2_equals_two_matvecs(
        (weights, n, x, acc) in case(unsigned_7()),
        other in prop::collection::vec(signed(), 0..300),
        other_acc in prop::collection::vec(any::<i32>(), 0..24),
    ) {
        let same_x: Vec<i8> = x.iter().rev().copied().collect();
        check_pair(&weights, n, [&x, &same_x], [&acc, &acc])?;
        check_pair(&weights, n, [&x, &other], [&acc, &other_acc])?;
    }

    #[test]
    fn dot_matches_the_naive_sum(
        w in prop::collection::vec(weight(), 0..300),
        x in prop::collection::vec(signed(), 0..300),
    ) {
        prop_assert_eq!(kernel::dot_i8(&w, &x), naive_dot(&w, &x));
        prop_assert_eq!(portable::dot_i8(&w, &x), naive_dot(&w, &x));
    }
}

/// The extreme products at full width, where `i16` saturation or `i32`
/// overflow in an intermediate step would show: every weight -128 or 127
/// against every activation at the ends of its range, at the widths of the
/// unrolled kernels, a ragged width and the largest fan-in validation allows.
#[test]
fn extremes_at_full_width() {
    let widths = [32, 64, 96, 128, 160, 77, monitor_core::qmlp::MAX_FAN_IN];
    for n in widths {
        for (w, xv) in [(0x80u8, 127i8), (0x80, -128), (0x7F, -128), (0x7F, 127), (0x80, 0)] {
            let rows = if n > 1000 { 3 } else { 11 };
            let weights = vec![w; rows * n];
            let x = vec![xv; n];
            let acc: Vec<i32> = (0..rows as i32).map(|i| i * 1_000_003 - 5).collect();
            check(&weights, n, &x, &acc).unwrap();
        }
    }
}

/// Alternating extremes, so adjacent pairs of one `vpmaddubsw` both carry the
/// largest products.
#[test]
fn alternating_extremes() {
    for n in [32, 64, 128, 200] {
        let weights: Vec<u8> = (0..9 * n).map(|i| if i % 3 == 0 { 0x7F } else { 0x80 }).collect();
        for x in [
            (0..n).map(|i| if i % 2 == 0 { 127 } else { 0 }).collect::<Vec<i8>>(),
            (0..n).map(|i| if i % 2 == 0 { -128 } else { 127 }).collect(),
        ] {
            check(&weights, n, &x, &[7; 9]).unwrap();
        }
    }
}

/// The backend is the one the features and target ask for.
#[test]
fn backend_follows_the_build() {
    let simd = cfg!(all(feature = "simd", target_arch = "x86_64", target_feature = "avx2"));
    assert_eq!(kernel::BACKEND != Backend::Portable, simd, "{:?}", kernel::BACKEND);
    println!("kernel backend: {:?}", kernel::BACKEND);
}
