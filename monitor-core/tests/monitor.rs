//! Scenario tests of the step contract and of model validation.

mod support;

use monitor_core::{
    Checks, FaultReason, LeSlice, LyapunovForm, ModelError, Monitor, Point, RadiusTable,
    SearchConfig, Status, StepInput,
};
use support::{Fixtures, ModelArrays, f32_bytes, sweeping_geometry};

const STEP: f32 = 0.01;

fn model() -> ModelArrays {
    ModelArrays::l1_integrator(STEP, &[0.02, 0.05, 0.1, 0.2], sweeping_geometry())
}

type TestMonitor<'m> = Monitor<'m, 8, 10, 8>;

fn input<'a>(position: Point, hazards: &'a [Point]) -> StepInput<'a> {
    StepInput { position, intrinsic: &[], hazards }
}

#[test]
fn free_space_advances_to_the_furthest_candidate() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(1.0, 0.0)]).unwrap();
    let out = monitor.step(&input(Point::new(0.0, 0.0), &[]));
    assert_eq!(out.decision.status, Status::Tracking);
    // Ten candidates 1 cm apart: the furthest carries the largest radius.
    assert!((out.decision.sink.x - 0.1).abs() < 1e-6, "{:?}", out.decision.sink);
    assert_eq!(out.decision.level, Some(3));
    assert!(out.decision.action.as_slice()[0] > 0.5);
    assert_eq!(out.telemetry.candidates, 10);
}

#[test]
fn the_cone_form_adds_the_goal_distance_to_v() {
    let network = model();
    let form = LyapunovForm::Cone { slope: 0.25 };
    let cone = ModelArrays { lyapunov_form: form, ..network.clone() };
    let position = Point::new(0.0, 0.013);
    let path = [Point::new(0.0, 0.0), Point::new(1.0, 0.0)];
    let config = SearchConfig { step: STEP, candidates: 3 };
    let (network, cone) = (network.view(), cone.view());
    let mut with_network = TestMonitor::new(&network, config).unwrap();
    let mut with_cone = TestMonitor::new(&cone, config).unwrap();
    with_network.set_path(&path).unwrap();
    with_cone.set_path(&path).unwrap();
    let (a, b) = (with_network.step(&input(position, &[])), with_cone.step(&input(position, &[])));
    assert_eq!(a.decision.sink, b.decision.sink);
    let sink = b.decision.sink;
    // The L1 network's V of the goal vector (0.03, -0.013), one int8 step per centimetre.
    assert_eq!(a.telemetry.v, 4.0 * STEP);
    let (dx, dy) = (sink.x - position.x, sink.y - position.y);
    assert_eq!(b.telemetry.v, 4.0 * STEP + 0.25 * libm::sqrtf(dx * dx + dy * dy));
    assert_eq!(form.value(-4.0 * STEP, dx * dx + dy * dy), b.telemetry.v);
}

#[test]
fn a_hazard_on_the_path_forces_a_hold_on_the_last_certified_sink() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let first = monitor.step(&input(Point::new(0.0, 0.0), &[])).decision;
    assert_eq!(first.status, Status::Tracking);
    // A hazard right ahead of the certified sink: every candidate is too close.
    let hazards = [Point::new(first.sink.x + 0.26, 0.0)];
    let held = monitor.step(&input(first.sink, &hazards));
    assert_eq!(held.decision.status, Status::Hold);
    assert_eq!(held.decision.sink, first.sink);
    assert_eq!(held.decision.radius, first.radius);
    assert_eq!(held.telemetry.held_for, 1);
    // The hazard lies inside the held circle too: the robot stops.
    assert!(held.decision.action.as_slice().iter().all(|&a| a == 0.0));
    let again = monitor.step(&input(first.sink, &hazards));
    assert_eq!(again.telemetry.held_for, 2);
}

#[test]
fn nan_and_out_of_range_inputs_fault_without_changing_state() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    assert_eq!(
        monitor.step(&input(Point::zeros(), &[])).decision.status,
        Status::Fault(FaultReason::NoPath)
    );
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(1.0, 0.0)]).unwrap();
    let cases = [
        (Point::new(f32::NAN, 0.0), FaultReason::NonFinitePosition),
        (Point::new(0.0, f32::INFINITY), FaultReason::NonFinitePosition),
        (Point::new(5.0, 0.0), FaultReason::PositionOutOfRange),
    ];
    for (position, reason) in cases {
        let out = monitor.step(&input(position, &[]));
        assert_eq!(out.decision.status, Status::Fault(reason));
        assert!(out.decision.action.as_slice().iter().all(|&a| a == 0.0));
        assert_eq!(monitor.sink(), Point::new(0.0, 0.0));
        assert_eq!(out.telemetry.step, 0);
    }
    let bad_hazard = [Point::new(f32::NAN, 1.0)];
    let out = monitor.step(&input(Point::zeros(), &bad_hazard));
    assert_eq!(out.decision.status, Status::Fault(FaultReason::NonFinitePosition));
    let wrong_width = StepInput { position: Point::zeros(), intrinsic: &[1.0], hazards: &[] };
    let out = monitor.step(&wrong_width);
    assert_eq!(out.decision.status, Status::Fault(FaultReason::ObservationWidth));
}

#[test]
fn reaching_the_final_waypoint_stops() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(0.05, 0.0)]).unwrap();
    let out = monitor.step(&input(Point::zeros(), &[]));
    assert_eq!(out.decision.status, Status::Tracking);
    assert_eq!(out.decision.sink, Point::new(0.05, 0.0));
    let out = monitor.step(&input(Point::new(0.04, 0.0), &[]));
    assert_eq!(out.decision.status, Status::Reached);
    assert!(out.decision.action.as_slice().iter().all(|&a| a == 0.0));
}

#[test]
fn validation_names_each_failure() {
    let mut owned = model();
    owned.keys = f32_bytes(&[0.1, 0.1]);
    owned.radii = f32_bytes(&[0.1, 0.2]);
    assert_eq!(owned.view().validate(), Err(ModelError::KeysNotIncreasing { index: 1 }));
    owned.keys = f32_bytes(&[0.1, 0.2]);
    owned.radii = f32_bytes(&[0.2, 0.1]);
    assert_eq!(owned.view().validate(), Err(ModelError::RadiiNotMonotone { index: 1 }));
    owned.radii = f32_bytes(&[0.1]);
    assert_eq!(owned.view().validate(), Err(ModelError::TableLengthMismatch));
    let mut owned = model();
    owned.inv_step = f32_bytes(&[100.0, f32::NAN]);
    assert_eq!(owned.view().validate(), Err(ModelError::BadScale));
    let mut owned = model();
    owned.lyapunov.0[1].weights.pop();
    assert_eq!(owned.view().validate(), Err(ModelError::LayerShape { layer: 1 }));
    let mut owned = model();
    owned.lyapunov.0[0].requant.as_mut().unwrap().2 = vec![63];
    assert_eq!(owned.view().validate(), Err(ModelError::BadShift { layer: 0 }));
    let owned = model();
    let m = owned.view();
    assert!(matches!(
        Monitor::<'_, 8, 10, 2>::new(&m, SearchConfig { step: STEP, candidates: 10 }),
        Err(ModelError::LayerTooWide { layer: 0 })
    ));
    assert!(matches!(
        Monitor::<'_, 8, 10, 8>::new(&m, SearchConfig { step: 0.0, candidates: 10 }),
        Err(ModelError::BadSearchStep)
    ));
}

#[test]
fn table_rejects_empty_and_non_finite() {
    let empty = RadiusTable::new(LeSlice::new(&[]), LeSlice::new(&[]));
    assert_eq!(empty.validate(), Err(ModelError::EmptyTable));
    let (k, r) = (f32_bytes(&[f32::NAN]), f32_bytes(&[0.1]));
    let t = RadiusTable::new(LeSlice::new(&k), LeSlice::new(&r));
    assert_eq!(t.validate(), Err(ModelError::KeysNotIncreasing { index: 0 }));
    assert_eq!(t.lookup(f32::NAN, 0.0), None);
    assert_eq!(t.lookup(f32::NEG_INFINITY, 0.0), None);
}

#[test]
fn a_held_sink_that_stays_clear_keeps_steering() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    // Falling 0.1 m behind raises V of the sink by 0.1, which the runtime
    // checks flag (tests/checks.rs); this test is about the hold rule alone.
    monitor.set_checks(Checks::OFF).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let first = monitor.step(&input(Point::new(0.0, 0.0), &[])).decision;
    assert_eq!(first.status, Status::Tracking);
    // The robot fell behind: every candidate's V lies above the last key, so
    // none is certified, but the held circle still clears the far hazard.
    let hazards = [Point::new(1.5, 0.0)];
    let held = monitor.step(&input(Point::new(-0.1, 0.0), &hazards)).decision;
    assert_eq!(held.status, Status::Hold);
    assert!(held.action.as_slice()[0] > 0.0, "{held:?}");
}

#[test]
fn nothing_certified_yet_means_no_motion() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let hazards = [Point::new(0.26, 0.0)];
    let out = monitor.step(&input(Point::new(0.0, 0.0), &hazards)).decision;
    assert_eq!(out.status, Status::Hold);
    assert_eq!(out.level, None);
    assert!(out.action.as_slice().iter().all(|&a| a == 0.0));
}

#[test]
fn a_hazard_beyond_the_workspace_is_tested_at_the_boundary_not_faulted() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    // The workspace bound is 4 m; the path runs along its edge.
    monitor.set_path(&[Point::new(3.0, 3.9), Point::new(3.9, 3.9)]).unwrap();
    let far = [Point::new(0.0, 50.0)];
    let out = monitor.step(&input(Point::new(3.0, 3.9), &far));
    assert_eq!(out.decision.status, Status::Tracking, "a far hazard must not fault the step");
    assert!(out.telemetry.hazard_tests > 0);
    // Beyond the bound but close: clamped to (3.05, 4.0), 0.1 m from the path,
    // inside the clearance of every candidate, so nothing is certified.
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(3.0, 3.9), Point::new(3.9, 3.9)]).unwrap();
    let near = [Point::new(3.05, 4.2)];
    let out = monitor.step(&input(Point::new(3.0, 3.9), &near));
    assert_eq!(out.decision.status, Status::Hold);
    assert_eq!(out.decision.level, None);
    // A non-finite hazard is still a sensor fault.
    let bad = [Point::new(f32::INFINITY, 0.0)];
    let out = monitor.step(&input(Point::new(3.0, 3.9), &bad));
    assert_eq!(out.decision.status, Status::Fault(FaultReason::NonFinitePosition));
}

#[test]
fn more_candidates_than_the_capacity_are_rejected() {
    let owned = model();
    let m = owned.view();
    let err = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 11 }).unwrap_err();
    assert_eq!(err, ModelError::TooManyCandidates { requested: 11, capacity: 10 });
    assert!(TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).is_ok());
}

#[test]
fn a_held_sink_reports_the_radius_of_its_certificate() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SearchConfig { step: STEP, candidates: 10 }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let first = monitor.step(&input(Point::new(0.0, 0.0), &[])).decision;
    let hazards = [Point::new(first.sink.x + 0.26, 0.0)];
    for _ in 0..3 {
        let held = monitor.step(&input(first.sink, &hazards)).decision;
        assert_eq!(held.status, Status::Hold);
        let level = usize::from(held.level.unwrap());
        assert_eq!(held.radius.to_bits(), m.table.radii.get(level).unwrap().to_bits());
        assert_eq!(held.sink, monitor.sink());
    }
}
