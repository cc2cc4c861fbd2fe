//! An exact Lyapunov pair for the sweeping robot, written to monitor-core's
//! model types, so that the whole monitor runs end to end before any model is
//! trained.
//!
//! The sweeping robot integrates its action: `p ← p + 0.01·a`. With the policy
//! `a_i = tanh(k·g_i)` on the goal vector `g = sink − p`, each `|g_i|` shrinks
//! every step (for `0.01·k < 1`), so `V(g) = |g_x| + |g_y|` is a true Lyapunov
//! function. It is a ReLU network exactly: four hidden units `±g_x, ±g_y` and a
//! summing output. The level set `{V ≤ C}` is the L1 ball, whose farthest
//! point from the sink lies at distance `C`: so `radius(C) = C`.
//!
//! Quantization is exact up to the input rounding: the goal vector quantizes
//! in steps of `GOAL_STEP`, so `|V_q − V| ≤ GOAL_STEP` (half a step per axis),
//! which is the bound the model carries.

use model_bundle::{LayerArrays, ModelArrays, NetArrays, QuantizeError};
use monitor_core::{Geometry, SearchConfig};

use crate::robot::RobotKind;

/// Real value of one step of the quantized goal vector, in metres: the goal
/// vector spans ±0.3175 m, three times the longest lookahead.
pub const GOAL_STEP: f32 = 0.0025;
/// Policy gain `k`: the action saturates beyond about `2/k` metres.
pub const GAIN: f32 = 20.0;
/// Number of table keys.
pub const KEYS: usize = 64;
/// Smallest and largest key: twice the V error bound, and the largest V the
/// goal-vector range allows (`2 · 127 · GOAL_STEP`).
pub const KEY_RANGE: (f32, f32) = (2.0 * GOAL_STEP, 2.0 * 127.0 * GOAL_STEP);

/// The sweeping robot's exact model, for a workspace of half-width `workspace_bound`.
///
/// # Errors
/// Never in practice: the fixed multipliers are representable.
pub fn sweeping_model(workspace_bound: f32) -> Result<ModelArrays, QuantizeError> {
    let hidden =
        LayerArrays::new((2, 4), &[1, 0, -1, 0, 0, 1, 0, -1], &[0; 4], &[1.0], 1.0, Some(1.0))?;
    let sum = LayerArrays::new((4, 1), &[1, 1, 1, 1], &[0], &[GOAL_STEP], 1.0, None)?;
    let policy = LayerArrays::new((2, 2), &[1, 0, 0, 1], &[0, 0], &[GAIN * GOAL_STEP], 1.0, None)?;
    let g = RobotKind::Sweeping.geometry();
    let mut arrays = ModelArrays {
        lyapunov: NetArrays(vec![hidden, sum]),
        policy: NetArrays(vec![policy]),
        inv_step: Vec::new(),
        keys: Vec::new(),
        radii: Vec::new(),
        geometry: Geometry {
            robot_radius: g.robot_radius as f32,
            hazard_radius: g.hazard_radius as f32,
            safety_margin: 0.0,
            goal_tolerance: g.goal_tolerance as f32,
            workspace_bound,
        },
        v_error_bound: GOAL_STEP,
        lyapunov_form: Default::default(),
    };
    arrays.set_inv_step(&[1.0 / GOAL_STEP, 1.0 / GOAL_STEP]);
    arrays.set_table(&keys(), &keys());
    Ok(arrays)
}

/// Geometrically spaced keys over [`KEY_RANGE`]: fine where the robot squeezes
/// past hazards, coarse where it has room.
fn keys() -> Vec<f32> {
    let (lo, hi) = KEY_RANGE;
    let ratio = (hi / lo).powf(1.0 / (KEYS - 1) as f32);
    (0..KEYS).map(|i| lo * ratio.powi(i as i32)).collect()
}

/// The line search of REFERENCE.md for each robot: sweeping steps of 5 mm up
/// to 0.1 m, the others steps of 1 cm up to 0.49 m.
pub fn search_config(robot: RobotKind) -> SearchConfig {
    match robot {
        RobotKind::Sweeping => SearchConfig { step: 0.005, candidates: 20 },
        RobotKind::Point | RobotKind::Car => SearchConfig { step: 0.01, candidates: 49 },
    }
}

/// Planner clearance beyond robot and hazard radius that the exact sweeping
/// model needs: its smallest certificate is about 1 cm (the V error bound, the
/// first key and the robot's lag behind its sink), and a circle holds the
/// measured position, so a noisy reading widens it by the error. A path that
/// grazes the hazards by less leaves the monitor nothing to certify, and it
/// holds until the episode times out. Measured with `sim-harness eval --robot
/// sweeping --level 1 --episodes 100 --seed 0 --planner-margin M`, clean and
/// with `--position-noise 0.02 --v-rise-bounds 50 --no-circle-check`: reach
/// 0.76 / 0.20 at 0.01 m, 0.98 / 0.35 at 0.02 m, 0.98 / 0.84 at 0.04 m, 0.98 /
/// 0.91 at 0.05 m, 0.98 / 0.92 at 0.1 m (steps to reach 349, 288 and 274 clean
/// at 0.02, 0.05 and 0.1 m). 0.05 m, 2.5 σ of that noise, is the least margin
/// on the plateau; where a map has less, the planner falls back to its widest
/// passage ([`crate::episode::fallback_margins`]).
pub const SWEEPING_PLANNER_MARGIN: f64 = 0.05;
