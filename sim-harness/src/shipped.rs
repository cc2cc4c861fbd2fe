//! The models that ship in the repository's `models/` folder, and loading a
//! bundle for the robot and the map it is to drive.
//!
//! A bundle carries the robot's geometry, including the workspace bound that
//! the monitor rejects positions and hazards beyond. Loading checks both
//! against the run before any episode starts, so that a wrong file is one
//! clear error instead of a run of faulting episodes.

use std::path::{Path, PathBuf};

use model_bundle::{FileError, OwnedBundle};
use monitor_core::RobotId;

use crate::planner::Preference;
use crate::robot::RobotKind;

/// The repository's `models/` folder.
pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// The shipped bundle of `robot`: `models/<robot>.mfnl`.
pub fn default_bundle(robot: RobotKind) -> PathBuf {
    models_dir().join(format!("{}.mfnl", robot.name()))
}

/// Preferred planner clearance for the shipped model of `robot`, beyond robot
/// and hazard radius, metres (the planner falls back to less where a map
/// leaves no such path: [`crate::episode::fallback_margins`]).
///
/// Point and car: the trained models' smallest useful circle is about 0.2 m
/// (`results/certify-point.md`: the first keys' radii, plus the ≈ 0.1 m the
/// policy hovers around a held sink), so a path with less clearance makes the
/// monitor hold there. Measured on the shipped point model with `sim-harness
/// eval --robot point --level L --episodes 100 --seed 0 --planner-margin M`:
/// reach 0.29 / 0.59 / 0.70 at M = 0.12 / 0.15 / 0.2 on level 1 (0.67 / 0.83 /
/// 0.83 on level 2), and 0.70 (0.83) for every M from 0.2 to 0.6, the maps that
/// lack the margin taking their widest passage instead.
pub fn planner_margin(robot: RobotKind) -> f64 {
    match robot {
        RobotKind::Sweeping => crate::analytic::SWEEPING_PLANNER_MARGIN,
        RobotKind::Point | RobotKind::Car => 0.2,
    }
}

/// The room the monitor's paths prefer beyond [`planner_margin`]: a margin of half a body
/// clearance (the body clearance is robot radius + hazard radius, so the margin is 0.25 m
/// for point and car and 0.125 m for the sweeping robot), at the toll weight [`ROOM_WEIGHT`] ([`crate::planner::RoomCost`]).
/// The shortest path grazes the hazards at the planner margin at every bend, where the
/// monitor's circles, and with them its sinks' lead and the robot's speed, shrink to that
/// margin; level-1 maps that time out are mostly such crawls. `results/planner-room.md`
/// has the runs, with and without (`--planner-room 0`).
pub fn planner_room(robot: RobotKind) -> Preference {
    let body = robot.geometry().robot_radius + robot.geometry().hazard_radius;
    Preference { margin: 0.5 * body, weight: ROOM_WEIGHT }
}

/// The room of a command line's `--planner-room M`: [`planner_room`] without one, none at
/// 0 (the shortest path), else `M` metres at [`ROOM_WEIGHT`].
pub fn planner_room_arg(robot: RobotKind, margin: Option<f64>) -> Option<Preference> {
    match margin {
        None => Some(planner_room(robot)),
        Some(m) if m > 0.0 => Some(Preference { margin: m, weight: ROOM_WEIGHT }),
        Some(_) => None,
    }
}

/// The toll weight of [`planner_room`]: a metre of path that keeps no margin costs 11.
pub const ROOM_WEIGHT: f64 = 10.0;

/// The bundle's name for `robot`.
pub fn robot_id(robot: RobotKind) -> RobotId {
    match robot {
        RobotKind::Sweeping => RobotId::Sweeping,
        RobotKind::Point => RobotId::Point,
        RobotKind::Car => RobotId::Car,
    }
}

/// A bundle that cannot drive the requested run.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file is missing, unreadable or rejected by the decoder.
    #[error(transparent)]
    File(#[from] FileError),
    /// The bundle drives another robot.
    #[error("{path}: the model is for the {found} robot, not {wanted}")]
    WrongRobot {
        /// The bundle file.
        path: PathBuf,
        /// The robot of the bundle.
        found: RobotId,
        /// The robot of the run.
        wanted: RobotKind,
    },
    /// The map reaches beyond the model's workspace bound.
    #[error(
        "{path}: the model's workspace bound {bound} m does not cover the map (half extent {needed} m)"
    )]
    WorkspaceTooSmall {
        /// The bundle file.
        path: PathBuf,
        /// The model's bound.
        bound: f32,
        /// The map's largest coordinate.
        needed: f64,
    },
}

/// Reads the bundle at `path` for `robot` on a map whose coordinates stay
/// within `half_extent` of the origin.
///
/// # Errors
/// [`LoadError`] when the file does not decode, is for another robot, or its
/// workspace bound is smaller than the map.
pub fn load(path: &Path, robot: RobotKind, half_extent: f64) -> Result<OwnedBundle, LoadError> {
    let bundle = OwnedBundle::read(path)?;
    if bundle.robot != robot_id(robot) {
        return Err(LoadError::WrongRobot {
            path: path.to_owned(),
            found: bundle.robot,
            wanted: robot,
        });
    }
    let bound = bundle.arrays.geometry.workspace_bound;
    if f64::from(bound) < half_extent {
        return Err(LoadError::WorkspaceTooSmall {
            path: path.to_owned(),
            bound,
            needed: half_extent,
        });
    }
    Ok(bundle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_room_scales_with_the_body_and_the_argument_overrides_it() {
        let point = planner_room(RobotKind::Point);
        assert!((point.margin - 0.25).abs() < 1e-12 && point.weight == ROOM_WEIGHT);
        assert!((planner_room(RobotKind::Sweeping).margin - 0.125).abs() < 1e-12);
        assert_eq!(planner_room_arg(RobotKind::Car, None), Some(planner_room(RobotKind::Car)));
        assert_eq!(planner_room_arg(RobotKind::Car, Some(0.0)), None);
        let asked = planner_room_arg(RobotKind::Car, Some(0.4)).unwrap();
        assert_eq!((asked.margin, asked.weight), (0.4, ROOM_WEIGHT));
    }
}
