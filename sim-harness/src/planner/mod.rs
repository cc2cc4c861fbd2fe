//! Path planners in the plane: RRT and RRT*, and the passage grid's path for the narrow
//! maps whose passage they miss (`passage_path`).
//!
//! The planner turns a [`Map`] into a [`Path`] of waypoints for the monitor to follow.
//! It is seeded and bounded: the same map, config and seed give the same path, and a
//! run that exhausts its iteration budget returns [`PlanError::NoPath`] instead of
//! retrying. Every edge is checked exactly against every hazard ([`FreeSpace`]).
//!
//! ```
//! use sim_harness::map::{Level, Map};
//! use sim_harness::planner::{Algorithm, PlannerConfig, plan};
//! use sim_harness::robot::RobotKind;
//!
//! let map = Map::generate(RobotKind::Point, Level::ONE, 7)?.map;
//! let config = PlannerConfig::for_map(&map, Algorithm::RrtStar);
//! let path = plan(&map, &config, 7)?;
//! assert_eq!(path.start(), map.start());
//! assert_eq!(path.goal(), map.goal());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod free_space;
mod grid;
pub(crate) mod passage_path;
mod path;
mod room;
mod rrt;
mod rrt_star;
mod search;
mod shortcut;
mod tree;

pub use error::PlanError;
pub use free_space::FreeSpace;
pub use path::Path;
pub use room::{EdgeCost, Preference, RoomCost};
pub use tree::{Node, Tree};

use crate::map::Map;
use crate::map::spec::body_clearance;
use search::Search;

/// Which planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// Rapidly-exploring random tree: the first path found.
    Rrt,
    /// RRT with choose-parent and rewiring, refined after the first path.
    RrtStar,
}

/// Planner settings. [`PlannerConfig::for_map`] gives the defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// Which planner.
    pub algorithm: Algorithm,
    /// Added to robot radius + hazard radius to make the clearance, in metres.
    pub margin: f64,
    /// Longest tree edge, so the longest path segment before shortcutting, in metres.
    pub step: f64,
    /// Samples drawn at most; one iteration is one sample.
    pub max_iterations: usize,
    /// RRT* only: iterations run after the first goal link, to shorten the path.
    pub refine_iterations: usize,
    /// Probability of sampling the goal instead of a uniform point; 0 as the authors did.
    pub goal_bias: f64,
    /// Random shortcut attempts on the final path; 0 leaves the tree's path as it is.
    pub shortcut_rounds: usize,
    /// The room the tree's edge cost prefers ([`Preference`]); `None`: edges cost their
    /// length.
    pub preference: Option<Preference>,
}

impl PlannerConfig {
    /// Defaults for `map`, all scaled to its robot's body clearance `c` = robot radius +
    /// hazard radius, so that every robot and level sees the same problem up to scale:
    ///
    /// - margin 0.1 robot radius, a little slack beyond the body so the robot can deviate;
    /// - step `c`: hazards are 1.8 `c` apart at the reference keepouts, so a longer step
    ///   would mostly hit hazards;
    /// - a budget of 50 samples per `c × c` cell of the box, and for RRT* 10 per cell of
    ///   refinement (level 3 has 16 times the cells of level 1);
    /// - no goal bias, no shortcutting and edges costing their length, as the authors
    ///   planned.
    pub fn for_map(map: &Map, algorithm: Algorithm) -> Self {
        let c = body_clearance(map.robot());
        let cells = (map.bounds().area() / (c * c)).ceil() as usize;
        PlannerConfig {
            algorithm,
            margin: 0.1 * map.robot().geometry().robot_radius,
            step: c,
            max_iterations: 50 * cells,
            refine_iterations: 10 * cells,
            goal_bias: 0.0,
            shortcut_rounds: 0,
            preference: None,
        }
    }

    /// The same config with `rounds` shortcut attempts.
    pub fn with_shortcuts(mut self, rounds: usize) -> Self {
        self.shortcut_rounds = rounds;
        self
    }

    fn check(&self) -> Result<(), PlanError> {
        let bad =
            |field, value, requirement| Err(PlanError::BadConfig { field, value, requirement });
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return bad("margin", self.margin, "finite and non-negative");
        }
        if !(self.step.is_finite() && self.step > 0.0) {
            return bad("step", self.step, "finite and positive");
        }
        if !(0.0..=1.0).contains(&self.goal_bias) {
            return bad("goal_bias", self.goal_bias, "a probability in [0, 1]");
        }
        if let Some(p) = self.preference {
            p.check()?;
        }
        Ok(())
    }
}

/// A planned path with the tree that found it.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Start, waypoints, goal; every segment free at the config's clearance.
    pub path: Path,
    /// The final search tree, rooted at the start.
    pub tree: Tree,
    /// How the search went.
    pub stats: PlanStats,
}

/// How a search went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStats {
    /// Iterations run.
    pub iterations: usize,
    /// The iteration at which a node first linked to the goal (0: the start did).
    pub first_solution: usize,
    /// Cost of the tree's path, before shortcutting: its length, or its length with the
    /// room toll of [`PlannerConfig::preference`].
    pub tree_cost: f64,
}

/// Plans a path on `map` from its start to its goal, seeded by `seed`.
///
/// # Errors
/// [`PlanError::NoPath`] when the budget runs out, [`PlanError::EndpointBlocked`] when
/// the start or goal is inside the clearance, [`PlanError::BadConfig`] for a bad setting.
pub fn plan(map: &Map, config: &PlannerConfig, seed: u64) -> Result<Path, PlanError> {
    plan_with_tree(map, config, seed).map(|plan| plan.path)
}

/// As [`plan`], also returning the tree and statistics.
///
/// # Errors
/// As [`plan`].
pub fn plan_with_tree(map: &Map, config: &PlannerConfig, seed: u64) -> Result<Plan, PlanError> {
    let search = Search::new(map, config, seed)?;
    match config.algorithm {
        Algorithm::Rrt => rrt::plan(search),
        Algorithm::RrtStar => rrt_star::plan(search),
    }
}
