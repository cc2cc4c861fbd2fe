//! Finite differences for the gradient tests: central differences in `f64` and the tolerance
//! an analytic gradient must meet against them.

/// Step of the central differences.
pub const STEP: f64 = 1e-6;

/// Central differences of `f` along every coordinate of `at`.
pub fn central_differences(at: &[f64], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    (0..at.len())
        .map(|i| {
            let (mut plus, mut minus) = (at.to_vec(), at.to_vec());
            plus[i] += STEP;
            minus[i] -= STEP;
            (f(&plus) - f(&minus)) / (2.0 * STEP)
        })
        .collect()
}

/// Every entry of `got` within `1e-4 · (1 + |fd|)` of the finite differences `fd`.
pub fn assert_grads_close(what: &str, got: &[f64], fd: &[f64]) {
    assert_eq!(got.len(), fd.len(), "{what}: lengths");
    for (i, (g, f)) in got.iter().zip(fd).enumerate() {
        assert!(
            (g - f).abs() <= 1e-4 * (1.0 + f.abs()),
            "{what}[{i}]: analytic {g}, finite differences {f}"
        );
    }
}
