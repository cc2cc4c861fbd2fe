//! The planner of last resort for a narrow map: the shortest grid path through its widest
//! passage, pulled tight.
//!
//! RRT\* samples a passage only a few millimetres wider than the clearance so rarely that
//! its budget runs out before it finds one, though [`crate::map::passage`] proves the
//! passage there. The passage grid's A\* ([`Grid::corridor`]) finds such a path whenever
//! the margin is at most the passage's lower bound; pulling it tight keeps every segment
//! exactly checked, as the sampling planners' are.

use super::{FreeSpace, Path, PlanError};
use crate::map::passage::Grid;
use crate::map::{Map, Point};

/// The shortest path of `grid` over `map` that keeps `margin` beyond robot and hazard
/// radius, with each run of grid points replaced by the longest free segment from its
/// first.
///
/// # Errors
/// [`PlanError::NoCorridor`] when no grid path keeps `margin`, or a segment to the start
/// or goal does not (an endpoint within the clearance).
pub(crate) fn plan(map: &Map, grid: &Grid<'_>, margin: f64) -> Result<Path, PlanError> {
    let no_corridor = PlanError::NoCorridor { margin };
    let points = grid.corridor(map.start(), map.goal(), margin).ok_or(no_corridor)?;
    pull_tight(&points, &FreeSpace::new(map, margin)).ok_or(no_corridor)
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
    use crate::map::Bounds;
    use crate::robot::RobotKind;

    /// A wall across the map with one gap that keeps 0.25 m beyond robot + hazard radius.
    fn gap_map() -> Map {
        let wall = [0.75, 1.45, 2.0].iter().flat_map(|&y| [[0.0, y], [0.0, -y]]).collect();
        Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, 0.3], [1.8, -0.4], wall)
            .unwrap()
    }

    #[test]
    fn a_path_through_the_gap_keeps_the_margin_on_every_segment() {
        let map = gap_map();
        let grid = Grid::new(&map);
        let path = plan(&map, &grid, 0.24).unwrap();
        assert_eq!((path.start(), path.goal()), (map.start(), map.goal()));
        let free = FreeSpace::new(&map, 0.24);
        assert!(path.segments().all(|(a, b)| free.segment_is_free(a, b)));
        // Pulled tight: a bend before and after the gap, not one point per cell.
        assert!(path.points().len() <= 6, "{:?}", path.points());
    }

    #[test]
    fn no_path_is_wider_than_the_gap() {
        let map = gap_map();
        let grid = Grid::new(&map);
        assert_eq!(plan(&map, &grid, 0.26).unwrap_err(), PlanError::NoCorridor { margin: 0.26 });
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
