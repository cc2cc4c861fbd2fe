//! The batch matrix and the one call into `gemm`.
#![allow(unsafe_code)]

use gemm::Parallelism;
use serde::{Deserialize, Serialize};

/// Row-major batch matrix: `rows` samples × `cols` features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Matrix {
    /// Number of samples.
    pub rows: usize,
    /// Features per sample.
    pub cols: usize,
    /// `rows · cols` values, sample after sample.
    pub data: Vec<f32>,
}

impl Matrix {
    /// A `rows × cols` matrix of zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    /// Wraps row-major `data`.
    ///
    /// # Panics
    /// If `data.len() != rows · cols`.
    pub fn from_rows(rows: usize, cols: usize, data: Vec<f32>) -> Self {
        assert_eq!(
            data.len(),
            rows * cols,
            "Matrix::from_rows: {rows} × {cols} needs {} values, got {}",
            rows * cols,
            data.len()
        );
        Self { rows, cols, data }
    }

    /// Sample `r`.
    ///
    /// # Panics
    /// If `r >= rows`.
    pub fn row(&self, r: usize) -> &[f32] {
        assert!(r < self.rows, "row {r} of a matrix with {} rows", self.rows);
        &self.data[r * self.cols..(r + 1) * self.cols]
    }

    /// Sample `r`, mutably.
    ///
    /// # Panics
    /// If `r >= rows`.
    pub fn row_mut(&mut self, r: usize) -> &mut [f32] {
        assert!(r < self.rows, "row {r} of a matrix with {} rows", self.rows);
        &mut self.data[r * self.cols..(r + 1) * self.cols]
    }

    /// Gives the matrix a new shape, keeping its allocation. The values are
    /// stale: callers overwrite all of them. This is what lets the training
    /// buffers stop allocating once the batch size repeats.
    pub(crate) fn set_shape(&mut self, rows: usize, cols: usize) {
        self.rows = rows;
        self.cols = cols;
        self.data.resize(rows * cols, 0.0);
    }

    /// This matrix as a product operand.
    pub(crate) fn view(&self) -> Operand<'_> {
        Operand::new(&self.data, self.rows, self.cols)
    }
}

/// A read-only strided matrix for [`matmul`]. Its constructors guarantee
/// that every index `r · row_stride + c · col_stride` with `r < rows` and
/// `c < cols` lies inside `data`; the `unsafe` call relies on nothing else.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Operand<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Operand<'a> {
    /// Row-major `rows × cols` over exactly `rows · cols` values.
    ///
    /// # Panics
    /// If `data.len() != rows · cols`.
    pub(crate) fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert_eq!(data.len(), rows * cols, "operand {rows} × {cols} over {} values", data.len());
        Self { data, rows, cols, row_stride: cols, col_stride: 1 }
    }

    /// The transpose, by swapping strides (no copy).
    pub(crate) fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }
}

/// `dst (a.rows × b.cols, row-major) = a · b`, or `dst += a · b` when
/// `accumulate`, single-threaded so that results repeat bit for bit.
///
/// # Panics
/// If `a.cols != b.rows` or `dst.len() != a.rows · b.cols`.
pub(crate) fn matmul(dst: &mut [f32], a: Operand<'_>, b: Operand<'_>, accumulate: bool) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "matmul: inner dimensions {k} and {}", b.rows);
    assert_eq!(dst.len(), m * n, "matmul: destination of {} values for {m} × {n}", dst.len());
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(0.0);
        }
        return;
    }
    let stride = |s: usize| isize::try_from(s).expect("matrix stride fits in isize");
    // SAFETY: `dst` holds exactly `m · n` values, addressed with row stride
    // `n` and column stride 1; `Operand`'s constructors keep every index of
    // `a` (m × k) and `b` (k × n) inside its slice. `dst` is a unique borrow,
    // so it aliases neither operand. All strides are non-negative and fit in
    // `isize` (checked above).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            stride(n),
            accumulate,
            a.data.as_ptr(),
            stride(a.col_stride),
            stride(a.row_stride),
            b.data.as_ptr(),
            stride(b.col_stride),
            stride(b.row_stride),
            1.0,
            1.0,
            false,
            false,
            false,
            Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The naive triple loop the products are held to.
    fn naive(a: &Matrix, b: &Matrix) -> Vec<f32> {
        let mut out = vec![0.0; a.rows * b.cols];
        for i in 0..a.rows {
            for j in 0..b.cols {
                out[i * b.cols + j] = (0..a.cols).map(|p| a.row(i)[p] * b.row(p)[j]).sum();
            }
        }
        out
    }

    fn ramp(rows: usize, cols: usize, k: f32) -> Matrix {
        let data = (0..rows * cols).map(|i| ((i as f32) * k).sin()).collect();
        Matrix::from_rows(rows, cols, data)
    }

    fn transpose(m: &Matrix) -> Matrix {
        let mut t = Matrix::zeros(m.cols, m.rows);
        for r in 0..m.rows {
            for c in 0..m.cols {
                t.data[c * m.rows + r] = m.data[r * m.cols + c];
            }
        }
        t
    }

    fn assert_close(got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            // 17-term f32 dot products of values in [-1, 1]: 1e-5 absolute is
            // two orders of magnitude above their rounding error.
            assert!((g - w).abs() < 1e-5, "{g} vs {w}");
        }
    }

    #[test]
    fn plain_transposed_and_accumulated_products_match_the_triple_loop() {
        let (a, b) = (ramp(5, 17, 0.37), ramp(17, 3, 0.91));
        let mut dst = vec![f32::NAN; 15];
        matmul(&mut dst, a.view(), b.view(), false);
        assert_close(&dst, &naive(&a, &b));

        let (at, bt) = (transpose(&a), transpose(&b));
        matmul(&mut dst, at.view().t(), bt.view().t(), false);
        assert_close(&dst, &naive(&a, &b));

        matmul(&mut dst, a.view(), b.view(), true);
        let twice: Vec<f32> = naive(&a, &b).iter().map(|v| 2.0 * v).collect();
        assert_close(&dst, &twice);
    }

    #[test]
    fn empty_inner_dimension_gives_zeros_or_leaves_the_sum() {
        let (a, b) = (Matrix::zeros(2, 0), Matrix::zeros(0, 3));
        let mut dst = vec![7.0; 6];
        matmul(&mut dst, a.view(), b.view(), true);
        assert_eq!(dst, vec![7.0; 6]);
        matmul(&mut dst, a.view(), b.view(), false);
        assert_eq!(dst, vec![0.0; 6]);
    }

    #[test]
    #[should_panic(expected = "needs 6 values, got 5")]
    fn from_rows_rejects_a_wrong_length() {
        let _ = Matrix::from_rows(2, 3, vec![0.0; 5]);
    }
}
