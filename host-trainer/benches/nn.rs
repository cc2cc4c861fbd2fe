//! One training update (forward_train, MSE gradient, backward, Adam step) of
//! the critic shapes at batch 256, single-threaded. Results and the machine
//! they ran on are in the crate README.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use host_trainer::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const BATCH: usize = 256;

fn random(rng: &mut ChaCha8Rng, rows: usize, cols: usize) -> Matrix {
    Matrix::from_rows(rows, cols, (0..rows * cols).map(|_| rng.random_range(-1.0..1.0)).collect())
}

fn update(c: &mut Criterion) {
    let mut group = c.benchmark_group("nn_update_batch256");
    for sizes in [[14, 64, 64, 1], [26, 128, 128, 2]] {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut net = Mlp::new(&sizes, Activation::Relu, Activation::Identity, &mut rng);
        let mut adam = Adam::new(&net, 1e-3);
        let (x, y) = (random(&mut rng, BATCH, sizes[0]), random(&mut rng, BATCH, sizes[3]));
        let (mut tape, mut grads, mut dy) =
            (Tape::default(), Grads::zeros_like(&net), Matrix::zeros(0, 0));
        let id = BenchmarkId::from_parameter(format!("{sizes:?}"));
        group.bench_function(id, |b| {
            b.iter(|| {
                grads.zero();
                mse_grad(net.forward_train(&x, &mut tape), &y, &mut dy);
                net.backward(&tape, &dy, &mut grads, None);
                adam.step(&mut net, &grads);
            });
        });
    }
    group.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
