//! The step contract checked from outside the monitor, for the random sweep,
//! the corrupted-bundle test (`bundle/tests/shipped_corruption.rs`) and the
//! `step` fuzz target (`fuzz/fuzz_targets/step.rs`), which include this file
//! with `#[path]`. Only `monitor_core` and `std` are used.
//!
//! [`Expect`] follows the state the monitor must be in (sink, certificate,
//! step count, path) from the outputs it returned, and checks each new output
//! against the rules of `monitor_core::monitor` and `monitor_core::geometry`:
//! - an input the monitor must reject faults with that reason, the zero
//!   action, and no state change; a valid input never faults except for
//!   `SinkOutOfRange`;
//! - `Tracking`: the circle (sink, max(r, |position − sink|)) clears every
//!   hazard by robot radius + hazard radius + margin, in squared distances
//!   and in `f64`, both at the hazard and at its point clamped into the
//!   workspace square (the monitor tests the latter when a hazard lies beyond
//!   the bound); r is the table radius of the certifying key;
//! - `Hold`: the sink and its certificate are the previous ones, and a
//!   non-zero action steers only to a certified sink whose circle clears;
//! - `Reached`: the zero action, the sink at the goal, the robot within the
//!   goal tolerance;
//! - every action has the model's width, and each component is in `[-1, 1]`.
#![allow(dead_code)]

use monitor_core::{
    FaultReason, Model, ModelError, Monitor, PathError, Point, SearchConfig, Status, StepInput,
    StepOutput, scaling::INPUT_LIMIT,
};

/// What the monitor must hold between steps.
#[derive(Debug, Clone)]
pub struct Expect<'m> {
    model: &'m Model<'m>,
    capacity: usize,
    goal: Option<Point>,
    sink: Point,
    level: Option<u16>,
    step: u32,
}

/// Bitwise equality, so that a sink that moved by one ulp is caught.
fn same(a: &Point, b: &Point) -> bool {
    a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits()
}

fn dist2_f64(a: &Point, b: &Point) -> f64 {
    let dx = f64::from(a.x) - f64::from(b.x);
    let dy = f64::from(a.y) - f64::from(b.y);
    dx * dx + dy * dy
}

impl<'m> Expect<'m> {
    /// The state of a new monitor over `model` with room for `capacity`
    /// waypoints: no path, the sink at the origin, no certificate.
    pub fn new(model: &'m Model<'m>, capacity: usize) -> Self {
        Self { model, capacity, goal: None, sink: Point::zeros(), level: None, step: 0 }
    }

    /// Whether `p` is finite and within the workspace bound.
    fn inside(&self, p: &Point) -> bool {
        let b = self.model.geometry.workspace_bound;
        p.x.abs() <= b && p.y.abs() <= b
    }

    /// The error `Monitor::set_path` must return for `waypoints`, if any.
    pub fn path_error(&self, waypoints: &[Point]) -> Option<PathError> {
        if waypoints.is_empty() {
            Some(PathError::Empty)
        } else if waypoints.len() > self.capacity {
            Some(PathError::TooLong)
        } else if !waypoints.iter().all(|p| self.inside(p)) {
            Some(PathError::OutOfRange)
        } else {
            None
        }
    }

    /// Checks the result of `set_path(waypoints)` and the sink after it.
    ///
    /// # Errors
    /// A description of the broken rule.
    pub fn set_path(
        &mut self,
        waypoints: &[Point],
        result: Result<(), PathError>,
        sink: Point,
    ) -> Result<(), String> {
        let expected = self.path_error(waypoints);
        if result.err() != expected {
            return Err(format!("set_path returned {result:?}, expected {expected:?}"));
        }
        let (Some(first), Some(last), None) = (waypoints.first(), waypoints.last(), expected)
        else {
            return if same(&sink, &self.sink) {
                Ok(())
            } else {
                Err(format!("a rejected path moved the sink to {sink:?}"))
            };
        };
        // By value: the sink is computed on the first segment, which turns a
        // waypoint's -0.0 into +0.0.
        if sink != *first {
            return Err(format!("sink {sink:?} after set_path, expected {first:?}"));
        }
        *self = Self { goal: Some(*last), sink, level: None, step: 0, ..*self };
        Ok(())
    }

    /// The fault `Monitor::step` must report for `input`, if any, in the
    /// order the monitor checks.
    pub fn input_fault(&self, input: &StepInput<'_>) -> Option<FaultReason> {
        let finite = |p: &Point| p.x.is_finite() && p.y.is_finite();
        let inv_step = |i: usize| self.model.scaling.inv_step.get(2 + i).unwrap_or(f32::NAN);
        if self.goal.is_none() {
            return Some(FaultReason::NoPath);
        }
        if !finite(&input.position) || !input.hazards.iter().all(finite) {
            return Some(FaultReason::NonFinitePosition);
        }
        if !self.inside(&input.position) {
            return Some(FaultReason::PositionOutOfRange);
        }
        if input.intrinsic.len() != self.model.intrinsic_dims() {
            return Some(FaultReason::ObservationWidth);
        }
        input.intrinsic.iter().enumerate().find_map(|(i, &x)| {
            if !x.is_finite() {
                Some(FaultReason::NonFiniteObservation)
            } else if (x * inv_step(i)).abs() > INPUT_LIMIT {
                Some(FaultReason::ObservationOutOfRange)
            } else {
                None
            }
        })
    }

    /// Whether the circle (sink, max(radius, |position − sink|)) keeps the
    /// clearance from every hazard, and from its point clamped into the
    /// workspace square.
    pub fn circle_clears(
        &self,
        sink: &Point,
        radius: f32,
        position: &Point,
        hazards: &[Point],
    ) -> bool {
        let g = &self.model.geometry;
        let c = f64::from(g.robot_radius) + f64::from(g.hazard_radius) + f64::from(g.safety_margin);
        let reach = f64::from(radius).max(dist2_f64(position, sink).sqrt());
        let limit = (reach + c) * (reach + c);
        let b = g.workspace_bound;
        let clamped = |h: &Point| Point::new(h.x.max(-b).min(b), h.y.max(-b).min(b));
        hazards.iter().all(|h| dist2_f64(h, sink) > limit && dist2_f64(&clamped(h), sink) > limit)
    }

    /// Checks one step's output against the input and the state before it,
    /// then advances the state.
    ///
    /// # Errors
    /// A description of the broken rule.
    pub fn step(&mut self, input: &StepInput<'_>, out: &StepOutput) -> Result<(), String> {
        let d = &out.decision;
        let action = d.action.as_slice();
        if action.len() != self.model.action_dims() {
            return Err(format!("action has {} components", action.len()));
        }
        if !action.iter().all(|a| (-1.0..=1.0).contains(a)) {
            return Err(format!("action {action:?} outside [-1, 1]"));
        }
        let zero = action.iter().all(|&a| a == 0.0);
        let fault = self.input_fault(input);
        let held = same(&d.sink, &self.sink) && d.level == self.level;
        if let Status::Fault(reason) = d.status {
            let expected = fault.unwrap_or(FaultReason::SinkOutOfRange);
            return match () {
                _ if reason != expected => Err(format!("fault {reason:?}, expected {expected:?}")),
                _ if !zero => Err(format!("fault {reason:?} with action {action:?}")),
                _ if !held => Err(format!("fault {reason:?} moved the sink: {d:?}")),
                _ if out.telemetry.step != self.step => Err("a fault counted a step".into()),
                _ => Ok(()),
            };
        }
        if let Some(reason) = fault {
            return Err(format!("{:?} for an input that must fault with {reason:?}", d.status));
        }
        self.step = self.step.saturating_add(1);
        if out.telemetry.step != self.step {
            return Err(format!("telemetry step {}, expected {}", out.telemetry.step, self.step));
        }
        let radius = |level: Option<u16>| {
            level.and_then(|l| self.model.table.radii.get(usize::from(l))).unwrap_or(0.0)
        };
        if d.radius.to_bits() != radius(d.level).to_bits() {
            return Err(format!("radius {} is not the table radius of {:?}", d.radius, d.level));
        }
        let alarms = out.telemetry.alarms;
        if !alarms.is_empty() && (d.status != Status::Hold || !zero || !held || d.level.is_none()) {
            return Err(format!(
                "alarm {alarms:?} but no zero-action hold of a certified sink: {d:?}"
            ));
        }
        let clears = || self.circle_clears(&d.sink, d.radius, &input.position, input.hazards);
        match d.status {
            Status::Tracking if d.level.is_none() => Err("tracking without a certificate".into()),
            Status::Tracking if !self.inside(&d.sink) => Err(format!("sink {:?} outside", d.sink)),
            Status::Tracking if !clears() => Err(format!("tracked circle touches a hazard: {d:?}")),
            Status::Tracking => {
                (self.sink, self.level) = (d.sink, d.level);
                Ok(())
            }
            Status::Hold if !held => Err(format!("hold moved the sink: {d:?}")),
            Status::Hold if !zero && (d.level.is_none() || !clears()) => {
                Err(format!("hold steers to a sink whose circle does not clear: {d:?}"))
            }
            Status::Hold => Ok(()),
            Status::Reached => self.reached(input, out),
            Status::Fault(_) => Ok(()),
        }
    }

    fn reached(&self, input: &StepInput<'_>, out: &StepOutput) -> Result<(), String> {
        let d = &out.decision;
        let tol = f64::from(self.model.geometry.goal_tolerance);
        // The monitor compares in `f32`; a relative slack covers its rounding.
        let near = dist2_f64(&input.position, &d.sink) <= tol * tol * (1.0 + 1e-5);
        let at_goal = self.goal.is_some_and(|g| same(&g, &d.sink));
        match () {
            _ if !d.action.as_slice().iter().all(|&a| a == 0.0) => {
                Err(format!("reached with action {:?}", d.action.as_slice()))
            }
            _ if !(at_goal && same(&d.sink, &self.sink)) => {
                Err(format!("reached with the sink {:?} off the goal {:?}", d.sink, self.goal))
            }
            _ if d.level != self.level => Err("reached changed the certificate".into()),
            _ if !near => Err(format!("reached at {:?}, beyond the tolerance", input.position)),
            _ => Ok(()),
        }
    }
}

/// `steps` steps of a monitor over `model` (of any shape, a decoded bundle's
/// say) along a path past a hazard, each checked against the contract.
///
/// # Errors
/// The [`ModelError`] of `Monitor::new`: a layer wider than 64, or more
/// candidates than 49.
///
/// # Panics
/// When a step breaks the contract.
pub fn few_steps(model: &Model<'_>, search: SearchConfig, steps: usize) -> Result<(), ModelError> {
    let mut monitor = Monitor::<'_, 8, 49, 64>::new(model, search)?;
    let mut expect = Expect::new(model, 8);
    let b = model.geometry.workspace_bound;
    let path = [Point::new(0.0, 0.0), Point::new(b, b) * 0.5];
    let result = monitor.set_path(&path);
    expect.set_path(&path, result, monitor.sink()).unwrap_or_else(|e| panic!("{e}"));
    let intrinsic = vec![0.0; model.intrinsic_dims()];
    // One hazard near the path, one beyond the workspace bound.
    let hazards = [Point::new(b, 0.0) * 0.25, Point::new(2.0 * b, -b)];
    let mut position = Point::new(0.0, 0.0);
    for _ in 0..steps {
        let input = StepInput { position, intrinsic: &intrinsic, hazards: &hazards };
        let out = monitor.step(&input);
        if let Err(e) = expect.step(&input, &out) {
            panic!("{e}\ninput: {input:?}\noutput: {out:?}");
        }
        position += (out.decision.sink - position) * 0.5;
    }
    Ok(())
}
