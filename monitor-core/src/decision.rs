//! What one monitor step returns.

use crate::check::Alarms;
use crate::error::FaultReason;
use crate::geometry::Point;
use crate::model::MAX_ACTION_DIM;

/// The monitor's verdict for this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Status {
    /// A candidate was certified safe and is the new sink.
    Tracking,
    /// No candidate was safe, or a runtime check raised an alarm: the last
    /// certified sink is held (with the zero action if its circle no longer
    /// clears the hazards, before any certificate, and on every alarm; see
    /// [`Telemetry::alarms`] and [`crate::check`]).
    Hold,
    /// The sink is the final waypoint and the robot is within the goal tolerance:
    /// the action is zero.
    Reached,
    /// The input was rejected: the action is zero and the monitor state is unchanged.
    Fault(FaultReason),
}

/// An action, each component in `[-1, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Action {
    values: [f32; MAX_ACTION_DIM],
    len: u8,
}

impl Action {
    /// The zero action of `len` components (at most [`MAX_ACTION_DIM`]).
    pub fn zero(len: usize) -> Self {
        let len = len.min(MAX_ACTION_DIM) as u8;
        Self { values: [0.0; MAX_ACTION_DIM], len }
    }

    /// The components.
    pub fn as_slice(&self) -> &[f32] {
        self.values.get(..usize::from(self.len)).unwrap_or(&[])
    }

    pub(crate) fn as_mut_slice(&mut self) -> &mut [f32] {
        self.values.get_mut(..usize::from(self.len)).unwrap_or(&mut [])
    }
}

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Decision {
    /// The sink the policy steers to.
    pub sink: Point,
    /// The table radius certified for the sink (0 before any certificate).
    pub radius: f32,
    /// Index of the table key that certified the sink, if any.
    pub level: Option<u16>,
    /// The saturated action.
    pub action: Action,
    /// What happened.
    pub status: Status,
}

/// Counters and values of one step, for logs and timing analysis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Telemetry {
    /// Steps since the path was loaded that did not fault, this one included.
    pub step: u32,
    /// V of the chosen sink, before the error bound (NaN if none was evaluated).
    pub v: f32,
    /// Candidates generated along the path.
    pub candidates: u16,
    /// Candidates whose V the search used (a V computed ahead, in a pair, and
    /// then not needed is not counted).
    pub v_evaluations: u16,
    /// Squared hazard distances of the candidates the search tested.
    pub hazard_tests: u32,
    /// Consecutive `Hold` decisions up to this step.
    pub held_for: u32,
    /// V of the previous step's sink at this step's input, before the error
    /// bound: what the Lyapunov check compares. NaN when it was not evaluated
    /// (no certificate yet, its goal vector out of range, arrival, a fault).
    pub v_held: f32,
    /// `v_held` minus the reference the Lyapunov check compares it with (the
    /// lowest V of this sink so far); NaN when the check was not armed or
    /// `v_held` is NaN (see [`crate::check`]).
    pub v_rise: f32,
    /// The runtime checks that fired; any alarm makes the decision a
    /// [`Status::Hold`] with the zero action and the sink kept.
    pub alarms: Alarms,
}

/// A decision and its telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// The decision.
    pub decision: Decision,
    /// The telemetry record.
    pub telemetry: Telemetry,
}
