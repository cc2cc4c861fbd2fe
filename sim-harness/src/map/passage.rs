//! The widest passage of a map: the largest margin, beyond robot radius + hazard radius,
//! that some path from the start to the goal keeps from every hazard centre.
//!
//! It tells how hard a map is for the monitor: a sink is certified only when its circle, at
//! least the table's smallest radius, clears every hazard by the body clearance, so a
//! passage narrower than that radius is crossed only from the rim of a circle centred
//! beyond it. The planner falls back to it where the preferred margin finds no path, and
//! the per-episode CSV records it (`results/table1.md` gives the reach by passage).
//!
//! The search is a widest-path (maximin) Dijkstra over the cell centres of a grid,
//! 8-connected, inside the map box. Clearance is 1-Lipschitz in the position, so the true
//! value lies within `h/√2` of the grid's for a cell side `h` (every point of a grid edge,
//! and every point of any path, is that close to a visited centre): [`Passage`] gives both
//! sides of that interval. Margins are capped at [`CAP_PER_CLEARANCE`] body clearances,
//! which lets each hazard write only the cells it can lower. No library offers a maximin
//! search on a clearance field; the heap-based one below is a dozen lines.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::{Map, Point, geometry};

/// Cells per body clearance: 0.01 m for point and car, 5 mm for sweeping, so the
/// interval of a [`Passage`] is 1.4 % of the body clearance wide on each side (on maps
/// up to 4096 cells a side, 41 m for the point; a larger map gets wider cells).
pub const CELLS_PER_CLEARANCE: f64 = 50.0;

/// The largest margin measured, in body clearances (1 m for point and car): a passage that
/// wide is open space to every use here.
pub const CAP_PER_CLEARANCE: f64 = 2.0;

/// The widest passage's margin beyond the body clearance, in metres, as an interval. Both
/// bounds are of the margin capped at [`CAP_PER_CLEARANCE`] body clearances: a wider
/// passage reads as the cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passage {
    /// A path keeping at least this margin exists (the grid's path, edges included, and
    /// the segments from start and goal to their nearest centres).
    pub lower: f64,
    /// No path keeps more.
    pub upper: f64,
}

/// The widest passage of `map` at [`CELLS_PER_CLEARANCE`].
pub fn widest_passage(map: &Map) -> Passage {
    Grid::new(map).widest(map.start(), map.goal())
}

/// The margin of every centre of a grid over the map box.
pub(crate) struct Grid<'a> {
    /// Each centre's margin beyond the body clearance, capped.
    margins: Vec<f64>,
    body: f64,
    hazards: &'a [Point],
    lower: Point,
    step: [f64; 2],
    cols: usize,
    rows: usize,
}

/// A heap entry; the largest `key` pops first: the bottleneck of the best path found to
/// `cell` for the widest path, the negated estimate of the length through it for the
/// shortest.
#[derive(PartialEq)]
struct Entry {
    key: f64,
    cell: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.total_cmp(&other.key).then(other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<'a> Grid<'a> {
    /// The grid of `map` at [`CELLS_PER_CLEARANCE`].
    pub(crate) fn new(map: &'a Map) -> Self {
        let body = map.robot().geometry().robot_radius + map.hazard_radius();
        Self::with_cell(map, body / CELLS_PER_CLEARANCE)
    }

    fn with_cell(map: &'a Map, cell: f64) -> Self {
        let body = map.robot().geometry().robot_radius + map.hazard_radius();
        let [w, h] = map.bounds().size();
        // At most 4096 centres a side, so a tiny cell on a big map stays bounded.
        let count = |len: f64| ((len / cell).ceil() as usize).clamp(1, 4095) + 1;
        let (cols, rows) = (count(w), count(h));
        let mut grid = Grid {
            margins: vec![CAP_PER_CLEARANCE * body; cols * rows],
            body,
            hazards: map.hazards(),
            lower: map.bounds().lower,
            step: [w / (cols - 1) as f64, h / (rows - 1) as f64],
            cols,
            rows,
        };
        for &hazard in map.hazards() {
            grid.lower_around(hazard);
        }
        grid
    }

    /// Lowers the margins of the centres that `hazard` is nearer than the cap.
    fn lower_around(&mut self, hazard: Point) {
        let reach = (1.0 + CAP_PER_CLEARANCE) * self.body;
        let span = |i: usize, n: usize| {
            let at = |x: f64| ((x - self.lower[i]) / self.step[i]).clamp(0.0, (n - 1) as f64);
            at(hazard[i] - reach).floor() as usize..=at(hazard[i] + reach).ceil() as usize
        };
        let (cols, rows) = (span(0, self.cols), span(1, self.rows));
        for r in rows {
            for c in cols.clone() {
                let cell = r * self.cols + c;
                let margin = geometry::distance(hazard, self.centre(cell)) - self.body;
                self.margins[cell] = self.margins[cell].min(margin);
            }
        }
    }

    /// The capped margin of any point, exactly.
    pub(crate) fn margin(&self, p: Point) -> f64 {
        let nearest =
            self.hazards.iter().map(|&h| geometry::distance(h, p)).fold(f64::INFINITY, f64::min);
        (nearest - self.body).min(CAP_PER_CLEARANCE * self.body)
    }

    fn centre(&self, cell: usize) -> Point {
        let (c, r) = (cell % self.cols, cell / self.cols);
        [self.lower[0] + c as f64 * self.step[0], self.lower[1] + r as f64 * self.step[1]]
    }

    fn cell_of(&self, p: Point) -> usize {
        let index = |i: usize, n: usize| {
            (((p[i] - self.lower[i]) / self.step[i]).round().max(0.0) as usize).min(n - 1)
        };
        index(1, self.rows) * self.cols + index(0, self.cols)
    }

    fn neighbours(&self, cell: usize) -> impl Iterator<Item = usize> + '_ {
        let (c, r) = ((cell % self.cols) as isize, (cell / self.cols) as isize);
        (-1..=1).flat_map(move |dr| (-1..=1).map(move |dc| (c + dc, r + dr))).filter_map(
            move |(c, r)| {
                let inside =
                    (0..self.cols as isize).contains(&c) && (0..self.rows as isize).contains(&r);
                inside.then(|| r as usize * self.cols + c as usize)
            },
        )
    }

    /// Half the diagonal of a cell: how far any point is from its nearest centre.
    pub(crate) fn slack(&self) -> f64 {
        0.5 * self.step[0].hypot(self.step[1])
    }

    /// The widest passage from `start` to `goal`.
    pub(crate) fn widest(&self, start: Point, goal: Point) -> Passage {
        let ends = self.margin(start).min(self.margin(goal));
        let grid = self.bottleneck(self.cell_of(start), self.cell_of(goal));
        let slack = self.slack();
        Passage { lower: grid - slack, upper: (grid + slack).min(ends) }
    }

    /// The maximin margin of a grid path from `from` to `to`.
    fn bottleneck(&self, from: usize, to: usize) -> f64 {
        let mut best = vec![f64::NEG_INFINITY; self.cols * self.rows];
        let mut heap = BinaryHeap::new();
        best[from] = self.margins[from];
        heap.push(Entry { key: best[from], cell: from });
        while let Some(Entry { key: width, cell }) = heap.pop() {
            if cell == to {
                return width;
            }
            if width < best[cell] {
                continue;
            }
            for next in self.neighbours(cell) {
                let through = width.min(self.margins[next]);
                if through > best[next] {
                    best[next] = through;
                    heap.push(Entry { key: through, cell: next });
                }
            }
        }
        // Unreachable: the 8-connected grid is connected, so the search always pops `to`.
        f64::NEG_INFINITY
    }

    /// The shortest 8-connected path of centres from `start`'s to `goal`'s on which every
    /// centre keeps `margin` plus the slack, so that every point of the polyline between
    /// them keeps `margin` (the argument of [`Passage::lower`]); `None` if there is none.
    /// A margin within a nanometre of the bound counts as kept, so that the passage's lower
    /// bound, rounded, still finds its own path.
    #[cfg(test)]
    pub(crate) fn path_keeping(
        &self,
        start: Point,
        goal: Point,
        margin: f64,
    ) -> Option<Vec<Point>> {
        self.cheapest(start, goal, margin, |_| 1.0)
    }

    /// The cheapest path of centres that keep `margin` (as `path_keeping` does), where each
    /// step into a centre whose margin falls short of `preferred` plus the slack costs its
    /// length times `1 + weight · shortfall / (preferred + slack)`, at most `1 + weight`
    /// (the room toll of [`crate::planner::Preference`], per centre): the path keeps the preferred margin
    /// wherever the map leaves room for it, and stays short where it does not, so a narrow
    /// passage is crossed where it is, not followed. A preference at or below `margin`
    /// takes no toll.
    pub(crate) fn path_preferring(
        &self,
        start: Point,
        goal: Point,
        margin: f64,
        preferred: f64,
        weight: f64,
    ) -> Option<Vec<Point>> {
        let need = preferred + self.slack();
        let toll =
            |cell: usize| 1.0 + weight * ((need - self.margins[cell]).max(0.0) / need).min(1.0);
        self.cheapest(start, goal, margin, toll)
    }

    /// A\* over the centres that keep `margin` plus the slack, each step costing its length
    /// times `factor` (at least 1) of the centre it enters; the straight-line distance
    /// never overestimates such a cost.
    fn cheapest(
        &self,
        start: Point,
        goal: Point,
        margin: f64,
        factor: impl Fn(usize) -> f64,
    ) -> Option<Vec<Point>> {
        let need = margin + self.slack() - 1e-9;
        let open = |cell: usize| self.margins[cell] >= need;
        let (from, to) = (self.cell_of(start), self.cell_of(goal));
        let target = self.centre(to);
        let priority =
            |cell: usize, cost: f64| -(cost + geometry::distance(self.centre(cell), target));
        let mut cost = vec![f64::INFINITY; self.margins.len()];
        let mut parent = vec![u32::MAX; self.margins.len()];
        let mut closed = vec![false; self.margins.len()];
        let mut heap = BinaryHeap::new();
        if open(from) {
            cost[from] = 0.0;
            heap.push(Entry { key: priority(from, 0.0), cell: from });
        }
        while let Some(Entry { cell, .. }) = heap.pop() {
            if cell == to {
                return Some(self.polyline(&parent, start, to, goal));
            }
            if std::mem::replace(&mut closed[cell], true) {
                continue;
            }
            for next in self.neighbours(cell).filter(|&n| open(n) && !closed[n]) {
                let length = geometry::distance(self.centre(cell), self.centre(next));
                let through = cost[cell] + length * factor(next);
                if through < cost[next] {
                    // At most 4096² centres, so every index fits in u32.
                    (cost[next], parent[next]) = (through, cell as u32);
                    heap.push(Entry { key: priority(next, through), cell: next });
                }
            }
        }
        None
    }

    /// `start`, the centres from the search's first to `to` by `parent`, and `goal`.
    fn polyline(&self, parent: &[u32], start: Point, to: usize, goal: Point) -> Vec<Point> {
        let (mut cells, mut cell) = (vec![to], to);
        while parent[cell] != u32::MAX {
            cell = parent[cell] as usize;
            cells.push(cell);
        }
        let centres = cells.iter().rev().map(|&c| self.centre(c));
        std::iter::once(start).chain(centres).chain(std::iter::once(goal)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Bounds;
    use crate::robot::RobotKind;

    fn map(bounds: Bounds, hazards: Vec<Point>) -> Map {
        let (start, goal) = ([bounds.lower[0] + 0.2, 0.0], [bounds.upper[0] - 0.2, 0.0]);
        Map::new(RobotKind::Point, None, bounds, start, goal, hazards).unwrap()
    }

    fn square(hazards: Vec<Point>) -> Map {
        map(Bounds::square(2.0), hazards)
    }

    /// A box whose cells are not square and whose hazards lie off the grid lines.
    fn uneven() -> Map {
        let bounds = Bounds { lower: [-2.013, -1.37], upper: [2.2, 1.411] };
        let hazards = vec![[0.013, 0.707], [0.021, -0.733], [-1.2, 1.3], [1.1, -0.05]];
        map(bounds, hazards)
    }

    #[test]
    fn a_gap_is_bracketed_by_the_cell_half_diagonal() {
        // A wall of hazards 0.7 m apart, but 1.4 m across the straight line: that gap keeps
        // 0.7 − 0.5 = 0.2 m.
        let wall = [0.7, 1.4, 2.0].iter().flat_map(|&y| [[0.0, y], [0.0, -y]]).collect();
        let m = square(wall);
        let grid = Grid::new(&m);
        let p = grid.widest([-1.8, 0.0], [1.8, 0.0]);
        assert!(p.lower <= 0.2 && 0.2 <= p.upper, "{p:?}");
        assert!(p.upper - p.lower <= 2.0 * grid.slack() + 1e-12, "{p:?}");
    }

    #[test]
    fn every_centre_holds_its_exact_capped_margin() {
        let m = uneven();
        let grid = Grid::new(&m);
        assert!((grid.step[0] - grid.step[1]).abs() > 1e-6, "cells should not be square");
        for cell in 0..grid.margins.len() {
            let exact = grid.margin(grid.centre(cell));
            assert!((grid.margins[cell] - exact).abs() < 1e-12, "cell {cell}");
        }
    }

    #[test]
    fn a_finer_grid_overlaps_the_bracket_of_a_coarser_one() {
        let m = uneven();
        let coarse = Grid::new(&m).widest(m.start(), m.goal());
        let fine = Grid::with_cell(&m, 0.5 / CELLS_PER_CLEARANCE / 4.0).widest(m.start(), m.goal());
        // Both bracket the same true passage, so they overlap, and the finer is narrower.
        assert!(fine.lower <= coarse.upper && coarse.lower <= fine.upper, "{coarse:?} {fine:?}");
        assert!(fine.upper - fine.lower < 0.5 * (coarse.upper - coarse.lower), "{fine:?}");
    }

    #[test]
    fn a_wall_of_hazards_closes_the_map() {
        let wall = (-5..=5).map(|i| [0.0, 0.4 * f64::from(i)]).collect();
        let p = widest_passage(&square(wall));
        assert!(p.upper < 0.0, "{p:?}");
    }

    #[test]
    fn an_empty_map_is_as_wide_as_the_cap() {
        let p = widest_passage(&square(vec![]));
        assert!((p.upper - CAP_PER_CLEARANCE * 0.5).abs() < 1e-12, "{p:?}");
    }
}
