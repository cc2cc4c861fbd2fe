//! Every gradient of `Mlp::backward` (weights, biases, inputs) against central
//! finite differences of an independent `f64` forward pass.
//!
//! The loss is `L = Σ G ⊙ Y` for a random `G`, so `dL/dY = G` is exactly the
//! `grad_output` handed to `backward`.
//!
//! Tolerance: a gradient entry must match within `1e-4 · (1 + |fd|)`. The
//! finite differences run in `f64` with step `1e-6` (truncation ~1e-12,
//! cancellation ~1e-10), so the error is the `f32` backward's own: sums of
//! at most 6 products of O(1) values, ~1e-6 relative. A missing or wrong
//! term moves an entry by O(1e-2) or more.
//!
//! ReLU kinks: a probe of `1e-6` on a parameter moves a pre-activation by at
//! most `1e-6 · max|x|·…`, under `1e-4` here. Inputs are redrawn until
//! every pre-activation feeding a ReLU is at least `1e-3` away from 0, so no
//! probe crosses a kink.

use host_trainer::nn::{Activation, Grads, Matrix, Mlp, Tape};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod support;
use support::{assert_grads_close, central_differences};

const KINK_MARGIN: f64 = 1e-3;

/// The network's parameters in `f64`, flattened like `Grads`: layer by
/// layer, weights then biases.
fn flat_params(mlp: &Mlp) -> Vec<f64> {
    mlp.layers.iter().flat_map(|l| l.weight.iter().chain(&l.bias)).map(|&v| f64::from(v)).collect()
}

fn flat_grads(grads: &Grads) -> Vec<f64> {
    grads
        .layers()
        .iter()
        .flat_map(|l| l.weight.iter().chain(&l.bias))
        .map(|&v| f64::from(v))
        .collect()
}

fn act64(a: Activation, z: f64) -> f64 {
    match a {
        Activation::Identity => z,
        Activation::Relu => z.max(0.0),
        Activation::Tanh => z.tanh(),
    }
}

/// The `f64` forward pass of `mlp`'s architecture with parameters `theta` on
/// the `rows` samples of `x`; returns the outputs and the smallest |z| that
/// feeds a ReLU.
fn forward64(mlp: &Mlp, theta: &[f64], x: &[f64], rows: usize) -> (Vec<f64>, f64) {
    let (mut cur, mut offset, mut margin) = (x.to_vec(), 0, f64::INFINITY);
    for (l, layer) in mlp.layers.iter().enumerate() {
        let (n_in, n_out) = (layer.inputs, layer.outputs);
        let w = &theta[offset..offset + n_in * n_out];
        let b = &theta[offset + n_in * n_out..offset + n_in * n_out + n_out];
        offset += n_in * n_out + n_out;
        let act = if l + 1 == mlp.layers.len() { mlp.output } else { mlp.hidden };
        let mut next = vec![0.0; rows * n_out];
        for s in 0..rows {
            for o in 0..n_out {
                let z: f64 =
                    b[o] + (0..n_in).map(|i| w[o * n_in + i] * cur[s * n_in + i]).sum::<f64>();
                if act == Activation::Relu {
                    margin = margin.min(z.abs());
                }
                next[s * n_out + o] = act64(act, z);
            }
        }
        cur = next;
    }
    (cur, margin)
}

fn loss64(mlp: &Mlp, theta: &[f64], x: &[f64], rows: usize, g: &[f64]) -> f64 {
    forward64(mlp, theta, x, rows).0.iter().zip(g).map(|(y, g)| y * g).sum()
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, bound: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
}

/// Inputs whose ReLU pre-activations all clear [`KINK_MARGIN`].
fn inputs_clear_of_kinks(mlp: &Mlp, rows: usize, rng: &mut ChaCha8Rng) -> Matrix {
    let theta = flat_params(mlp);
    for _ in 0..1000 {
        let x = Matrix::from_rows(rows, mlp.inputs(), uniform(rng, rows * mlp.inputs(), 2.0));
        let x64: Vec<f64> = x.data.iter().map(|&v| f64::from(v)).collect();
        if forward64(mlp, &theta, &x64, rows).1 >= KINK_MARGIN {
            return x;
        }
    }
    panic!("no input batch clears the ReLU kinks by {KINK_MARGIN}");
}

fn check_network(sizes: &[usize], hidden: Activation, output: Activation, rows: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mlp = Mlp::new(sizes, hidden, output, &mut rng);
    let x = inputs_clear_of_kinks(&mlp, rows, &mut rng);
    let g = Matrix::from_rows(rows, mlp.outputs(), uniform(&mut rng, rows * mlp.outputs(), 1.0));
    let (theta, g64) =
        (flat_params(&mlp), g.data.iter().map(|&v| f64::from(v)).collect::<Vec<_>>());
    let x64: Vec<f64> = x.data.iter().map(|&v| f64::from(v)).collect();

    let mut tape = Tape::default();
    let y = mlp.forward_train(&x, &mut tape).clone();
    let y64 = forward64(&mlp, &theta, &x64, rows).0;
    let y_got: Vec<f64> = y.data.iter().map(|&v| f64::from(v)).collect();
    assert_grads_close("forward output", &y_got, &y64);

    let mut grads = Grads::zeros_like(&mlp);
    let mut gx = Matrix::zeros(0, 0);
    mlp.backward(&tape, &g, &mut grads, Some(&mut gx));
    assert_eq!((gx.rows, gx.cols), (rows, mlp.inputs()));

    let fd_params = central_differences(&theta, |t| loss64(&mlp, t, &x64, rows, &g64));
    assert_grads_close("parameter gradient", &flat_grads(&grads), &fd_params);
    let fd_inputs = central_differences(&x64, |xs| loss64(&mlp, &theta, xs, rows, &g64));
    let gx64: Vec<f64> = gx.data.iter().map(|&v| f64::from(v)).collect();
    assert_grads_close("input gradient", &gx64, &fd_inputs);
}

#[test]
fn identity_network_gradients() {
    check_network(&[3, 5, 2], Activation::Identity, Activation::Identity, 3, 1);
}

#[test]
fn relu_hidden_gradients() {
    check_network(&[3, 5, 2], Activation::Relu, Activation::Identity, 4, 2);
}

#[test]
fn tanh_hidden_and_output_gradients() {
    check_network(&[3, 5, 2], Activation::Tanh, Activation::Tanh, 4, 3);
}

#[test]
fn relu_output_gradients() {
    check_network(&[2, 4, 3], Activation::Tanh, Activation::Relu, 5, 4);
}

#[test]
fn mixed_two_hidden_layer_gradients() {
    check_network(&[4, 6, 5, 2], Activation::Relu, Activation::Tanh, 5, 5);
    check_network(&[4, 6, 5, 3], Activation::Tanh, Activation::Identity, 6, 6);
}

#[test]
fn single_layer_gradients() {
    check_network(&[3, 2], Activation::Relu, Activation::Tanh, 3, 7);
}

/// Backward adds: two passes give twice the gradient, and the input gradient
/// is overwritten, not added.
#[test]
fn backward_accumulates_parameter_gradients_and_overwrites_input_gradients() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mlp = Mlp::new(&[3, 8, 8, 2], Activation::Tanh, Activation::Identity, &mut rng);
    let x = Matrix::from_rows(4, 3, uniform(&mut rng, 12, 1.0));
    let g = Matrix::from_rows(4, 2, uniform(&mut rng, 8, 1.0));
    let (mut tape, mut once, mut twice) =
        (Tape::default(), Grads::zeros_like(&mlp), Grads::zeros_like(&mlp));
    let (mut gx1, mut gx2) = (Matrix::zeros(0, 0), Matrix::zeros(0, 0));
    mlp.forward_train(&x, &mut tape);
    mlp.backward(&tape, &g, &mut once, Some(&mut gx1));
    mlp.backward(&tape, &g, &mut twice, None);
    mlp.backward(&tape, &g, &mut twice, Some(&mut gx2));
    for (a, b) in flat_grads(&once).iter().zip(flat_grads(&twice)) {
        assert!((2.0 * a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{a} doubled is not {b}");
    }
    assert_eq!(gx1, gx2, "input gradient must not accumulate");
    assert!(flat_grads(&once).iter().any(|&v| v != 0.0), "gradient is identically zero");
}

/// A tape reused across batch sizes gives the same result as a fresh one.
#[test]
fn tape_and_grads_reuse_across_batch_sizes() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mlp = Mlp::new(&[3, 8, 2], Activation::Relu, Activation::Tanh, &mut rng);
    let (mut tape, mut grads) = (Tape::default(), Grads::zeros_like(&mlp));
    for rows in [5, 2, 7] {
        let x = Matrix::from_rows(rows, 3, uniform(&mut rng, rows * 3, 1.0));
        let g = Matrix::from_rows(rows, 2, uniform(&mut rng, rows * 2, 1.0));
        let (mut fresh_tape, mut fresh) = (Tape::default(), Grads::zeros_like(&mlp));
        let y_fresh = mlp.forward_train(&x, &mut fresh_tape).clone();
        mlp.backward(&fresh_tape, &g, &mut fresh, None);
        grads.zero();
        let y = mlp.forward_train(&x, &mut tape);
        assert_eq!(*y, y_fresh);
        assert_eq!(*y, mlp.forward(&x), "inference and training forward differ");
        mlp.backward(&tape, &g, &mut grads, None);
        assert_eq!(grads, fresh);
    }
}

#[test]
#[should_panic(expected = "grad_output shape")]
fn backward_rejects_a_wrong_grad_output() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let mlp = Mlp::new(&[3, 4, 2], Activation::Relu, Activation::Identity, &mut rng);
    let mut tape = Tape::default();
    mlp.forward_train(&Matrix::zeros(4, 3), &mut tape);
    mlp.backward(&tape, &Matrix::zeros(4, 1), &mut Grads::zeros_like(&mlp), None);
}
