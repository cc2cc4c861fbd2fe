//! Hazard maps: a box, a start, a goal and circular hazards.
//!
//! A [`Map`] is valid by construction: [`Map::new`], the generator and the file loader all
//! go through one validation ([`InvalidMap`]), so the planner and the simulator never see
//! a start inside a hazard or a non-finite coordinate.
//!
//! - [`spec`]: the paper's levels and the keepouts hazards are sampled with.
//! - [`generate`]: seeded rejection sampling of the hazards.
//! - [`file`](mod@file): TOML and JSON files for hand-built maps.
//! - [`geometry`]: the exact distances every collision check uses.
//!
//! ```
//! use sim_harness::map::{Level, Map};
//! use sim_harness::robot::RobotKind;
//!
//! let generated = Map::generate(RobotKind::Sweeping, Level::TWO, 3)?;
//! assert_eq!(generated.map.hazards().len(), 32);
//! // Rejected candidates are counted, never hidden.
//! println!("{} draws rejected", generated.report.rejected_draws);
//! let text = generated.map.to_toml_string();
//! assert_eq!(Map::from_toml_str(&text)?, generated.map);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod file;
pub mod generate;
pub mod geometry;
pub mod passage;
pub mod spec;
mod validate;

use serde::{Deserialize, Serialize};

use crate::robot::RobotKind;
pub use file::{MapFileError, MapFormat, MapParseError};
pub use generate::{GenerateError, Generated, GenerationReport};
pub use geometry::Point;
pub use spec::{Keepouts, Level, MapSpec, UnknownLevel};
pub use validate::{Endpoint, InvalidMap};

/// An axis-aligned box `[lower, upper]` in the plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// The lower-left corner ("lb" in REFERENCE.md).
    pub lower: Point,
    /// The upper-right corner ("ub").
    pub upper: Point,
}

impl Bounds {
    /// The square `[-half, half]²`.
    pub fn square(half: f64) -> Self {
        Bounds { lower: [-half, -half], upper: [half, half] }
    }

    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: Point) -> bool {
        (0..2).all(|i| self.lower[i] <= p[i] && p[i] <= self.upper[i])
    }

    /// Side lengths, x then y.
    pub fn size(&self) -> Point {
        geometry::sub(self.upper, self.lower)
    }

    /// Area of the box.
    pub fn area(&self) -> f64 {
        let [w, h] = self.size();
        w * h
    }

    /// The point at fractions `(u, v)` of the way from `lower` to `upper`.
    ///
    /// Samplers draw `u, v` uniformly in `[0, 1)`, so their points lie in the box.
    pub fn lerp(&self, u: f64, v: f64) -> Point {
        let [w, h] = self.size();
        [self.lower[0] + u * w, self.lower[1] + v * h]
    }
}

/// A hazard map. Every instance is valid (see [`InvalidMap`]).
///
/// Deserialising (TOML, JSON) runs the same validation as [`Map::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "validate::RawMap", into = "validate::RawMap")]
pub struct Map {
    robot: RobotKind,
    level: Option<Level>,
    description: Option<String>,
    bounds: Bounds,
    start: Point,
    goal: Point,
    hazard_radius: f64,
    hazards: Vec<Point>,
}

impl Map {
    /// A validated map for `robot`, with the hazard radius of the robot's geometry.
    ///
    /// `level` is `None` for hand-built maps.
    ///
    /// # Errors
    /// [`InvalidMap`] names the first problem found: a non-finite number, an empty box,
    /// a start or goal outside the box or inside a hazard, or a hazard outside the box.
    pub fn new(
        robot: RobotKind,
        level: Option<Level>,
        bounds: Bounds,
        start: Point,
        goal: Point,
        hazards: Vec<Point>,
    ) -> Result<Self, InvalidMap> {
        let hazard_radius = robot.geometry().hazard_radius;
        validate::RawMap {
            robot,
            level,
            description: None,
            lower: bounds.lower,
            upper: bounds.upper,
            start,
            goal,
            hazard_radius,
            hazards,
        }
        .try_into()
    }

    /// The same map with a free-text description, saved in its file.
    pub fn with_description(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    /// The robot the map was made for; its radius sets the planner's clearance.
    pub fn robot(&self) -> RobotKind {
        self.robot
    }

    /// The level, or `None` for a hand-built map.
    pub fn level(&self) -> Option<Level> {
        self.level
    }

    /// Free-text description, if the map has one.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The map box; hazard centres, start and goal lie inside it.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Where the robot starts.
    pub fn start(&self) -> Point {
        self.start
    }

    /// Where the robot must go.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Radius of every hazard circle.
    pub fn hazard_radius(&self) -> f64 {
        self.hazard_radius
    }

    /// Hazard centres.
    pub fn hazards(&self) -> &[Point] {
        &self.hazards
    }

    /// The hazard whose centre is nearest to `p`, and that distance; `None` without hazards.
    ///
    /// Ties go to the lower index.
    pub fn nearest_hazard(&self, p: Point) -> Option<(usize, f64)> {
        self.hazards.iter().map(|&h| geometry::distance(h, p)).enumerate().fold(
            None,
            |best, (i, d)| match best {
                Some((_, bd)) if bd <= d => best,
                _ => Some((i, d)),
            },
        )
    }

    /// Whether a robot centred at `p` collides: its centre lies strictly inside a hazard
    /// circle (REFERENCE.md's definition; the robot radius is the planner's business).
    pub fn in_collision(&self, p: Point) -> bool {
        self.nearest_hazard(p).is_some_and(|(_, d)| d < self.hazard_radius)
    }
}
