//! The JSON-lines trace of an evaluation: one header per episode, then one
//! record per control period. The format is documented in `docs/TRACE.md`.

use serde::{Deserialize, Serialize};

use crate::robot::RobotKind;

/// One line of a trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum TraceLine {
    /// The first line of an episode: its map and path.
    Episode(EpisodeHeader),
    /// One control period.
    Step(StepRecord),
}

/// What an episode runs on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeHeader {
    /// Episode index within the run.
    pub episode: usize,
    /// The episode's seed.
    pub seed: u64,
    /// The robot.
    pub robot: RobotKind,
    /// Map bounds `[[x_min, y_min], [x_max, y_max]]`.
    pub bounds: [[f64; 2]; 2],
    /// Start position.
    pub start: [f64; 2],
    /// Goal position.
    pub goal: [f64; 2],
    /// Hazard radius.
    pub hazard_radius: f64,
    /// Hazard centres.
    pub hazards: Vec<[f64; 2]>,
    /// The planned waypoints (empty when planning failed).
    pub path: Vec<[f64; 2]>,
}

/// One control period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Episode index within the run.
    pub episode: usize,
    /// Control period, from 0.
    pub step: usize,
    /// True position before the period, world frame.
    pub position: [f64; 2],
    /// True heading before the period, radians.
    pub heading: f64,
    /// The sink the monitor chose.
    pub sink: [f32; 2],
    /// The table radius that certifies the sink.
    pub radius: f32,
    /// The table level, if any.
    pub level: Option<u16>,
    /// `tracking`, `hold`, `reached` or `fault:<reason>`.
    pub status: String,
    /// The action the monitor returned (the board may saturate it further).
    pub action: Vec<f32>,
    /// The monitor's alarms as bits (`monitor_core::Alarms`: 1 Lyapunov
    /// rise, 2 outside the certified circle, 4 frozen position); 0, and
    /// left out, for none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub alarms: u8,
}

fn is_zero(bits: &u8) -> bool {
    *bits == 0
}
