//! The runtime checks of the certificate (`monitor_core::check`): scripted
//! scenarios that break each promise, and a clean run that breaks none.

mod support;

use monitor_core::{
    Alarms, Checks, FaultReason, ModelError, Monitor, Point, SearchConfig, Status, StepInput,
    StepOutput,
};
use support::{Fixtures, ModelArrays, sweeping_geometry};

/// Goal-vector step and V error bound b of the L1 integrator, metres.
const STEP: f32 = 0.01;
const SEARCH: SearchConfig = SearchConfig { step: STEP, candidates: 10 };

/// V(g) = |g.x| + |g.y| with radius(C) = C: the robot is inside the circle of
/// a key exactly when its V is below the key.
fn model() -> ModelArrays {
    ModelArrays::l1_integrator(STEP, &[0.02, 0.05, 0.1, 0.2], sweeping_geometry())
}

type TestMonitor<'m> = Monitor<'m, 8, 10, 8>;

fn step(monitor: &mut TestMonitor<'_>, position: Point, hazards: &[Point]) -> StepOutput {
    monitor.step(&StepInput { position, intrinsic: &[], hazards })
}

fn is_zero(out: &StepOutput) -> bool {
    out.decision.action.as_slice().iter().all(|&a| a == 0.0)
}

/// A monitor on the path (0, 0) → (2, 0) whose first step, from the origin,
/// certified the sink (0.1, 0) with the key 0.2 (V = 0.1, plus b): radius 0.2.
fn certified<'m>(model: &'m monitor_core::Model<'m>, checks: Checks) -> TestMonitor<'m> {
    let mut monitor = TestMonitor::new(model, SEARCH).unwrap();
    monitor.set_checks(checks).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let first = step(&mut monitor, Point::new(0.0, 0.0), &[]);
    assert_eq!(first.decision.status, Status::Tracking);
    assert!((first.decision.sink.x - 0.1).abs() < 1e-6, "{first:?}");
    assert_eq!(first.decision.radius, 0.2);
    assert!(first.telemetry.alarms.is_empty());
    monitor
}

#[test]
fn a_robot_pushed_out_of_its_certified_circle_stops_until_it_is_back() {
    let owned = model();
    let m = owned.view();
    // The Lyapunov check off, so that only the circle can fire.
    let only_circle = Checks { v_rise_bounds: f32::INFINITY, circle: true, frozen_steps: 0 };
    let mut monitor = certified(&m, only_circle);
    let sink = monitor.sink();
    // Pushed sideways 0.25 m: beyond the radius 0.2 of the certificate.
    let out = step(&mut monitor, Point::new(0.1, 0.25), &[]);
    assert_eq!(out.telemetry.alarms, Alarms::OUTSIDE_CIRCLE);
    assert_eq!(out.decision.status, Status::Hold);
    assert!(is_zero(&out), "{out:?}");
    assert_eq!(out.decision.sink, sink, "the sink is kept");
    assert_eq!((out.decision.level, out.decision.radius), (Some(3), 0.2));
    assert_eq!(out.telemetry.candidates, 0, "no search on an alarm");
    assert_eq!(out.telemetry.held_for, 1);
    // Still outside: the fallback lasts.
    let out = step(&mut monitor, Point::new(0.1, 0.21), &[]);
    assert_eq!(out.telemetry.alarms, Alarms::OUTSIDE_CIRCLE);
    assert!(is_zero(&out));
    assert_eq!(out.telemetry.held_for, 2);
    // Back inside: the monitor searches and steers again.
    let out = step(&mut monitor, Point::new(0.1, 0.05), &[]);
    assert!(out.telemetry.alarms.is_empty(), "{out:?}");
    assert_eq!(out.decision.status, Status::Tracking);
    assert!(!is_zero(&out));
}

#[test]
fn a_rise_of_v_at_the_same_sink_stops_the_robot() {
    let owned = model();
    let m = owned.view();
    let mut monitor = certified(&m, Checks::DEFAULT);
    let sink = monitor.sink();
    // Back by 3 cm: V of the same sink rises from 0.1 to 0.13, more than the
    // tolerance 2b = 0.02, while the robot is still inside the circle.
    let out = step(&mut monitor, Point::new(-0.03, 0.0), &[]);
    assert_eq!(out.telemetry.alarms, Alarms::LYAPUNOV_RISE);
    assert_eq!(out.decision.status, Status::Hold);
    assert!(is_zero(&out));
    assert_eq!(out.decision.sink, sink);
    assert!((out.telemetry.v_held - 0.13).abs() < 1e-6, "{:?}", out.telemetry);
    assert!((out.telemetry.v_rise - 0.03).abs() < 1e-6, "{:?}", out.telemetry);
    // Both promises broken at once: both flags.
    let out = step(&mut monitor, Point::new(0.1, 0.3), &[]);
    assert_eq!(out.telemetry.alarms, Alarms::LYAPUNOV_RISE | Alarms::OUTSIDE_CIRCLE);
    assert!(is_zero(&out));
}

/// Steps from `position` `n` times; returns the outputs' alarms.
fn alarms_at(monitor: &mut TestMonitor<'_>, position: Point, n: usize) -> Vec<Alarms> {
    (0..n).map(|_| step(monitor, position, &[]).telemetry.alarms).collect()
}

#[test]
fn a_frozen_position_reading_stops_the_robot_until_it_changes() {
    let owned = model();
    let m = owned.view();
    let frozen_steps = Checks::DEFAULT.frozen_steps;
    assert!(frozen_steps > 1);
    let mut monitor = certified(&m, Checks::DEFAULT);
    // The policy drives, the reading repeats: V and the distance stay put,
    // so only the repeated reading can tell. Repeats 1 … n − 1 pass.
    let origin = Point::new(0.0, 0.0);
    let quiet = alarms_at(&mut monitor, origin, usize::from(frozen_steps) - 1);
    assert!(quiet.iter().all(|a| a.is_empty()), "{quiet:?}");
    let sink = monitor.sink();
    let out = step(&mut monitor, origin, &[]);
    assert_eq!(out.telemetry.alarms, Alarms::POSITION_FROZEN, "{out:?}");
    assert_eq!(out.decision.status, Status::Hold);
    assert!(is_zero(&out));
    assert_eq!(out.decision.sink, sink);
    // Latched while the reading stays frozen, although the action is zero.
    let held = alarms_at(&mut monitor, origin, 3);
    assert!(held.iter().all(|&a| a == Alarms::POSITION_FROZEN), "{held:?}");
    // A new reading clears it, and the monitor steers again.
    let out = step(&mut monitor, Point::new(0.01, 0.0), &[]);
    assert!(out.telemetry.alarms.is_empty(), "{out:?}");
    assert_eq!(out.decision.status, Status::Tracking);
}

#[test]
fn repeated_readings_raise_nothing_when_the_check_is_off_or_nothing_drives() {
    let owned = model();
    let m = owned.view();
    let off = Checks { frozen_steps: 0, ..Checks::DEFAULT };
    let mut monitor = certified(&m, off);
    let alarms = alarms_at(&mut monitor, Point::new(0.0, 0.0), 20);
    assert!(alarms.iter().all(|a| a.is_empty()), "{alarms:?}");
    // Before any certificate the action is zero: a robot at rest repeats
    // its reading legitimately.
    let wall: Vec<Point> = (0..5).map(|i| Point::new(0.1 + 0.02 * i as f32, 0.0)).collect();
    let mut monitor = TestMonitor::new(&m, SEARCH).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    for _ in 0..20 {
        let out = step(&mut monitor, Point::new(0.0, 0.0), &wall);
        assert_eq!(out.decision.status, Status::Hold);
        assert!(out.telemetry.alarms.is_empty() && is_zero(&out), "{out:?}");
    }
}

#[test]
fn a_sink_whose_v_can_no_longer_be_evaluated_counts_as_a_rise() {
    let owned = model();
    let m = owned.view();
    let only_v = Checks { circle: false, frozen_steps: 0, ..Checks::DEFAULT };
    let mut monitor = certified(&m, only_v);
    // 1.5 m from the sink: beyond the goal vector's int8 range (±1.27 m).
    let out = step(&mut monitor, Point::new(1.6, 0.0), &[]);
    assert!(out.telemetry.v_held.is_nan(), "{out:?}");
    assert_eq!(out.telemetry.alarms, Alarms::LYAPUNOV_RISE);
    assert_eq!(out.decision.status, Status::Hold);
    assert!(is_zero(&out));
    // With the Lyapunov check off the same step raises nothing.
    let off = Checks { v_rise_bounds: f32::INFINITY, ..only_v };
    let mut monitor = certified(&m, off);
    let out = step(&mut monitor, Point::new(1.6, 0.0), &[]);
    assert!(out.telemetry.alarms.is_empty(), "{out:?}");
}

#[test]
fn a_rise_within_the_tolerance_is_no_alarm() {
    let owned = model();
    let m = owned.view();
    let mut monitor = certified(&m, Checks::DEFAULT);
    // Back by 1 cm: V rises by one goal step, 0.01, half the tolerance.
    let out = step(&mut monitor, Point::new(-0.01, 0.0), &[]);
    assert!(out.telemetry.alarms.is_empty(), "{out:?}");
    assert!((out.telemetry.v_rise - 0.01).abs() < 1e-6, "{:?}", out.telemetry);
    assert_eq!(out.decision.status, Status::Tracking);
    // The same 3 cm as above, with a wider tolerance (4b): no alarm either.
    let mut monitor = certified(&m, Checks { v_rise_bounds: 4.0, ..Checks::DEFAULT });
    let out = step(&mut monitor, Point::new(-0.03, 0.0), &[]);
    assert!(out.telemetry.alarms.is_empty(), "{out:?}");
}

#[test]
fn a_slow_climb_at_a_held_sink_adds_up_to_an_alarm() {
    let owned = model();
    let m = owned.view();
    // A hazard 0.455 m ahead of the sink: the held circle (radius 0.2, plus
    // the clearance 0.25) still clears it, every candidate further on does not.
    let hazards = [Point::new(0.555, 0.0)];
    let mut monitor = TestMonitor::new(&m, SEARCH).unwrap();
    // Tolerance 2.5 b = 0.025: each step below rises by 0.01.
    monitor.set_checks(Checks { v_rise_bounds: 2.5, ..Checks::DEFAULT }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let first = step(&mut monitor, Point::new(0.0, 0.0), &hazards);
    assert_eq!(first.decision.status, Status::Tracking);
    for (k, x) in [-0.01f32, -0.02].into_iter().enumerate() {
        let out = step(&mut monitor, Point::new(x, 0.0), &hazards);
        assert_eq!(out.decision.status, Status::Hold, "step {k}: {out:?}");
        assert!(out.telemetry.alarms.is_empty(), "step {k}: {out:?}");
        assert!(!is_zero(&out), "step {k}: the held sink is still steered to");
    }
    // The third rise of 0.01 puts V 0.03 above its value at certification.
    let out = step(&mut monitor, Point::new(-0.03, 0.0), &hazards);
    assert_eq!(out.telemetry.alarms, Alarms::LYAPUNOV_RISE, "{out:?}");
    assert!((out.telemetry.v_rise - 0.03).abs() < 1e-6, "{:?}", out.telemetry);
    assert!(is_zero(&out));
}

#[test]
fn a_clean_closed_loop_raises_no_alarm() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SEARCH).unwrap();
    let path = [Point::new(0.0, 0.0), Point::new(0.6, 0.3), Point::new(1.2, 0.2)];
    monitor.set_path(&path).unwrap();
    let hazards = [Point::new(0.3, 0.6), Point::new(0.9, -0.2)];
    let mut position = Point::new(0.0, 0.0);
    let mut statuses = Vec::new();
    for _ in 0..1000 {
        let out = step(&mut monitor, position, &hazards);
        assert!(out.telemetry.alarms.is_empty(), "{out:?} at {position:?}");
        statuses.push(out.decision.status);
        if out.decision.status == Status::Reached {
            break;
        }
        // The single integrator the model certifies: p ← p + 0.01·a.
        let a = out.decision.action.as_slice();
        position += Point::new(a[0], a[1]) * 0.01;
    }
    assert_eq!(statuses.last(), Some(&Status::Reached));
    assert!(statuses.iter().filter(|&&s| s == Status::Tracking).count() > 50);
}

#[test]
fn checks_off_decide_as_before() {
    let owned = model();
    let m = owned.view();
    let mut monitor = certified(&m, Checks::OFF);
    let out = step(&mut monitor, Point::new(0.1, 0.3), &[]);
    assert!(out.telemetry.alarms.is_empty());
    assert!(out.telemetry.v_rise > 0.1, "the rise is still reported: {:?}", out.telemetry);
    assert!(!is_zero(&out));
}

#[test]
fn a_fault_keeps_the_reference_and_a_new_path_drops_it() {
    let owned = model();
    let m = owned.view();
    let mut monitor = certified(&m, Checks::DEFAULT);
    let out = step(&mut monitor, Point::new(f32::NAN, 0.0), &[]);
    assert_eq!(out.decision.status, Status::Fault(FaultReason::NonFinitePosition));
    assert!(out.telemetry.alarms.is_empty());
    // Compared across the fault with the value before it.
    let out = step(&mut monitor, Point::new(-0.03, 0.0), &[]);
    assert_eq!(out.telemetry.alarms, Alarms::LYAPUNOV_RISE);
    // A new path: no certificate, nothing to compare.
    monitor.set_path(&[Point::new(-0.03, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let out = step(&mut monitor, Point::new(-0.03, 0.0), &[]);
    assert!(out.telemetry.alarms.is_empty());
    assert!(out.telemetry.v_rise.is_nan() && out.telemetry.v_held.is_nan());
    assert_eq!(out.decision.status, Status::Tracking);
}

#[test]
fn bad_tolerances_are_rejected() {
    let owned = model();
    let m = owned.view();
    let mut monitor = TestMonitor::new(&m, SEARCH).unwrap();
    for bad in [f32::NAN, -1.0, f32::NEG_INFINITY] {
        let checks = Checks { v_rise_bounds: bad, ..Checks::DEFAULT };
        assert_eq!(monitor.set_checks(checks), Err(ModelError::BadChecks));
    }
    assert_eq!(monitor.checks(), Checks::DEFAULT, "the previous checks are kept");
    assert_eq!(Checks::OFF.v_tolerance(0.0), f32::INFINITY);
    assert!((Checks::DEFAULT.v_tolerance(STEP) - 0.02).abs() < 1e-9);
    assert_eq!(Alarms::from_bits_truncate(0xff), Alarms::ALL);
    assert!(Alarms::ALL.contains(Alarms::LYAPUNOV_RISE) && !Alarms::NONE.contains(Alarms::ALL));
}
