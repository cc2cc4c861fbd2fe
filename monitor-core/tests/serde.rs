//! The model and telemetry round-trip through postcard, the model zero-copy.
#![cfg(feature = "serde")]

mod support;

use support::Fixtures;

use monitor_core::{Model, Monitor, Point, SearchConfig, StepInput, Telemetry};

#[test]
fn model_round_trips_borrowing_the_buffer() {
    let owned = support::ModelArrays::random_point(7);
    let model = owned.view();
    let bytes = postcard::to_allocvec(&model).unwrap();
    let decoded: Model<'_> = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(decoded, model);
    // Zero-copy: the weights point into the encoded buffer.
    let weights = decoded.lyapunov.layers[0].weights.bytes();
    let range = bytes.as_ptr_range();
    assert!(range.contains(&weights.as_ptr()));
    decoded.validate().unwrap();
}

#[test]
fn telemetry_round_trips() {
    let owned = support::ModelArrays::random_point(7);
    let model = owned.view();
    let mut monitor: Monitor<'_, 4, 49, 64> =
        Monitor::new(&model, SearchConfig { step: 0.01, candidates: 49 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(1.0, 1.0)]).unwrap();
    let out =
        monitor.step(&StepInput { position: Point::zeros(), intrinsic: &[0.0; 12], hazards: &[] });
    let bytes = postcard::to_allocvec(&out.telemetry).unwrap();
    let back: Telemetry = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back.step, out.telemetry.step);
    assert_eq!(back.candidates, out.telemetry.candidates);
    let bytes = postcard::to_allocvec(&out.decision).unwrap();
    let back: monitor_core::Decision = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back, out.decision);
}
