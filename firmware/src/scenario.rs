//! The recorded scenario and its replay, shared by the firmware and the host.
//!
//! The firmware compiles this file as its module `scenario`; the host test
//! `tests/firmware_bit_exact.rs` includes the same file with `#[path]`, so both
//! sides run the same replay loop and print the same lines. Only `core` and
//! `monitor-core` are used: no formatting machinery, no allocation.
//!
//! # Output
//! One line per event, `\n`-terminated, every `f32` as the 8 hex digits of its
//! IEEE bits (so NaN payloads and signed zeros compare exactly):
//! - `scene <name> waypoints=<n> ok` (or `err`) when a scene loads its path
//!   and its runtime checks;
//! - `<scene>:<k> <status> sink=<x>,<y> r=<radius> lvl=<level|-> a=<a0>,<a1>
//!   v=<v> step=<n> cand=<n> veval=<n> haz=<n> held=<n> vh=<v_held>
//!   vr=<v_rise> alarms=<bits>` for step `k`;
//! - `end steps=<n>` after the last scene of a model.
//!
//! The point scenes come first, then the sweeping robot's, each set replayed
//! through a monitor of its own model by one call of [`replay`].
//!
//! Lines that start with `# ` are measurements of one run (stack, cycle
//! counter) and are not part of the decisions.

use monitor_core::{
    Checks, FaultReason, Model, Monitor, Point, SearchConfig, Status, StepInput, StepOutput,
};

/// Waypoints a path may hold: the point robot's longest plan.
pub const MAX_WAYPOINTS: usize = 64;
/// Candidates per step, `K`: the point robot's search; the sweeping robot's
/// searches 20 of them.
pub const CANDIDATES: usize = 49;
/// Widest layer of the point robot's networks (the sweeping robot's are 4 wide).
pub const WIDTH: usize = 64;
/// Intrinsic observation dimensions of the point robot (14 inputs − goal vector).
pub const INTRINSIC: usize = 12;
/// Intrinsic observation dimensions of the sweeping robot: its two inputs are
/// the goal vector.
pub const SWEEPING_INTRINSIC: usize = 0;

/// The monitor the firmware runs.
pub type FwMonitor<'m> = Monitor<'m, MAX_WAYPOINTS, CANDIDATES, WIDTH>;

/// The sensed inputs of one recorded step.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// The robot's position, world frame, in metres.
    pub position: Point,
    /// The intrinsic observation, as wide as the scene's model takes:
    /// [`INTRINSIC`] for the point robot, [`SWEEPING_INTRINSIC`] for the
    /// sweeping robot.
    pub intrinsic: &'static [f32],
    /// Hazard centres seen this step.
    pub hazards: &'static [Point],
}

/// A path and the steps replayed along it.
#[derive(Debug, Clone, Copy)]
pub struct Scene {
    /// Short name, printed in every line of the scene.
    pub name: &'static str,
    /// The planned path, loaded with `set_path` when the scene starts.
    pub path: &'static [Point],
    /// The steps, in order.
    pub steps: &'static [Step],
    /// The monitor's runtime checks during the scene.
    pub checks: Checks,
}

/// What the replay needs from its host: a step runner and a line sink.
pub trait Probe {
    /// Runs one monitor step. The firmware brackets it with its measurement
    /// markers; the host calls [`Monitor::step`] directly.
    fn step(&mut self, monitor: &mut FwMonitor<'_>, input: &StepInput<'_>) -> StepOutput;
    /// Receives one finished line, `\n` included.
    fn line(&mut self, line: &[u8]);
}

/// Replays `scenes` in order through one monitor for `model`; returns the
/// number of steps run.
///
/// A model or search configuration that the monitor rejects prints
/// `error model` and runs nothing.
pub fn replay(
    model: &Model<'_>,
    config: SearchConfig,
    scenes: &[Scene],
    probe: &mut impl Probe,
) -> u32 {
    let Ok(mut monitor) = FwMonitor::new(model, config) else {
        probe.line(b"error model\n");
        return 0;
    };
    let mut steps = 0u32;
    for scene in scenes {
        let loaded =
            monitor.set_path(scene.path).is_ok() && monitor.set_checks(scene.checks).is_ok();
        let mut line = Line::new();
        line.text("scene ").text(scene.name).text(" waypoints=").dec(scene.path.len() as u32);
        line.text(if loaded { " ok" } else { " err" });
        probe.line(line.finish());
        if !loaded {
            continue;
        }
        for (k, step) in scene.steps.iter().enumerate() {
            let input = StepInput {
                position: step.position,
                intrinsic: step.intrinsic,
                hazards: step.hazards,
            };
            let out = probe.step(&mut monitor, &input);
            probe.line(decision_line(scene.name, k as u32, &out).finish());
            steps = steps.saturating_add(1);
        }
    }
    let mut line = Line::new();
    line.text("end steps=").dec(steps);
    probe.line(line.finish());
    steps
}

/// The line of step `k` of scene `scene`.
pub fn decision_line(scene: &str, k: u32, out: &StepOutput) -> Line {
    let (d, t) = (&out.decision, &out.telemetry);
    let mut line = Line::new();
    line.text(scene).text(":").dec(k).text(" ").text(status_name(d.status));
    line.text(" sink=").hex(d.sink.x.to_bits()).text(",").hex(d.sink.y.to_bits());
    line.text(" r=").hex(d.radius.to_bits()).text(" lvl=");
    match d.level {
        Some(level) => line.dec(u32::from(level)),
        None => line.text("-"),
    };
    line.text(" a=");
    for (i, a) in d.action.as_slice().iter().enumerate() {
        if i > 0 {
            line.text(",");
        }
        line.hex(a.to_bits());
    }
    line.text(" v=").hex(t.v.to_bits()).text(" step=").dec(t.step);
    line.text(" cand=")
        .dec(u32::from(t.candidates))
        .text(" veval=")
        .dec(u32::from(t.v_evaluations));
    line.text(" haz=").dec(t.hazard_tests).text(" held=").dec(t.held_for);
    line.text(" vh=").hex(t.v_held.to_bits()).text(" vr=").hex(t.v_rise.to_bits());
    line.text(" alarms=").dec(u32::from(t.alarms.bits()));
    line
}

/// A stable name for each status.
pub fn status_name(status: Status) -> &'static str {
    match status {
        Status::Tracking => "tracking",
        Status::Hold => "hold",
        Status::Reached => "reached",
        Status::Fault(reason) => match reason {
            FaultReason::NonFinitePosition => "fault:non-finite-position",
            FaultReason::NonFiniteObservation => "fault:non-finite-observation",
            FaultReason::PositionOutOfRange => "fault:position-out-of-range",
            FaultReason::ObservationOutOfRange => "fault:observation-out-of-range",
            FaultReason::ObservationWidth => "fault:observation-width",
            FaultReason::NoPath => "fault:no-path",
            FaultReason::SinkOutOfRange => "fault:sink-out-of-range",
            _ => "fault:other",
        },
    }
}

/// Capacity of one [`Line`]; longer text is cut, and ends in `~`.
pub const LINE_CAPACITY: usize = 256;

/// A fixed-capacity text line: decimal and hex integers without `core::fmt`.
#[derive(Debug, Clone)]
pub struct Line {
    buf: [u8; LINE_CAPACITY],
    len: usize,
    cut: bool,
}

impl Default for Line {
    fn default() -> Self {
        Self::new()
    }
}

impl Line {
    /// An empty line.
    pub const fn new() -> Self {
        Self { buf: [0; LINE_CAPACITY], len: 0, cut: false }
    }

    fn byte(&mut self, b: u8) {
        // One slot stays free for the final `\n`.
        match self.buf.get_mut(self.len) {
            Some(slot) if self.len + 1 < LINE_CAPACITY => {
                *slot = b;
                self.len += 1;
            }
            _ => self.cut = true,
        }
    }

    /// Appends `s`.
    pub fn text(&mut self, s: &str) -> &mut Self {
        for &b in s.as_bytes() {
            self.byte(b);
        }
        self
    }

    /// Appends `n` in decimal.
    pub fn dec(&mut self, mut n: u32) -> &mut Self {
        let mut digits = [0u8; 10];
        let mut i = digits.len();
        loop {
            i -= 1;
            if let Some(d) = digits.get_mut(i) {
                *d = b'0' + (n % 10) as u8;
            }
            n /= 10;
            if n == 0 || i == 0 {
                break;
            }
        }
        for &d in digits.get(i..).unwrap_or(&[]) {
            self.byte(d);
        }
        self
    }

    /// Appends `n` as 8 lower-case hex digits.
    pub fn hex(&mut self, n: u32) -> &mut Self {
        const DIGITS: &[u8; 16] = b"0123456789abcdef";
        for shift in (0..8).rev() {
            let nibble = ((n >> (shift * 4)) & 0xf) as usize;
            self.byte(DIGITS.get(nibble).copied().unwrap_or(b'?'));
        }
        self
    }

    /// The line with its `\n` (and a `~` before it if text was cut).
    pub fn finish(&mut self) -> &[u8] {
        if self.cut
            && let Some(last) = self.buf.get_mut(self.len.saturating_sub(1))
        {
            *last = b'~';
        }
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = b'\n';
        }
        self.buf.get(..=self.len).unwrap_or(&[])
    }
}
