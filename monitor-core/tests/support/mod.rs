//! Model fixtures for tests and benches, built on model-bundle's owned arrays.
#![allow(dead_code)]

mod geometry;
pub mod invariants;

// Not every includer uses both.
#[allow(unused_imports)]
pub use geometry::{point_geometry, sweeping_geometry};
pub use model_bundle::ModelArrays;
use model_bundle::{LayerArrays, NetArrays};
use monitor_core::Geometry;
use rand::{Rng, SeedableRng, rngs::StdRng};

pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn layer(
    shape: (usize, usize),
    w: &[i8],
    b: &[i32],
    s_w: &[f32],
    s_in: f32,
    s_out: Option<f32>,
) -> LayerArrays {
    LayerArrays::new(shape, w, b, s_w, s_in, s_out).expect("representable multiplier")
}

/// A random ReLU MLP of the given widths whose activations stay mostly in range.
pub fn random_net(widths: &[usize], rng: &mut StdRng) -> NetArrays {
    let mut input_scale = 1.0f32;
    let mut layers = Vec::new();
    for (i, pair) in widths.windows(2).enumerate() {
        let (n, m) = (pair[0], pair[1]);
        let weights: Vec<i8> = (0..n * m).map(|_| rng.random_range(-127..=127)).collect();
        let bias: Vec<i32> = (0..m).map(|_| rng.random_range(-2000..=2000)).collect();
        let weight_scale: Vec<f32> = (0..m).map(|_| rng.random_range(0.5..1.5) / 127.0).collect();
        let last = i + 2 == widths.len();
        // A typical |acc| is ~ 40·73·√n; map it to ~40 output steps.
        let typical = 40.0 * 73.0 * (n as f32).sqrt();
        let output_scale = (!last).then(|| input_scale * weight_scale[0] * typical / 40.0);
        layers.push(layer((n, m), &weights, &bias, &weight_scale, input_scale, output_scale));
        if let Some(s) = output_scale {
            input_scale = s;
        }
    }
    NetArrays(layers)
}

/// Constructors of test models.
pub trait Fixtures: Sized {
    /// The point robot's shapes: 14-D observation, V 14→64→64→1, policy
    /// 14→64→64→2, with random weights and a table spanning small V values.
    fn random_point(seed: u64) -> Self;
    /// An exact Lyapunov pair for a single integrator: V(g) = |g.x| + |g.y|
    /// and a = tanh(10·g), with radius(C) = C (the L1 ball's farthest point).
    fn l1_integrator(step: f32, keys: &[f32], geometry: Geometry) -> Self;
}

impl Fixtures for ModelArrays {
    fn random_point(seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let lyapunov = random_net(&[14, 64, 64, 1], &mut rng);
        let policy = random_net(&[14, 64, 64, 2], &mut rng);
        let mut inv_step = vec![100.0f32; 2]; // goal vector: 1 cm steps, ±1.27 m
        inv_step.extend(std::iter::repeat_n(10.0f32, 12));
        let keys: Vec<f32> = (0..64).map(|i| -20.0 + i as f32 * 0.7).collect();
        let radii: Vec<f32> = (0..64).map(|i| 0.05 + i as f32 * 0.01).collect();
        let mut arrays = Self {
            lyapunov,
            policy,
            inv_step: Vec::new(),
            keys: Vec::new(),
            radii: Vec::new(),
            geometry: point_geometry(),
            v_error_bound: 0.05,
            lyapunov_form: Default::default(),
        };
        arrays.set_inv_step(&inv_step);
        arrays.set_table(&keys, &radii);
        arrays
    }

    fn l1_integrator(step: f32, keys: &[f32], geometry: Geometry) -> Self {
        let hidden = layer((2, 4), &[1, 0, -1, 0, 0, 1, 0, -1], &[0; 4], &[1.0], 1.0, Some(1.0));
        let out = layer((4, 1), &[1, 1, 1, 1], &[0], &[step], 1.0, None);
        let policy = layer((2, 2), &[1, 0, 0, 1], &[0, 0], &[step * 10.0], 1.0, None);
        let mut arrays = Self {
            lyapunov: NetArrays(vec![hidden, out]),
            policy: NetArrays(vec![policy]),
            inv_step: Vec::new(),
            keys: Vec::new(),
            radii: Vec::new(),
            geometry,
            v_error_bound: step,
            lyapunov_form: Default::default(),
        };
        arrays.set_inv_step(&[1.0 / step, 1.0 / step]);
        arrays.set_table(keys, keys);
        arrays
    }
}
