//! One full co-learning update (twin critics, V, Lyapunov-Q, policy, Polyak) per robot, at the
//! robot's default network sizes and batch size. `bench/run.sh` compares the same update with
//! PyTorch on the same machine.

use criterion::{Criterion, criterion_group, criterion_main};
use host_trainer::bench::UpdateBench;
use host_trainer::config::{Algo, TrainConfig};
use sim_harness::robot::RobotKind;

fn update(c: &mut Criterion) {
    let mut group = c.benchmark_group("colearn_update");
    group.sample_size(20);
    for robot in RobotKind::ALL {
        let config = TrainConfig::defaults(robot, Algo::Colearn);
        let mut bench = UpdateBench::new(&config);
        // Every update in the timed loop runs the delayed policy step half the time, as training does.
        group.bench_function(robot.name(), |b| b.iter(|| bench.step()));
    }
    group.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
