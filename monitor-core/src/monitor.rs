//! One step of the runtime monitor (the paper's Sec. III-C).
//!
//! # The step
//! 1. **Check the input.** A NaN or infinite value, a position outside the
//!    workspace bound, an intrinsic observation of the wrong width or outside
//!    its int8 range, or a missing path yields [`Status::Fault`] with the zero
//!    action; no state changes (the step counter neither). So does a sink whose
//!    goal vector falls outside its int8 range when the policy runs
//!    ([`FaultReason::SinkOutOfRange`]). A finite hazard beyond the workspace
//!    bound is no fault (a range sensor sees past the mapped area): it is
//!    tested at its nearest point of the workspace square, each coordinate
//!    clamped to `±workspace_bound`. That point is at least as near as the
//!    hazard to every point of the square, so the test is conservative, and it
//!    keeps the numeric guard of [`crate::geometry`] valid.
//! 2. **Arrival.** With the sink at the final waypoint and the robot within the
//!    goal tolerance (`d² ≤ tol²`), the step returns [`Status::Reached`] and
//!    the zero action.
//! 3. **Checks.** V is the network's output formed by the model's
//!    [`crate::LyapunovForm`], here and in the search. With the sink
//!    certified, V is evaluated for it at this
//!    input ([`Telemetry::v_held`]). When the previous step steered the policy
//!    to this sink, a rise of V beyond the tolerance, or the robot outside the
//!    circle that step tested against the hazards, or a position reading
//!    repeated bit for bit while the policy drove, raises an alarm
//!    ([`crate::check`]); the step then returns [`Status::Hold`] with the
//!    zero action, keeps the sink, and searches nothing.
//! 4. **Line search.** Candidates lie `δ, 2δ, …, Kδ` metres further along the
//!    path than the current sink, crossing waypoints and stopping at the final
//!    one. A candidate is safe when its goal vector quantizes, V has a tabulated
//!    level (after the error bound), and its circle keeps the clearance from
//!    every hazard (see [`crate::geometry`]).
//! 5. **Choice.** The safe candidate with the largest table radius becomes the
//!    sink; **ties go to the candidate furthest along the path**. With no safe
//!    candidate the last certified sink is held ([`Status::Hold`]); the sink
//!    never advances uncertified. The policy steers to a held sink only while
//!    its circle, with the reach to the current position, still clears every
//!    hazard; otherwise, and before the first certificate, the action is zero.
//! 6. **Action.** The policy runs on `[sink − position, intrinsic]`; each
//!    output is squashed by [`libm::tanhf`] and clamped to `[-1, 1]`.
//!
//! # Early exits that change no decision
//! Candidates are visited furthest first, and each is tested against its
//! nearest hazard only (see `nearest_dist2`). V is not evaluated for a
//! candidate whose reach circle (`R = d`) already touches a hazard, nor for
//! one whose nearest hazard would reject the radius of the best candidate so
//! far (a winner needs a larger radius, which is rejected too). The search
//! stops once a safe candidate carries the table's largest radius, since no
//! nearer one could win the tie.
//!
//! # Candidates evaluated in pairs
//! When a candidate needs V and the next one would need it too against the
//! same best radius, both are evaluated in one pass over the weights
//! ([`crate::QMlp::eval_pair_with_partial`], bit-identical to two
//! evaluations). The next candidate's V is used only if that candidate is
//! still worth evaluating once the first is decided, and
//! [`Telemetry::v_evaluations`] counts it only then: every decision and every
//! telemetry field equals the one-by-one search. Each pair whose second
//! candidate is pruned by the first's new radius, or cut off by an early
//! exit, has computed one V that is neither used nor counted; the search
//! never computes more than `K`.
//!
//! # Determinism
//! Only integer arithmetic and IEEE `f32` basic operations (plus
//! [`libm::roundf`], [`libm::sqrtf`] and [`libm::tanhf`], which are built from
//! them) are used, in a fixed order, so every target computes the same bits.

use crate::check::{Alarms, Checks, FrozenPosition};
use crate::decision::{Action, Decision, Status, StepOutput, Telemetry};
use crate::error::{FaultReason, ModelError};
use crate::geometry::{Clearance, Point, dist2};
use crate::model::Model;
use crate::path::{Cursor, Path, PathError};
use crate::qmlp::{GOAL_DIMS, Partial, Scratch};
use crate::scaling::InputError;

/// Parameters of the line search.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SearchConfig {
    /// Spacing δ of the candidates along the path, in metres.
    pub step: f32,
    /// Candidates per step, `1..=K`; [`Monitor::new`] rejects more than the
    /// capacity `K` rather than search a shorter horizon than configured.
    pub candidates: u16,
}

/// The sensed inputs of one step.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// The robot's planar position, world frame, in metres.
    pub position: Point,
    /// The observation after the goal vector, in the model's order and units.
    pub intrinsic: &'a [f32],
    /// Hazard centres, world frame, in metres.
    pub hazards: &'a [Point],
}

/// The sink as state: where it is on the path and which key certified it.
/// Its point and radius are derived ([`Path::point_at`], the table's radius
/// of `level`), so they cannot drift from the cursor and the certificate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sink {
    cursor: Cursor,
    level: Option<u16>,
}

/// What the runtime checks compare the next step with, recorded by a step
/// whose action steered the policy to its sink (see [`crate::check`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reference {
    /// The lowest V of the sink, before the error bound, over the steps that
    /// steered to it since it was last certified.
    v: f32,
    /// Squared radius of the circle the last of them tested against the
    /// hazards, `max(r², d²)`.
    circle2: f32,
}

/// What the checks found at the start of a step.
#[derive(Debug, Clone, Copy)]
struct Checked {
    /// V of the current sink at this input, if it is certified and its goal
    /// vector quantizes.
    v_held: Option<f32>,
    /// `v_held` minus the reference V, when armed.
    v_rise: Option<f32>,
    alarms: Alarms,
}

impl Checked {
    const NONE: Self = Self { v_held: None, v_rise: None, alarms: Alarms::NONE };
}

/// The work of one step. The count of hazard distances is derived from it
/// (every scanned candidate measures each hazard once), not counted apart.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    candidates: u16,
    scanned: u16,
    v_evaluations: u16,
    hazards: u32,
}

impl Counters {
    fn hazard_tests(&self) -> u32 {
        self.hazards.saturating_mul(u32::from(self.scanned))
    }
}

/// A candidate sink, measured: what its certificate needs besides V.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    cursor: Cursor,
    point: Point,
    goal: [i8; GOAL_DIMS],
    /// Squared distance from the position.
    reach2: f32,
    /// Squared distance to the nearest hazard.
    nearest2: f32,
}

/// A certified candidate.
#[derive(Debug, Clone, Copy)]
struct Found {
    sink: Sink,
    point: Point,
    radius: f32,
    v: f32,
}

/// How the step reads the hazard list, decided once per step by the input
/// check.
#[derive(Debug, Clone, Copy)]
struct HazardScan<'a> {
    points: &'a [Point],
    /// `Some(bound)` when a hazard lies beyond the workspace bound: every
    /// coordinate is then clamped to `±bound`.
    clamp: Option<f32>,
}

/// The runtime monitor, for paths of up to `P` waypoints, `K` candidates per
/// step and layers up to `W` wide.
///
/// Its memory is fixed by these parameters; it never allocates. A step costs
/// at most `K + 1` Lyapunov evaluations (the layer-0 product with the
/// intrinsic observation once, then `2 × width` MACs plus the deeper layers
/// per candidate and for the held sink of the checks), `(K + 1)·H` squared
/// hazard distances for `H` hazards (the held sink's circle on a hold), and
/// one policy evaluation.
#[derive(Debug, Clone)]
pub struct Monitor<'m, const P: usize, const K: usize, const W: usize> {
    model: &'m Model<'m>,
    config: SearchConfig,
    clearance: Clearance,
    path: Path<P>,
    sink: Sink,
    step: u32,
    held_for: u32,
    checks: Checks,
    v_tolerance: f32,
    reference: Option<Reference>,
    frozen: FrozenPosition,
    /// Two, for the candidates evaluated in pairs ([`crate::QMlp::eval_pair_with_partial`]).
    scratch: [Scratch<W>; 2],
}

impl<'m, const P: usize, const K: usize, const W: usize> Monitor<'m, P, K, W> {
    /// A monitor for `model`, validated here, with no path loaded, and the
    /// runtime checks of [`Checks::DEFAULT`] (see [`Self::set_checks`]).
    ///
    /// # Errors
    /// Any [`ModelError`] of [`Model::validate`]; [`ModelError::LayerTooWide`]
    /// when a layer or the intrinsic observation exceeds `W`;
    /// [`ModelError::BadSearchStep`] for a step that is not finite and positive,
    /// or no candidate; [`ModelError::TooManyCandidates`] for more candidates
    /// than `K`.
    pub fn new(model: &'m Model<'m>, config: SearchConfig) -> Result<Self, ModelError> {
        model.validate()?;
        if model.intrinsic_dims() > W {
            return Err(ModelError::LayerTooWide { layer: 0 });
        }
        for net in [&model.lyapunov, &model.policy] {
            if let Some(layer) = net.layers.iter().position(|l| usize::from(l.outputs) > W) {
                return Err(ModelError::LayerTooWide { layer });
            }
        }
        if !(config.step.is_finite() && config.step > 0.0) || config.candidates == 0 {
            return Err(ModelError::BadSearchStep);
        }
        if usize::from(config.candidates) > K {
            return Err(ModelError::TooManyCandidates {
                requested: config.candidates,
                capacity: K,
            });
        }
        let sink = Sink { cursor: Cursor::default(), level: None };
        Ok(Self {
            model,
            config,
            clearance: model.geometry.clearance(),
            path: Path::default(),
            sink,
            step: 0,
            held_for: 0,
            checks: Checks::DEFAULT,
            v_tolerance: Checks::DEFAULT.v_tolerance(model.v_error_bound),
            reference: None,
            frozen: FrozenPosition::default(),
            scratch: Default::default(),
        })
    }

    /// Sets the runtime checks ([`crate::check`]); they apply from the next step.
    ///
    /// # Errors
    /// [`ModelError::BadChecks`]; the previous checks are kept.
    pub fn set_checks(&mut self, checks: Checks) -> Result<(), ModelError> {
        checks.validate()?;
        self.checks = checks;
        self.v_tolerance = checks.v_tolerance(self.model.v_error_bound);
        Ok(())
    }

    /// The runtime checks in force.
    pub fn checks(&self) -> Checks {
        self.checks
    }

    /// Loads a path; the sink restarts at its first waypoint, uncertified.
    ///
    /// # Errors
    /// [`PathError`]; the previous path and sink are kept.
    pub fn set_path(&mut self, waypoints: &[Point]) -> Result<(), PathError> {
        let geometry = self.model.geometry;
        self.path = Path::new(waypoints, |p| geometry.contains(p))?;
        self.sink = Sink { cursor: Cursor::default(), level: None };
        self.step = 0;
        self.held_for = 0;
        self.reference = None;
        self.frozen.reset();
        Ok(())
    }

    /// The current sink.
    pub fn sink(&self) -> Point {
        self.path.point_at(self.sink.cursor)
    }

    /// The table radius certified for the current sink, 0 before any certificate.
    fn sink_radius(&self) -> f32 {
        self.sink.level.and_then(|l| self.model.table.radii.get(usize::from(l))).unwrap_or(0.0)
    }

    /// Runs one step. See the [module documentation](self) for the rules.
    ///
    /// # Cost
    /// At most `K + 1` V evaluations, `(K + 1)·H` squared hazard distances and one
    /// policy evaluation; no allocation, no recursion, no loop unbounded by
    /// `K`, `H`, `P` or `W`. Measured for the point robot's shapes (V and
    /// policy 14→64→64→1 and →2, `K = 49` all evaluated, `H = 128`, a certified sink,
    /// the safe candidate last), by the commands of `docs/PERFORMANCE.md`, on
    /// the shipped point model (Cortex-M4F) and a random one of its shapes
    /// (x86-64):
    ///
    /// | target | instructions | time | stack |
    /// |---|---|---|---|
    /// | Cortex-M4F, `arm-dsp` (`bash firmware/wcet.sh`, QEMU plugin) | 396 696 | est. 0.51–0.55 M cycles, 3.0–3.3 ms at 168 MHz | 2 896 B painted, 2 968 B static bound |
    /// | the same, the sweeping model (V 2→4→1, `K = 20`, `H = 128`) | 48 905 | est. 60–69 k cycles, 357–410 µs at 168 MHz | 2 652 B painted |
    /// | x86-64 AVX2 (`bash monitor-core/benches/instructions.sh`) | 166 051 | 20.3 µs median, 95 % CI [18.8, 21.8] (criterion, 2-core EPYC VM) | – |
    ///
    /// The instruction counts are exact and repeat run to run; the cycles
    /// are an estimate from the Cortex-M4 manual's timings until calibrated
    /// on a board (the firmware reads the DWT cycle counter for that).
    ///
    /// # Panics
    /// Never.
    pub fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        let mut intrinsic = [0i8; W];
        let hazards = match self.check(input, &mut intrinsic) {
            Ok(hazards) => hazards,
            Err(reason) => {
                let status = Status::Fault(reason);
                return self.output(status, None, Checked::NONE, Counters::default());
            }
        };
        let intrinsic = intrinsic.get(..self.model.intrinsic_dims()).unwrap_or(&[]);
        let (observed, frozen) = self.frozen.observe(&input.position, self.checks.frozen_steps);
        let goal = self.path.goal();
        let tol = self.model.geometry.goal_tolerance;
        if self.path.is_end(self.sink.cursor) && dist2(&input.position, &goal) <= tol * tol {
            self.commit(None, Status::Reached, None, observed.drove(false));
            return self.output(Status::Reached, None, Checked::NONE, Counters::default());
        }
        let mut partial = Partial::<W>::default();
        self.model.lyapunov.first_layer_partial(intrinsic, &mut partial);
        let checked = self.runtime_checks(&input.position, &partial, frozen);
        if !checked.alarms.is_empty() {
            // The reference stays: the fallback lasts until V and the
            // position are back within it.
            self.commit(None, Status::Hold, self.reference, observed.drove(false));
            return self.output(Status::Hold, None, checked, Counters::default());
        }
        let hazard_count = u32::try_from(hazards.points.len()).unwrap_or(u32::MAX);
        let mut counters = Counters { hazards: hazard_count, ..Counters::default() };
        let found = self.search(input, hazards, &partial, &mut counters);
        let status = if found.is_some() { Status::Tracking } else { Status::Hold };
        // The action, and the reference the next step's checks compare with.
        let (action, reference) = match found {
            Some(f) => {
                let circle2 = max(f.radius * f.radius, dist2(&input.position, &f.point));
                let action = self.policy(&input.position, &f.point, intrinsic);
                (action, Some(Reference { v: f.v, circle2 }))
            }
            None if self.held_circle_clear(input, hazards) => {
                let held = self.sink();
                let r = self.sink_radius();
                let circle2 = max(r * r, dist2(&input.position, &held));
                // V may not climb back above its lowest value at this sink.
                let reference = checked
                    .v_held
                    .map(|v| Reference { v: self.reference.map_or(v, |r| min(r.v, v)), circle2 });
                (self.policy(&input.position, &held, intrinsic), reference)
            }
            None => (Some(Action::zero(self.model.action_dims())), None),
        };
        match action {
            Some(action) => {
                let drove = reference.is_some() && action.as_slice().iter().any(|&a| a != 0.0);
                self.commit(found.map(|f| f.sink), status, reference, observed.drove(drove));
                self.output_with(status, action, found.map(|f| f.v), checked, counters)
            }
            None => {
                let status = Status::Fault(FaultReason::SinkOutOfRange);
                self.output(status, None, checked, counters)
            }
        }
    }

    /// The runtime checks of the transition into this step ([`crate::check`]),
    /// with `partial` the Lyapunov layer-0 sums of this step's intrinsic input
    /// and `frozen` whether the frozen-position alarm stands.
    fn runtime_checks(&mut self, position: &Point, partial: &Partial<W>, frozen: bool) -> Checked {
        if self.sink.level.is_none() {
            return Checked::NONE;
        }
        let sink = self.sink();
        let v_held = self.goal_input(&sink, position).map(|goal| {
            let mut v = [0.0f32; 1];
            let [scratch, _] = &mut self.scratch;
            self.model.lyapunov.eval_with_partial(partial, goal, scratch, &mut v);
            self.model.lyapunov_form.value(v[0], dist2(&sink, position))
        });
        let Some(reference) = self.reference else {
            return Checked { v_held, ..Checked::NONE };
        };
        let v_rise = v_held.map(|v| v - reference.v);
        let mut alarms = Alarms::NONE;
        // V of the sink no longer evaluable (its goal vector left the
        // quantization range) counts as a rise: the robot left the sink.
        let checking_v = self.v_tolerance < f32::INFINITY;
        if checking_v && v_rise.is_none_or(|rise| rise > self.v_tolerance) {
            alarms = alarms | Alarms::LYAPUNOV_RISE;
        }
        if self.checks.circle && dist2(position, &sink) > reference.circle2 {
            alarms = alarms | Alarms::OUTSIDE_CIRCLE;
        }
        if frozen {
            alarms = alarms | Alarms::POSITION_FROZEN;
        }
        Checked { v_held, v_rise, alarms }
    }

    fn check<'i>(
        &self,
        input: &StepInput<'i>,
        intrinsic: &mut [i8; W],
    ) -> Result<HazardScan<'i>, FaultReason> {
        if self.path.is_empty() {
            return Err(FaultReason::NoPath);
        }
        let geometry = &self.model.geometry;
        let finite = |p: &Point| p.x.is_finite() && p.y.is_finite();
        if !finite(&input.position) || !input.hazards.iter().all(finite) {
            return Err(FaultReason::NonFinitePosition);
        }
        if !geometry.contains(&input.position) {
            return Err(FaultReason::PositionOutOfRange);
        }
        let beyond = !input.hazards.iter().all(|h| geometry.contains(h));
        let hazards =
            HazardScan { points: input.hazards, clamp: beyond.then_some(geometry.workspace_bound) };
        if input.intrinsic.len() != self.model.intrinsic_dims() {
            return Err(FaultReason::ObservationWidth);
        }
        for (i, (&x, q)) in input.intrinsic.iter().zip(intrinsic.iter_mut()).enumerate() {
            *q = self.model.scaling.quantize(GOAL_DIMS + i, x).map_err(|e| match e {
                InputError::NonFinite => FaultReason::NonFiniteObservation,
                InputError::OutOfRange => FaultReason::ObservationOutOfRange,
            })?;
        }
        Ok(hazards)
    }

    /// The line search: the best safe candidate, if any.
    fn search(
        &mut self,
        input: &StepInput<'_>,
        hazards: HazardScan<'_>,
        partial: &Partial<W>,
        counters: &mut Counters,
    ) -> Option<Found> {
        let candidates = self.cursors();
        counters.candidates = candidates.len() as u16;
        let max_radius = self.model.table.max_radius();
        let mut best: Option<Found> = None;
        let mut order = candidates.iter().rev();
        // The next candidate, already measured, with its V when it was
        // evaluated beside the previous one.
        let mut ahead: Option<(Candidate, Option<f32>)> = None;
        loop {
            let (candidate, early_v) = match ahead.take() {
                Some(next) => next,
                None => {
                    let Some(&cursor) = order.next() else { break };
                    let Some(candidate) = self.candidate(input, hazards, cursor) else { continue };
                    (candidate, None)
                }
            };
            counters.scanned = counters.scanned.saturating_add(1);
            let to_beat = best.map(|b| b.radius);
            if !self.viable(&candidate, to_beat) {
                continue;
            }
            let v = match early_v {
                Some(v) => v,
                None => {
                    let next = order.next().and_then(|&c| self.candidate(input, hazards, c));
                    let (v, later) = self.lyapunov(partial, &candidate, next, to_beat);
                    ahead = later;
                    v
                }
            };
            counters.v_evaluations = counters.v_evaluations.saturating_add(1);
            let Some(found) = self.certify(&candidate, v) else { continue };
            if best.is_none_or(|b| found.radius > b.radius) {
                best = Some(found);
            }
            if found.radius >= max_radius {
                break;
            }
        }
        best
    }

    /// The candidates of this step, from the held sink along the path.
    fn cursors(&self) -> heapless::Vec<Cursor, K> {
        let mut candidates = heapless::Vec::new();
        let mut cursor = self.sink.cursor;
        let limit = usize::from(self.config.candidates);
        // From the end of the path, the end itself is the one candidate.
        while candidates.len() < limit {
            cursor = self.path.advance(cursor, self.config.step);
            if candidates.push(cursor).is_err() || self.path.is_end(cursor) {
                break;
            }
        }
        candidates
    }

    /// The candidate at `cursor`, measured, if its goal vector is in range.
    fn candidate(
        &self,
        input: &StepInput<'_>,
        hazards: HazardScan<'_>,
        cursor: Cursor,
    ) -> Option<Candidate> {
        let point = self.path.point_at(cursor);
        let goal = self.goal_input(&point, &input.position)?;
        let reach2 = dist2(&input.position, &point);
        let nearest2 = hazards.nearest_dist2(&point);
        Some(Candidate { cursor, point, goal, reach2, nearest2 })
    }

    /// Whether `candidate` clears the hazards with its reach and could beat
    /// the radius `to_beat` of the best candidate so far: only then is its V
    /// needed.
    fn viable(&self, candidate: &Candidate, to_beat: Option<f32>) -> bool {
        let clear = &self.clearance;
        // A winner needs a radius above `to_beat`, which then fails too.
        let could_win = to_beat.is_none_or(|r| clear.radius_clear(candidate.nearest2, r));
        clear.reach_clear(candidate.nearest2, candidate.reach2) && could_win
    }

    /// V of the viable `candidate`, and what the search takes up next: the
    /// next candidate `next`, with its V when it is viable against the same
    /// `to_beat` and both were evaluated in one pass over the weights. The
    /// search uses that V only if `next` is still viable once `candidate` is
    /// decided, and counts it only then, so every decision and counter equals
    /// a one-by-one search.
    fn lyapunov(
        &mut self,
        partial: &Partial<W>,
        candidate: &Candidate,
        next: Option<Candidate>,
        to_beat: Option<f32>,
    ) -> (f32, Option<(Candidate, Option<f32>)>) {
        let (lyapunov, form) = (&self.model.lyapunov, self.model.lyapunov_form);
        let (mut v, mut v_next) = ([0.0f32; 1], [0.0f32; 1]);
        match next {
            Some(next) if self.viable(&next, to_beat) => {
                let goals = [candidate.goal, next.goal];
                let out = [v.as_mut_slice(), v_next.as_mut_slice()];
                lyapunov.eval_pair_with_partial(partial, goals, &mut self.scratch, out);
                let v_next = form.value(v_next[0], next.reach2);
                (form.value(v[0], candidate.reach2), Some((next, Some(v_next))))
            }
            _ => {
                let [scratch, _] = &mut self.scratch;
                lyapunov.eval_with_partial(partial, candidate.goal, scratch, &mut v);
                (form.value(v[0], candidate.reach2), next.map(|next| (next, None)))
            }
        }
    }

    /// The certificate of the viable `candidate` whose Lyapunov value is `v`,
    /// if its table radius clears the hazards.
    fn certify(&self, candidate: &Candidate, v: f32) -> Option<Found> {
        let level = self.model.table.lookup(v, self.model.v_error_bound)?;
        if !self.clearance.radius_clear(candidate.nearest2, level.radius) {
            return None;
        }
        let sink = Sink { cursor: candidate.cursor, level: Some(level.index) };
        Some(Found { sink, point: candidate.point, radius: level.radius, v })
    }

    /// Whether the held sink carries a certificate whose circle, with the reach
    /// to the current position, still clears every hazard.
    fn held_circle_clear(&self, input: &StepInput<'_>, hazards: HazardScan<'_>) -> bool {
        let point = self.sink();
        let nearest2 = hazards.nearest_dist2(&point);
        let reach2 = dist2(&input.position, &point);
        self.sink.level.is_some()
            && self.clearance.reach_clear(nearest2, reach2)
            && self.clearance.radius_clear(nearest2, self.sink_radius())
    }

    /// The quantized goal vector `sink − position`, if it is in range.
    fn goal_input(&self, sink: &Point, position: &Point) -> Option<[i8; GOAL_DIMS]> {
        let g = sink - position;
        let scaling = &self.model.scaling;
        Some([scaling.quantize(0, g.x).ok()?, scaling.quantize(1, g.y).ok()?])
    }

    /// The saturated policy action towards `sink`, if its goal vector is in range.
    fn policy(&mut self, position: &Point, sink: &Point, intrinsic: &[i8]) -> Option<Action> {
        let goal = self.goal_input(sink, position)?;
        let mut partial = Partial::<W>::default();
        let policy = &self.model.policy;
        policy.first_layer_partial(intrinsic, &mut partial);
        let mut action = Action::zero(self.model.action_dims());
        let [scratch, _] = &mut self.scratch;
        policy.eval_with_partial(&partial, goal, scratch, action.as_mut_slice());
        for a in action.as_mut_slice() {
            *a = libm::tanhf(*a).clamp(-1.0, 1.0);
        }
        Some(action)
    }

    /// Ends a step that did not fault: the new sink if any, the hold count,
    /// the checks' reference for the next step (`None` disarms them), and
    /// the frozen-position state with this step's reading.
    fn commit(
        &mut self,
        sink: Option<Sink>,
        status: Status,
        reference: Option<Reference>,
        frozen: FrozenPosition,
    ) {
        self.step = self.step.saturating_add(1);
        if let Some(sink) = sink {
            self.sink = sink;
        }
        self.held_for = if status == Status::Hold { self.held_for.saturating_add(1) } else { 0 };
        self.reference = reference;
        self.frozen = frozen;
    }

    fn output(
        &self,
        status: Status,
        v: Option<f32>,
        checked: Checked,
        counters: Counters,
    ) -> StepOutput {
        self.output_with(status, Action::zero(self.model.action_dims()), v, checked, counters)
    }

    fn output_with(
        &self,
        status: Status,
        action: Action,
        v: Option<f32>,
        checked: Checked,
        counters: Counters,
    ) -> StepOutput {
        let decision = Decision {
            sink: self.sink(),
            radius: self.sink_radius(),
            level: self.sink.level,
            action,
            status,
        };
        let telemetry = Telemetry {
            step: self.step,
            v: v.unwrap_or(f32::NAN),
            candidates: counters.candidates,
            v_evaluations: counters.v_evaluations,
            hazard_tests: counters.hazard_tests(),
            held_for: self.held_for,
            v_held: checked.v_held.unwrap_or(f32::NAN),
            v_rise: checked.v_rise.unwrap_or(f32::NAN),
            alarms: checked.alarms,
        };
        StepOutput { decision, telemetry }
    }
}

/// Hazard distances are scanned in this many independent minima, which
/// compilers keep in vector lanes.
const SCAN_LANES: usize = 8;

impl HazardScan<'_> {
    /// The smallest squared distance from `point` to a hazard centre (clamped
    /// into the workspace, see the [module documentation](self)), `+∞` for none.
    ///
    /// Both clearance tests are monotone in the squared hazard distance, also
    /// as rounded `f32` arithmetic (every rounding step is monotone), so a
    /// circle clears every hazard exactly when it clears the nearest: one
    /// minimum replaces a test per hazard, and the decision is the same.
    ///
    /// The minimum is taken in [`SCAN_LANES`] interleaved lanes and then
    /// across them. The distances are finite sums of squares, never NaN nor
    /// `-0`, so the minimum of a set is one value whatever the order: the bits
    /// equal a sequential scan.
    #[inline]
    fn nearest_dist2(&self, point: &Point) -> f32 {
        match self.clamp {
            None => nearest_unclamped(self.points, point),
            Some(b) => {
                // `max` then `min`, not `clamp`, which would keep a panic path
                // for a bound the compiler cannot prove positive.
                let inside = |v: f32| v.max(-b).min(b);
                lane_min(self.points, |h| dist2(&Point::new(inside(h.x), inside(h.y)), point))
            }
        }
    }
}

/// The larger of `a` and `b` (neither is NaN here).
#[inline]
fn max(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

/// The smaller of `a` and `b` (neither is NaN here).
#[inline]
fn min(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

/// The smallest squared distance from `point` to `points` as they are,
/// `+∞` for none: the Cortex-M4F loop of
/// [`crate::kernel::min_dist2_blocks`] over blocks of eight, then the rest.
#[cfg(all(feature = "arm-dsp", target_arch = "arm", target_abi = "eabihf"))]
#[inline]
fn nearest_unclamped(points: &[Point], point: &Point) -> f32 {
    use crate::kernel::{DIST_BLOCK, min_dist2_blocks};
    let (blocks, tail) = points.as_chunks::<DIST_BLOCK>();
    let m = min_dist2_blocks(blocks, point, f32::INFINITY);
    tail.iter().fold(m, |m, h| min(m, dist2(h, point)))
}

/// The smallest squared distance from `point` to `points` as they are,
/// `+∞` for none, in [`SCAN_LANES`] lanes.
#[cfg(not(all(feature = "arm-dsp", target_arch = "arm", target_abi = "eabihf")))]
#[inline]
fn nearest_unclamped(points: &[Point], point: &Point) -> f32 {
    lane_min(points, |h| dist2(h, point))
}

/// `min(f(h))` over `points`, `+∞` for none, in [`SCAN_LANES`] lanes.
#[inline(always)]
fn lane_min(points: &[Point], f: impl Fn(&Point) -> f32) -> f32 {
    let min = |m: f32, d: f32| if d < m { d } else { m };
    let (blocks, tail) = points.as_chunks::<SCAN_LANES>();
    let mut lanes = [f32::INFINITY; SCAN_LANES];
    for block in blocks {
        for (lane, h) in lanes.iter_mut().zip(block) {
            *lane = min(*lane, f(h));
        }
    }
    let tail = tail.iter().fold(f32::INFINITY, |m, h| min(m, f(h)));
    lanes.iter().fold(tail, |m, &d| min(m, d))
}
