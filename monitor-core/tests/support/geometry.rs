//! The robots' geometries, the one source for monitor-core's fixtures and the
//! firmware's generated model (`tests/firmware_codegen.rs` includes this file
//! with `#[path]`). Only `monitor_core` is used, so either crate can include it.
#![allow(dead_code)]

use monitor_core::Geometry;

/// The point robot's geometry in a ±10 m workspace.
pub fn point_geometry() -> Geometry {
    Geometry {
        robot_radius: 0.3,
        hazard_radius: 0.2,
        safety_margin: 0.0,
        goal_tolerance: 0.3,
        workspace_bound: 10.0,
    }
}

/// The sweeping robot's geometry in a ±4 m workspace.
pub fn sweeping_geometry() -> Geometry {
    Geometry {
        robot_radius: 0.1,
        hazard_radius: 0.15,
        safety_margin: 0.0,
        goal_tolerance: 0.1,
        workspace_bound: 4.0,
    }
}
