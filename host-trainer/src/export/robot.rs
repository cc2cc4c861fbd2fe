//! Per-robot choices of the export: the goal-vector box, the geometry and the
//! observation names.
//!
//! # The goal-vector box
//! The authors clamp the goal vector to `[-1, 1]²`, which caps every radius at
//! `√2` whatever V says. Ours must cover every goal vector the monitor feeds,
//! or an input leaves the int8 range and the monitor faults: the sink lies at
//! most 0.49 m ahead of the robot's cursor on the path (point, car; 0.1 m for
//! sweeping), and the robot lags behind its sink while it accelerates.
//! - point, car: `±1.0 m` per axis, twice the lookahead, so a lag of another
//!   0.5 m is still in range. The radius cap is `√2 m`, above any clearance
//!   the maps can offer (hazards are 0.9 m apart).
//! - sweeping: `±0.3175 m` (127 steps of 2.5 mm), three times its lookahead,
//!   the box of sim-harness's analytic model.
//!
//! Intrinsic dimensions span the visited states with a 25 % margin of their
//! range plus 0.1 on each side ([`crate::quantize::state_box::StateBox::from_states`]).

use monitor_core::{Geometry, RobotId};
use sim_harness::robot::RobotKind;

use crate::nn::{Activation, Dense, Mlp};
use crate::v_function::VFunction;

/// What the export needs to know about a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Which robot.
    pub kind: RobotKind,
    /// Half-width of the goal-vector box, per axis, metres.
    pub goal_half_width: f32,
    /// Margin of the intrinsic dimensions, as a fraction of their visited range.
    pub margin: f32,
    /// The geometry the monitor checks with.
    pub geometry: Geometry,
}

impl RobotSpec {
    /// The spec of `kind`; the workspace bound covers the level-3 map.
    pub fn new(kind: RobotKind) -> Self {
        let g = kind.geometry();
        let (goal_half_width, workspace_bound) = match kind {
            RobotKind::Sweeping => (0.3175, 4.0),
            // A metre past the level-3 map's edge: nothing walls the floor in, and a robot that
            // drifts beyond the workspace bound would fault every step from then on.
            RobotKind::Point | RobotKind::Car => (1.0, 9.0),
        };
        let geometry = Geometry {
            robot_radius: g.robot_radius as f32,
            hazard_radius: g.hazard_radius as f32,
            safety_margin: 0.0,
            goal_tolerance: g.goal_tolerance as f32,
            workspace_bound,
        };
        Self { kind, goal_half_width, margin: 0.25, geometry }
    }

    /// The bundle's robot identifier.
    pub fn robot_id(&self) -> RobotId {
        match self.kind {
            RobotKind::Sweeping => RobotId::Sweeping,
            RobotKind::Point => RobotId::Point,
            RobotKind::Car => RobotId::Car,
        }
    }

    /// Observation names, goal vector first, sensors in Safety Gym's sorted order.
    pub fn observation_names(&self) -> Vec<String> {
        let sensors: &[(&str, usize)] = match self.kind {
            RobotKind::Sweeping => &[],
            RobotKind::Point => {
                &[("accelerometer", 3), ("gyro", 3), ("magnetometer", 3), ("velocimeter", 3)]
            }
            RobotKind::Car => &[
                ("accelerometer", 3),
                ("ballangvel", 3),
                ("ballquat", 9),
                ("gyro", 3),
                ("magnetometer", 3),
                ("velocimeter", 3),
            ],
        };
        let mut names = vec!["goal.x".to_owned(), "goal.y".to_owned()];
        for &(sensor, n) in sensors {
            names.extend((0..n).map(|i| format!("{sensor}.{i}")));
        }
        names
    }
}

/// The sweeping robot's exact Lyapunov pair (sim-harness `analytic`) as float
/// networks: `V = |g_x| + |g_y|` is a ReLU net with hidden units `±g_x, ±g_y`
/// and a summing output, and the policy is `tanh(GAIN·g)`. Its level set
/// `{V ≤ C}` is the L1 ball, of radius exactly `C`: the reference the table
/// search is tested against.
pub fn sweeping_exact() -> (VFunction, Mlp) {
    let hidden = Dense {
        inputs: 2,
        outputs: 4,
        weight: vec![1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0],
        bias: vec![0.0; 4],
    };
    let sum = Dense { inputs: 4, outputs: 1, weight: vec![1.0; 4], bias: vec![0.0] };
    let v =
        Mlp { layers: vec![hidden, sum], hidden: Activation::Relu, output: Activation::Identity };
    let gain = sim_harness::analytic::GAIN;
    let policy =
        Dense { inputs: 2, outputs: 2, weight: vec![gain, 0.0, 0.0, gain], bias: vec![0.0; 2] };
    let pi = Mlp { layers: vec![policy], hidden: Activation::Relu, output: Activation::Tanh };
    (VFunction::network(v), pi)
}
