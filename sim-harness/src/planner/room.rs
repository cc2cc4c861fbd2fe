//! A path cost that prefers room: length, plus a toll on every stretch that keeps less
//! than a preferred margin from the hazards.
//!
//! The monitor certifies a sink only if its circle, at least as wide as the robot's reach
//! to it, clears every hazard, so the room along the path bounds how far ahead a sink can
//! go and hence how fast the robot moves. A shortest path grazes the hazards at the
//! planner's margin at every bend; one that pays for a shortfall keeps the preferred
//! margin wherever the map leaves room for it, and is as narrow as the map only where the
//! map is. The toll is a cost, not a constraint: every edge is still checked exactly at the
//! planner's margin ([`super::FreeSpace`]), so the margin field here may be coarse.

use super::PlanError;
use crate::map::{Map, Point, geometry};

/// How much room the planner prefers, and what a shortfall costs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preference {
    /// The margin beyond robot radius + hazard radius that costs no toll, metres.
    pub margin: f64,
    /// A metre of path that keeps no margin at all costs `1 + weight` metres; one at
    /// margin `m` below the preferred `p`, `1 + weight · (p − m) / p`.
    pub weight: f64,
}

impl Preference {
    /// Checks that both fields are finite and non-negative: a negative or NaN toll would
    /// make the tree's costs decrease along a branch, and rewiring could then close a
    /// cycle.
    ///
    /// # Errors
    /// [`PlanError::BadConfig`] naming the field.
    pub fn check(&self) -> Result<(), PlanError> {
        for (field, value) in
            [("preference.margin", self.margin), ("preference.weight", self.weight)]
        {
            if !(value.is_finite() && value >= 0.0) {
                let requirement = "finite and non-negative";
                return Err(PlanError::BadConfig { field, value, requirement });
            }
        }
        Ok(())
    }
}

/// Cells per body clearance of the margin field: 0.05 m for point and car. The field is
/// read at the nearest cell centre, so a toll is off by at most half a cell diagonal of
/// margin.
const CELLS_PER_CLEARANCE: f64 = 10.0;

/// The edge cost of a tree: its length, or its length with the room toll.
#[derive(Debug, Clone, Default)]
pub enum EdgeCost {
    /// The Euclidean length, as the authors planned.
    #[default]
    Length,
    /// The length plus the toll of a [`Preference`].
    Room(RoomCost),
}

impl EdgeCost {
    /// The cost of the edge `a`–`b`.
    pub fn of(&self, a: Point, b: Point) -> f64 {
        match self {
            EdgeCost::Length => geometry::distance(a, b),
            EdgeCost::Room(room) => room.edge(a, b),
        }
    }
}

/// The room toll of one map: its margin field, capped at the preferred margin.
#[derive(Debug, Clone)]
pub struct RoomCost {
    /// Each cell centre's margin, capped at `preference.margin`.
    margins: Vec<f32>,
    lower: Point,
    cell: f64,
    cols: usize,
    rows: usize,
    preference: Preference,
}

impl RoomCost {
    /// The toll of `preference` on `map`; a non-positive preferred margin takes no toll.
    pub fn new(map: &Map, preference: Preference) -> Self {
        let body = map.robot().geometry().robot_radius + map.hazard_radius();
        let cell = body / CELLS_PER_CLEARANCE;
        let [w, h] = map.bounds().size();
        // At most 2048 cells a side: the toll is a preference, it needs no finer field.
        let count = |len: f64| ((len / cell).ceil() as usize).clamp(1, 2047) + 1;
        let (cols, rows) = (count(w), count(h));
        let cap = preference.margin.max(0.0);
        let mut room = RoomCost {
            margins: vec![cap as f32; cols * rows],
            lower: map.bounds().lower,
            cell: (w / (cols - 1) as f64).max(h / (rows - 1) as f64),
            cols,
            rows,
            preference,
        };
        for &hazard in map.hazards() {
            room.lower_around(hazard, body, cap);
        }
        room
    }

    /// Lowers the cells that `hazard` is nearer than the cap.
    fn lower_around(&mut self, hazard: Point, body: f64, cap: f64) {
        let reach = body + cap;
        let span = |i: usize, n: usize| {
            let at = |x: f64| ((x - self.lower[i]) / self.cell).clamp(0.0, (n - 1) as f64);
            at(hazard[i] - reach).floor() as usize..=at(hazard[i] + reach).ceil() as usize
        };
        for r in span(1, self.rows) {
            for c in span(0, self.cols) {
                let centre =
                    [self.lower[0] + c as f64 * self.cell, self.lower[1] + r as f64 * self.cell];
                let margin = (geometry::distance(hazard, centre) - body) as f32;
                let slot = &mut self.margins[r * self.cols + c];
                *slot = slot.min(margin);
            }
        }
    }

    /// The capped margin at the cell centre nearest to `p` (points off the map read the
    /// nearest edge cell).
    fn margin(&self, p: Point) -> f64 {
        let index = |i: usize, n: usize| {
            (((p[i] - self.lower[i]) / self.cell).round().max(0.0) as usize).min(n - 1)
        };
        f64::from(self.margins[index(1, self.rows) * self.cols + index(0, self.cols)])
    }

    /// The length of `a`–`b` with its toll, by the midpoint rule over sub-segments of at
    /// most a cell.
    pub fn edge(&self, a: Point, b: Point) -> f64 {
        let length = geometry::distance(a, b);
        let Preference { margin: preferred, weight } = self.preference;
        if preferred <= 0.0 || weight <= 0.0 || length == 0.0 {
            return length;
        }
        let n = (length / self.cell).ceil().max(1.0);
        let shortfall: f64 = (0..n as usize)
            .map(|k| {
                let t = (k as f64 + 0.5) / n;
                let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                (preferred - self.margin(p)).clamp(0.0, preferred)
            })
            .sum();
        length * (1.0 + weight * shortfall / (n * preferred))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Bounds;
    use crate::robot::RobotKind;

    fn one_hazard() -> Map {
        let bounds = Bounds::square(2.0);
        Map::new(RobotKind::Point, None, bounds, [-1.8, 0.0], [1.8, 0.0], vec![[0.0, 0.0]]).unwrap()
    }

    const PREFER: Preference = Preference { margin: 0.3, weight: 10.0 };

    #[test]
    fn an_edge_with_room_costs_its_length() {
        let room = RoomCost::new(&one_hazard(), PREFER);
        // 1.2 m from the hazard: 0.7 m beyond the body clearance of 0.5 m.
        let (a, b) = ([-1.0, 1.2], [1.0, 1.2]);
        assert!((room.edge(a, b) - 2.0).abs() < 1e-12);
        assert_eq!(EdgeCost::Length.of(a, b), 2.0);
    }

    #[test]
    fn a_narrow_edge_pays_the_toll_of_its_shortfall() {
        let room = RoomCost::new(&one_hazard(), PREFER);
        // A short edge 0.6 m from the hazard keeps a margin of about 0.1 m: a shortfall of
        // two thirds of the preference, so about 1 + 10 · 2/3 times its length.
        let (a, b) = ([-0.01, 0.6], [0.01, 0.6]);
        let ratio = room.edge(a, b) / 0.02;
        assert!((ratio - (1.0 + 10.0 * 2.0 / 3.0)).abs() < 0.8, "{ratio}");
        // Nearer costs more, and a path through the body clearance pays the full toll.
        assert!(room.edge([-0.01, 0.55], [0.01, 0.55]) > room.edge(a, b));
        assert!((room.edge([-0.01, 0.3], [0.01, 0.3]) / 0.02 - 11.0).abs() < 1e-9);
    }

    #[test]
    fn no_preference_takes_no_toll() {
        let off = RoomCost::new(&one_hazard(), Preference { margin: 0.0, weight: 10.0 });
        assert_eq!(off.edge([-0.5, 0.6], [0.5, 0.6]), 1.0);
    }
}
