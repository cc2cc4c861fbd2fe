//! Build time of the radius table for a point-shaped V ([14, 64, 64, 1]):
//! 64 keys × 1024 starts, 200 ascent steps, the extremes of V and the `V_q`
//! evaluation of every point, on rayon's threads. The weights are random; the
//! time depends on the shapes only. `bench/radius_search.py` times the same
//! search in PyTorch.
//!
//! `cargo bench -p host-trainer --bench radius`

use criterion::{Criterion, criterion_group, criterion_main};
use host_trainer::nn::{Activation, Mlp};
use host_trainer::quantize::eval::QuantEval;
use host_trainer::quantize::state_box::StateBox;
use host_trainer::quantize::{QuantizeConfig, quantize_model};
use host_trainer::radius::{TableConfig, build_table};
use host_trainer::v_function::VFunction;
use model_bundle::ModelArrays;
use monitor_core::Geometry;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn point_model(rng: &mut ChaCha8Rng) -> (VFunction, StateBox, ModelArrays) {
    let v =
        VFunction::network(Mlp::new(&[14, 64, 64, 1], Activation::Relu, Activation::Identity, rng));
    let pi = Mlp::new(&[14, 64, 64, 2], Activation::Relu, Activation::Tanh, rng);
    let mut lo = vec![-1.0f32; 14];
    let mut hi = vec![1.0f32; 14];
    lo[4] = 7.0;
    hi[4] = 12.0;
    let bx = StateBox::new(lo, hi).expect("valid box");
    let calib = bx.sample_matrix(rng, 20_000);
    let geometry = Geometry {
        robot_radius: 0.3,
        hazard_radius: 0.2,
        safety_margin: 0.0,
        goal_tolerance: 0.3,
        workspace_bound: 8.0,
    };
    let arrays = quantize_model(&v, &pi, &bx, &calib, geometry, QuantizeConfig::default())
        .expect("quantizes");
    (v, bx, arrays)
}

fn table(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (v, bx, arrays) = point_model(&mut rng);
    let q = QuantEval::new(&arrays).expect("valid model");
    let config = TableConfig::default();
    let mut group = c.benchmark_group("radius_table");
    group.sample_size(10);
    group.bench_function("point_64x1024", |b| {
        b.iter(|| build_table(&v, &q, &bx, 0.01, &[], config).expect("table"));
    });
    group.finish();
}

criterion_group!(benches, table);
criterion_main!(benches);
