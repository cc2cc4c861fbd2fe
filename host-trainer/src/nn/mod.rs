//! Small MLPs with hand-written backpropagation and Adam, on `gemm`.
//!
//! # Why hand-written
//! The trainer's networks are small (`[2,32,32,*]` up to `[26,128,128,*]`) and
//! its batches are 100 to 2048 samples, so a training step is dominated by
//! per-operation overhead, not by arithmetic. Measured on one core, one
//! update of four networks (forward, backward and Adam) ran about 570 times
//! a second with this design on `gemm`, 320 with burn and 110 with PyTorch.
//! No library offers a tiny-MLP training loop at this overhead, so this
//! module keeps one: dense layers, ReLU/tanh/identity, a tape of activations,
//! gradients and Adam, and nothing else.
//!
//! # Conventions
//! - A batch is a row-major [`Matrix`], one sample per row. Every matrix
//!   product (forward `X·Wᵀ`, backward `dY·W` and `dYᵀ·X`) goes through
//!   `gemm`; biases and activations are plain loops.
//! - [`Mlp::forward_train`] and [`Mlp::backward`] reuse the buffers in
//!   [`Tape`] and [`Grads`]: once a batch size has been seen they allocate
//!   nothing of their own (`gemm` 0.18 still allocates its small packing
//!   buffers inside each product; it takes no caller buffer). [`Mlp::backward`] adds into [`Grads`], so two passes (twin
//!   critics, or a loss on two batches) sum; call [`Grads::zero`] between
//!   updates.
//! - Reproducibility: `gemm` runs single-threaded and picks its kernel by
//!   the CPU's features, so the same seed on the same machine gives the same
//!   bits; another CPU generation may round differently.
//!
//! # Examples
//! ```
//! use host_trainer::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let mut net = Mlp::new(&[1, 16, 1], Activation::Tanh, Activation::Identity, &mut rng);
//! let mut adam = Adam::new(&net, 1e-2);
//! let (mut tape, mut grads) = (Tape::default(), Grads::zeros_like(&net));
//! let x = Matrix::from_rows(4, 1, vec![-1.0, -0.3, 0.3, 1.0]);
//! let y = Matrix::from_rows(4, 1, vec![1.0, 0.09, 0.09, 1.0]);
//! let mut dy = Matrix::zeros(0, 0);
//! let first = mse_grad(net.forward_train(&x, &mut tape), &y, &mut dy);
//! for _ in 0..200 {
//!     grads.zero();
//!     mse_grad(net.forward_train(&x, &mut tape), &y, &mut dy);
//!     net.backward(&tape, &dy, &mut grads, None);
//!     adam.step(&mut net, &grads);
//! }
//! assert!(mse_grad(&net.forward(&x), &y, &mut dy) < first);
//! ```

mod adam;
mod grads;
mod matrix;
mod mlp;

pub use adam::Adam;
pub use grads::Grads;
pub use matrix::Matrix;
pub use mlp::{Activation, Dense, Mlp, ShapeError, Tape};

/// Mean squared error over all `rows · cols` entries; writes its gradient
/// with respect to `pred` into `grad` (reshaped like `pred`) and returns the
/// loss, summed in `f64`.
///
/// # Panics
/// If `pred` and `target` differ in shape.
pub fn mse_grad(pred: &Matrix, target: &Matrix, grad: &mut Matrix) -> f32 {
    assert_eq!(
        (pred.rows, pred.cols),
        (target.rows, target.cols),
        "mse_grad: prediction and target shapes differ"
    );
    grad.set_shape(pred.rows, pred.cols);
    let n = pred.data.len().max(1) as f32;
    let mut sum = 0.0f64;
    for ((g, &p), &t) in grad.data.iter_mut().zip(&pred.data).zip(&target.data) {
        let e = p - t;
        sum += f64::from(e) * f64::from(e);
        *g = 2.0 * e / n;
    }
    (sum / f64::from(n)) as f32
}
