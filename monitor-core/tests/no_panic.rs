//! Link-time proof that `Monitor::step` cannot panic.
//!
//! `#[no_panic]` makes the link fail if any panic path survives optimisation,
//! so this only means something in an optimised build:
//! `cargo test --release -p monitor-core --test no_panic`.
#![cfg(not(debug_assertions))]

mod support;

use support::Fixtures;

use std::hint::black_box;

use monitor_core::{Monitor, Point, SearchConfig, StepInput, StepOutput};
use no_panic::no_panic;

type PointMonitor<'m> = Monitor<'m, 64, 49, 64>;

#[no_panic]
fn step(monitor: &mut PointMonitor<'_>, input: &StepInput<'_>) -> StepOutput {
    monitor.step(input)
}

#[test]
fn step_links_without_a_panic_path() {
    let owned = support::ModelArrays::random_point(1);
    let model = owned.view();
    let mut monitor =
        PointMonitor::new(&model, SearchConfig { step: 0.01, candidates: 49 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 2.0)]).unwrap();
    let hazards = black_box([Point::new(1.0, 0.5); 8]);
    let intrinsic = black_box([0.1f32; 12]);
    let input = StepInput {
        position: black_box(Point::new(0.0, 0.0)),
        intrinsic: &intrinsic,
        hazards: &hazards,
    };
    let out = step(black_box(&mut monitor), black_box(&input));
    assert_eq!(out.decision.action.as_slice().len(), 2);
}
