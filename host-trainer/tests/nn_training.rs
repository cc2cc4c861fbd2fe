//! Adam, clipping, Polyak averaging, serde, validation, reproducibility and a
//! small fit.

use host_trainer::nn::{Activation, Adam, Dense, Grads, Matrix, Mlp, ShapeError, Tape, mse_grad};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn flat(mlp: &Mlp) -> Vec<f32> {
    mlp.layers.iter().flat_map(|l| l.weight.iter().chain(&l.bias)).copied().collect()
}

fn assert_near(got: &[f32], want: &[f32], tol: f32) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= tol, "{g} vs {w} (tolerance {tol})");
    }
}

/// `y = 0.5 x0 − 0.5 x1 + 0.1`.
fn affine_net() -> Mlp {
    let layer = Dense { inputs: 2, outputs: 1, weight: vec![0.5, -0.5], bias: vec![0.1] };
    Mlp { layers: vec![layer], hidden: Activation::Identity, output: Activation::Identity }
}

/// Gradients of `dL/dy = gy` at `x = (1, 2)`: `dW = gy · (1, 2)`, `db = gy`.
fn grads_for(mlp: &Mlp, gy: f32) -> Grads {
    let mut tape = Tape::default();
    let mut grads = Grads::zeros_like(mlp);
    mlp.forward_train(&Matrix::from_rows(1, 2, vec![1.0, 2.0]), &mut tape);
    mlp.backward(&tape, &Matrix::from_rows(1, 1, vec![gy]), &mut grads, None);
    grads
}

/// Two steps worked by hand, lr 0.1, betas (0.9, 0.999):
/// - step 1, g = 3·(1, 2, 1): m̂ = g and v̂ = g², so each parameter moves by
///   −0.1·sign(g) (to within 3e-9 from eps): W = (0.4, −0.6), b = 0.0;
/// - step 2, g = −1·(1, 2, 1): for the first weight m = 0.9·0.3 − 0.1 = 0.17,
///   v = 0.999·0.009 + 0.001 = 0.009991, m̂ = 0.17/0.19, v̂ = 0.009991/0.001999,
///   so it moves by −0.1·0.894737/2.235620 = −0.0400219 (the first moment is
///   still positive); the other two have gradients in the same ratio and move
///   by the same amount.
#[test]
fn adam_matches_two_hand_computed_steps() {
    let mut net = affine_net();
    let mut adam = Adam::new(&net, 0.1);
    let g1 = grads_for(&net, 3.0);
    adam.step(&mut net, &g1);
    assert_near(&flat(&net), &[0.4, -0.6, 0.0], 1e-6);
    let g2 = grads_for(&net, -1.0);
    adam.step(&mut net, &g2);
    assert_near(&flat(&net), &[0.359_978_1, -0.640_021_9, -0.040_021_9], 1e-6);
    assert_eq!(adam.steps(), 2);
}

/// Clipping at `c` equals stepping along the gradient scaled by
/// `c / (‖g‖ + 1e-6)` when that is below 1, and leaves small gradients alone.
#[test]
fn clipping_rescales_large_gradients_only() {
    let (mut clipped, mut scaled) = (affine_net(), affine_net());
    let mut adam_clip = Adam::new(&clipped, 0.1).with_clip(1.0);
    let mut adam_plain = Adam::new(&scaled, 0.1);
    for gy in [30.0, -0.1, 5.0] {
        let g = grads_for(&clipped, gy);
        let mut manual = g.clone();
        let norm = g.global_norm();
        let want_norm = gy.abs() * 6.0f32.sqrt();
        assert!(
            (norm - want_norm).abs() <= 1e-6 * want_norm,
            "global norm {norm}, want {want_norm}"
        );
        manual.scale((1.0 / (norm + 1e-6)).min(1.0));
        adam_clip.step(&mut clipped, &g);
        adam_plain.step(&mut scaled, &manual);
        assert_near(&flat(&clipped), &flat(&scaled), 1e-7);
    }
    assert!(flat(&clipped) != flat(&affine_net()));
}

#[test]
fn polyak_interpolates_every_parameter() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let source = Mlp::new(&[3, 4, 2], Activation::Relu, Activation::Tanh, &mut rng);
    let start = Mlp::new(&[3, 4, 2], Activation::Relu, Activation::Tanh, &mut rng);
    let mut target = start.clone();
    target.polyak_from(&source, 0.25);
    let want: Vec<f32> =
        flat(&start).iter().zip(flat(&source)).map(|(t, s)| 0.75 * t + 0.25 * s).collect();
    assert_near(&flat(&target), &want, 1e-7);
    target.polyak_from(&source, 1.0);
    assert_eq!(target, source);
    let before = target.clone();
    target.polyak_from(&start, 0.0);
    assert_eq!(target, before);
}

#[test]
fn serde_round_trips_the_network_and_the_optimiser_state() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut net = Mlp::new(&[3, 8, 2], Activation::Tanh, Activation::Identity, &mut rng);
    let back: Mlp = serde_json::from_str(&serde_json::to_string(&net).unwrap()).unwrap();
    assert_eq!(back, net);

    let mut adam = Adam::new(&net, 1e-2).with_clip(0.5);
    let x = Matrix::from_rows(2, 3, vec![0.1, -0.4, 0.9, 0.3, 0.2, -0.7]);
    let step = |net: &mut Mlp, adam: &mut Adam| {
        let (mut tape, mut grads) = (Tape::default(), Grads::zeros_like(net));
        let y = net.forward_train(&x, &mut tape).clone();
        net.backward(&tape, &y, &mut grads, None);
        adam.step(net, &grads);
    };
    for _ in 0..3 {
        step(&mut net, &mut adam);
    }
    let mut restored: Adam = serde_json::from_str(&serde_json::to_string(&adam).unwrap()).unwrap();
    assert_eq!(restored.steps(), 3);
    let mut twin = net.clone();
    step(&mut net, &mut adam);
    step(&mut twin, &mut restored);
    assert_eq!(twin, net, "a restored optimiser must continue exactly");
}

#[test]
fn validate_reports_inconsistent_files() {
    let mut net = affine_net();
    assert_eq!(net.validate(), Ok(()));
    net.layers[0].weight.pop();
    assert_eq!(net.validate(), Err(ShapeError::Weight { layer: 0, expected: 2, got: 1 }));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut deep = Mlp::new(&[3, 4, 2], Activation::Relu, Activation::Relu, &mut rng);
    deep.layers[1] = Dense::zeros(5, 2);
    assert_eq!(deep.validate(), Err(ShapeError::Chain { layer: 1, expected: 4, got: 5 }));
    deep.layers.clear();
    assert_eq!(deep.validate(), Err(ShapeError::NoLayer));
}

#[test]
fn init_follows_pytorch_bounds_and_shapes() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let net = Mlp::new(&[16, 64, 1], Activation::Relu, Activation::Identity, &mut rng);
    assert_eq!(
        (net.inputs(), net.outputs(), net.parameter_count()),
        (16, 1, 16 * 64 + 64 + 64 + 1)
    );
    assert_eq!(net.validate(), Ok(()));
    for (layer, fan_in) in net.layers.iter().zip([16.0f32, 64.0]) {
        let bound = 1.0 / fan_in.sqrt();
        let all: Vec<f32> = layer.weight.iter().chain(&layer.bias).copied().collect();
        assert!(all.iter().all(|v| v.abs() <= bound));
        // Uniform on ±bound: the largest of ≥65 draws is almost surely above bound/2.
        assert!(all.iter().any(|v| v.abs() > 0.5 * bound));
    }
}

/// Fits sin(πx) on [-1, 1] with the critics' architecture; returns the net
/// and the first and last losses.
fn fit_sine(seed: u64, steps: usize) -> (Mlp, f32, f32) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut net = Mlp::new(&[1, 32, 32, 1], Activation::Relu, Activation::Identity, &mut rng);
    let mut adam = Adam::new(&net, 3e-3);
    let xs: Vec<f32> = (0..64).map(|i| -1.0 + 2.0 * i as f32 / 63.0).collect();
    let ys = xs.iter().map(|x| (std::f32::consts::PI * x).sin()).collect();
    let (x, y) = (Matrix::from_rows(64, 1, xs), Matrix::from_rows(64, 1, ys));
    let (mut tape, mut grads, mut dy) =
        (Tape::default(), Grads::zeros_like(&net), Matrix::zeros(0, 0));
    let first = mse_grad(&net.forward(&x), &y, &mut dy);
    for _ in 0..steps {
        grads.zero();
        mse_grad(net.forward_train(&x, &mut tape), &y, &mut dy);
        net.backward(&tape, &dy, &mut grads, None);
        adam.step(&mut net, &grads);
    }
    let last = mse_grad(&net.forward(&x), &y, &mut dy);
    (net, first, last)
}

#[test]
fn a_relu_net_fits_a_sine() {
    let (_, first, last) = fit_sine(5, 1500);
    assert!(first > 0.1, "initial loss {first} already small");
    assert!(last < 2e-3, "loss fell only from {first} to {last}");
}

#[test]
fn training_repeats_bit_for_bit() {
    let (a, _, _) = fit_sine(6, 50);
    let (b, _, _) = fit_sine(6, 50);
    let (c, _, _) = fit_sine(7, 50);
    let bits = |m: &Mlp| flat(m).iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn mse_grad_is_the_mean_and_its_derivative() {
    let pred = Matrix::from_rows(2, 2, vec![1.0, 2.0, 3.0, 4.0]);
    let target = Matrix::from_rows(2, 2, vec![1.0, 0.0, 3.0, 5.0]);
    let mut grad = Matrix::zeros(0, 0);
    let loss = mse_grad(&pred, &target, &mut grad);
    assert!((loss - 1.25).abs() < 1e-7, "(0 + 4 + 0 + 1) / 4 = 1.25, got {loss}");
    assert_near(&grad.data, &[0.0, 1.0, 0.0, -0.5], 1e-7);
    assert_eq!((grad.rows, grad.cols), (2, 2));
}
