//! The planner of last resort for a narrow map: the shortest path of the passage grid
//! ([`crate::map::passage`]) that keeps a margin, pulled tight.
//!
//! RRT\* samples a passage only a few millimetres wider than the clearance so rarely that
//! its budget runs out before it finds one, though the passage grid proves it there. The
//! grid's A\* ([`Grid::path_keeping`]) finds a path whenever the margin is at most the
//! passage's lower bound, and pulling it tight keeps every segment exactly checked, as
//! the sampling planners' are. Like an RRT\* path at the same margin, the pulled path
//! keeps only that margin at each bend, not just at the bottleneck.

use super::{FreeSpace, Path, PlanError};
use crate::map::passage::Grid;
use crate::map::{Map, Point};

/// The shortest path of `grid` over `map` that keeps `margin` beyond robot and hazard
/// radius, with each run of grid points replaced by the longest free segment from its
/// first.
///
/// # Errors
/// [`PlanError::BadConfig`] for a negative or non-finite margin;
/// [`PlanError::NoPassagePath`] when no grid path keeps `margin`: the passage is
/// narrower, an endpoint is within the clearance, or the margin is above the grid's cap.
pub(crate) fn plan(map: &Map, grid: &Grid<'_>, margin: f64) -> Result<Path, PlanError> {
    if !(margin.is_finite() && margin >= 0.0) {
        let requirement = "finite and non-negative";
        return Err(PlanError::BadConfig { field: "margin", value: margin, requirement });
    }
    let none = PlanError::NoPassagePath { margin };
    let points = grid.path_keeping(map.start(), map.goal(), margin).ok_or(none)?;
    pull_tight(&points, &FreeSpace::new(map, margin)).ok_or(none)
}

/// From each kept point, the farthest point of the run that a free segment reaches before
/// the first that none does; `None` if two neighbours are not joined by a free segment.
fn pull_tight(points: &[Point], free: &FreeSpace<'_>) -> Option<Path> {
    let mut kept = vec![*points.first()?];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut j = i + 1;
        if !free.segment_is_free(points[i], points[j]) {
            return None;
        }
        while j + 1 < points.len() && free.segment_is_free(points[i], points[j + 1]) {
            j += 1;
        }
        kept.push(points[j]);
        i = j;
    }
    Path::from_points(kept)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::passage::widest_passage;
    use crate::map::{Bounds, Level};
    use crate::robot::RobotKind;

    /// A wall across the map with one gap that keeps 0.25 m beyond robot + hazard radius.
    fn gap_map() -> Map {
        let wall = [0.75, 1.45, 2.0].iter().flat_map(|&y| [[0.0, y], [0.0, -y]]).collect();
        Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, 0.3], [1.8, -0.4], wall)
            .unwrap()
    }

    fn keeps(map: &Map, path: &[Point], margin: f64) -> bool {
        let free = FreeSpace::new(map, margin);
        path.windows(2).all(|w| free.segment_is_free(w[0], w[1]))
    }

    #[test]
    fn a_path_through_the_gap_keeps_the_margin_on_every_segment() {
        let map = gap_map();
        let path = plan(&map, &Grid::new(&map), 0.24).unwrap();
        assert_eq!((path.start(), path.goal()), (map.start(), map.goal()));
        assert!(keeps(&map, path.points(), 0.24));
        // Pulled tight: a bend before and after the gap, not one point per cell.
        assert!(path.points().len() <= 6, "{:?}", path.points());
    }

    #[test]
    fn no_path_is_wider_than_the_gap_and_no_margin_is_negative() {
        let map = gap_map();
        let grid = Grid::new(&map);
        assert_eq!(plan(&map, &grid, 0.26).unwrap_err(), PlanError::NoPassagePath { margin: 0.26 });
        assert!(matches!(plan(&map, &grid, -0.1), Err(PlanError::BadConfig { .. })));
        assert!(matches!(plan(&map, &grid, f64::NAN), Err(PlanError::BadConfig { .. })));
    }

    #[test]
    fn an_endpoint_within_the_clearance_has_no_path() {
        let map = Map::new(
            RobotKind::Point,
            None,
            Bounds::square(2.0),
            [-1.0, 0.0],
            [1.0, 0.0],
            vec![[1.0, 0.6]],
        )
        .unwrap();
        assert!(plan(&map, &Grid::new(&map), 0.0).is_ok());
        assert!(plan(&map, &Grid::new(&map), 0.2).is_err(), "the goal keeps 0.1 m only");
    }

    /// Every seeded map's own passage: the raw grid path keeps its rounded lower bound
    /// between every pair of neighbours, before any pulling.
    #[test]
    fn the_grid_path_keeps_the_rounded_passage_of_seeded_maps() {
        for seed in 0..12 {
            let map = Map::generate(RobotKind::Point, Level::ONE, seed).unwrap().map;
            let lower = widest_passage(&map).lower;
            let margin = (lower * 1000.0).floor() / 1000.0;
            if margin < 0.0 {
                continue;
            }
            let raw = Grid::new(&map).path_keeping(map.start(), map.goal(), margin);
            let raw = raw.unwrap_or_else(|| panic!("seed {seed}: no path at {margin}"));
            assert!(keeps(&map, &raw, margin), "seed {seed} at {margin}");
        }
    }

    #[test]
    fn a_blocked_step_between_neighbours_is_no_path() {
        let map = gap_map();
        let free = FreeSpace::new(&map, 0.0);
        assert!(pull_tight(&[[-1.0, 0.75], [1.0, 0.75]], &free).is_none());
        let open = pull_tight(&[[-1.0, 0.0], [-0.5, 0.0], [0.5, 0.0], [1.0, 0.0]], &free).unwrap();
        assert_eq!(open.points(), [[-1.0, 0.0], [1.0, 0.0]]);
    }
}
