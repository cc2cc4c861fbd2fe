//! Timing of one monitor step for the point robot's shapes.
//!
//! `cargo bench -p monitor-core --bench step`; results and machine in
//! `docs/PERFORMANCE.md`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use monitor_core::{Monitor, Point, SearchConfig, Status, StepInput};
use support::{Fixtures, ModelArrays, f32_bytes};

/// The point worst case: V and policy 14→64→64, K = 49, 128 hazards, and every
/// candidate evaluated with both hazard passes complete; the timed step has a
/// certified sink, so the runtime checks evaluate its V too (K + 1 in all).
///
/// The table spans the random network's V range without its top key being
/// reached, so no early exit fires; the hazards ring the path far enough away
/// that every test runs and passes.
fn worst_case_model() -> ModelArrays {
    let mut owned = ModelArrays::random_point(11);
    let keys: Vec<f32> = (0..64).map(|i| -1.0e5 + i as f32 * 3.2e3).collect();
    let radii: Vec<f32> = (0..64).map(|i| 0.001 * i as f32).collect();
    owned.keys = f32_bytes(&keys);
    owned.radii = f32_bytes(&radii);
    owned
}

fn hazard_ring() -> Vec<Point> {
    (0..128)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 128.0;
            Point::new(6.0 * a.cos(), 6.0 * a.sin())
        })
        .collect()
}

fn zigzag_path() -> Vec<Point> {
    (0..64).map(|i| Point::new(i as f32 * 0.03, if i % 2 == 0 { 0.0 } else { 0.02 })).collect()
}

fn bench_step(c: &mut Criterion) {
    let owned = worst_case_model();
    let model = owned.view();
    let hazards = hazard_ring();
    let intrinsic = [0.3f32; 12];
    let mut monitor: Monitor<'_, 64, 49, 64> =
        Monitor::new(&model, SearchConfig { step: 0.01, candidates: 49 }).unwrap();
    monitor.set_path(&zigzag_path()).unwrap();
    let input =
        StepInput { position: Point::new(0.0, 0.0), intrinsic: &intrinsic, hazards: &hazards };
    // The first step certifies a sink, and arms the checks for the second,
    // from the same input: no alarm, and its search runs in full.
    let mut armed = monitor.clone();
    let first = armed.step(&input);
    assert_eq!(first.decision.status, Status::Tracking);
    assert_eq!(first.telemetry.v_evaluations, 49, "not the worst case: {:?}", first.telemetry);
    let probe = armed.clone().step(&input);
    assert_eq!(probe.decision.status, Status::Tracking);
    assert!(probe.telemetry.alarms.is_empty() && probe.telemetry.v_held.is_finite());
    assert_eq!(probe.telemetry.v_evaluations, 49, "not the worst case: {:?}", probe.telemetry);
    assert_eq!(probe.telemetry.hazard_tests, 49 * 128);
    c.bench_function("step/point_worst_case_k49_h128", |b| {
        b.iter_batched_ref(
            || armed.clone(),
            |m| black_box(m.step(black_box(&input))),
            criterion::BatchSize::SmallInput,
        )
    });
    // The same without a certificate yet: no check, K evaluations (the
    // worst case before the runtime checks).
    c.bench_function("step/point_first_step_k49_h128", |b| {
        b.iter_batched_ref(
            || monitor.clone(),
            |m| black_box(m.step(black_box(&input))),
            criterion::BatchSize::SmallInput,
        )
    });
    let mut scratch = monitor_core::Scratch::<64>::default();
    let mut partial = monitor_core::Partial::<64>::default();
    model.lyapunov.first_layer_partial(&[3i8; 12], &mut partial);
    c.bench_function("lyapunov/point_one_candidate_64x64", |b| {
        b.iter(|| {
            let mut v = [0.0f32; 1];
            model.lyapunov.eval_with_partial(
                black_box(&partial),
                black_box([5, -7]),
                &mut scratch,
                &mut v,
            );
            black_box(v)
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
