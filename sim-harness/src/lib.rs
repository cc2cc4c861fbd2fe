//! Simulated robots, hazard maps, the path planner and the closed control loop
//! that mirrors the target hardware. Every result of the project is measured here.
//!
//! The data flow of one episode: [`map`] draws a seeded hazard map, [`planner`]
//! plans a path through it, [`board`] runs the [`robot`] and monitor-core's
//! monitor once per control period, [`episode`] applies the paper's episode
//! rules, and [`metrics`] and [`trace`] record what happened.

pub mod analytic;
pub mod baseline;
pub mod board;
pub mod episode;
pub mod estimator;
pub mod evaluation;
pub mod map;
pub mod metrics;
pub mod planner;
pub mod plot;
pub mod robot;
pub mod shipped;
pub mod trace;
