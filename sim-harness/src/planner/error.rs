//! Why planning failed.

use crate::map::Endpoint;

use super::Algorithm;

/// Why no path was returned. The planner never retries on its own.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The iteration budget ran out before the tree reached the goal.
    #[error(
        "{algorithm:?}: no path within the budget of {iterations} iterations ({nodes} tree nodes)"
    )]
    NoPath {
        /// Which planner.
        algorithm: Algorithm,
        /// Iterations run, equal to the budget.
        iterations: usize,
        /// Size of the tree when it stopped.
        nodes: usize,
    },
    /// The start or the goal is closer to a hazard than the clearance.
    #[error("{endpoint} is {distance} from hazard {hazard}, inside the clearance {clearance}")]
    EndpointBlocked {
        /// Start or goal.
        endpoint: Endpoint,
        /// Index of the hazard.
        hazard: usize,
        /// Centre distance from the endpoint to the hazard.
        distance: f64,
        /// Robot radius + hazard radius + margin.
        clearance: f64,
    },
    /// A configuration value is out of its range.
    #[error("planner setting {field} = {value} is invalid: {requirement}")]
    BadConfig {
        /// Which setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// No path of the passage grid keeps the margin ([`crate::map::passage`]): the map's
    /// widest passage is narrower, an endpoint is within the clearance, or the margin is
    /// above the grid's cap.
    #[error("no path of the passage grid keeps {margin} m beyond robot and hazard radius")]
    NoPassagePath {
        /// The margin asked for, metres.
        margin: f64,
    },
}
