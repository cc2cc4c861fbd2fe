//! The planner of last resort for a narrow map: the cheapest path of the passage grid
//! ([`crate::map::passage`]) that keeps a margin, pulled tight.
//!
//! RRT\* samples a passage only a few millimetres wider than the clearance so rarely that
//! its budget runs out before it finds one, though the passage grid proves it there. The
//! grid's A\* ([`Grid::path_preferring`]) finds a path whenever the margin is at most the
//! passage's lower bound, and pulling it tight keeps every segment exactly checked, as
//! the sampling planners' are. With a room preference each grid step pays a toll like
//! the sampling planners' edges ([`crate::planner::RoomCost`]), per centre entered, so the
//! grid path keeps the preferred margin wherever the map has it; pulling tight then holds
//! each segment to the narrowest margin of the grid points it replaces.

use super::{FreeSpace, Path, PlanError, Preference};
use crate::map::passage::Grid;
use crate::map::{Map, Point};

/// A path of `grid` over `map` that keeps `margin` beyond robot and hazard radius
/// everywhere and the room of `preference` wherever the map leaves it
/// ([`Grid::path_preferring`]), pulled tight without narrowing: a run of grid points is
/// replaced by a segment only where that segment keeps the margin of the narrowest point it
/// replaces (up to the preferred margin, less the grid's slack). Without a preference
/// (or one at most `margin`) it is the shortest grid path, pulled tight at `margin`, which
/// grazes the hazards at that margin at every bend.
///
/// # Errors
/// [`PlanError::BadConfig`] for a negative or non-finite margin or a bad preference
/// ([`Preference::check`]);
/// [`PlanError::NoPassagePath`] when no grid path keeps `margin`: the passage is
/// narrower, an endpoint is within the clearance, or the margin is above the grid's cap.
pub(crate) fn plan(
    map: &Map,
    grid: &Grid<'_>,
    margin: f64,
    preference: Option<Preference>,
) -> Result<Path, PlanError> {
    check_margin(margin)?;
    if let Some(p) = preference {
        p.check()?;
    }
    let none = PlanError::NoPassagePath { margin };
    let Preference { margin: preferred, weight } =
        preference.unwrap_or(Preference { margin, weight: 0.0 });
    let (start, goal) = (map.start(), map.goal());
    let points = grid.path_preferring(start, goal, margin, preferred, weight).ok_or(none)?;
    let margins: Vec<f64> = points.iter().map(|&p| grid.margin(p)).collect();
    let slack = grid.slack();
    let kept = |i: usize, j: usize| {
        let narrowest = margins[i..=j].iter().copied().fold(f64::INFINITY, f64::min);
        margin.max(preferred.min(narrowest - slack))
    };
    pull_tight(&points, map, kept).ok_or(none)
}

fn check_margin(margin: f64) -> Result<(), PlanError> {
    if margin.is_finite() && margin >= 0.0 {
        return Ok(());
    }
    let requirement = "finite and non-negative";
    Err(PlanError::BadConfig { field: "margin", value: margin, requirement })
}

/// From each kept point `i`, the farthest point `j` of the run that a segment free at the
/// margin `keep(i, j)` reaches before the first that none does; `None` if two neighbours
/// are not joined by such a segment.
fn pull_tight(points: &[Point], map: &Map, keep: impl Fn(usize, usize) -> f64) -> Option<Path> {
    let free =
        |i: usize, j: usize| FreeSpace::new(map, keep(i, j)).segment_is_free(points[i], points[j]);
    let mut kept = vec![*points.first()?];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut j = i + 1;
        if !free(i, j) {
            return None;
        }
        while j + 1 < points.len() && free(i, j + 1) {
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
        let path = plan(&map, &Grid::new(&map), 0.24, None).unwrap();
        assert_eq!((path.start(), path.goal()), (map.start(), map.goal()));
        assert!(keeps(&map, path.points(), 0.24));
        // Pulled tight: a bend before and after the gap, not one point per cell.
        assert!(path.points().len() <= 6, "{:?}", path.points());
    }

    /// Through the one gap, a preferred margin wider than the gap keeps what the gap has,
    /// and the path still keeps the asked margin everywhere.
    #[test]
    fn a_preferred_path_keeps_the_room_of_the_gap() {
        let map = gap_map();
        let prefer = Some(Preference { margin: 0.4, weight: 10.0 });
        let path = plan(&map, &Grid::new(&map), 0.1, prefer).unwrap();
        assert!(keeps(&map, path.points(), 0.1));
        assert!(keeps(&map, path.points(), 0.2), "the gap keeps 0.25 m: {:?}", path.points());
        let bad = Some(Preference { margin: 0.4, weight: f64::NAN });
        assert!(matches!(plan(&map, &Grid::new(&map), 0.1, bad), Err(PlanError::BadConfig { .. })));
    }

    #[test]
    fn no_path_is_wider_than_the_gap_and_no_margin_is_negative() {
        let map = gap_map();
        let grid = Grid::new(&map);
        assert_eq!(
            plan(&map, &grid, 0.26, None).unwrap_err(),
            PlanError::NoPassagePath { margin: 0.26 }
        );
        assert!(matches!(plan(&map, &grid, -0.1, None), Err(PlanError::BadConfig { .. })));
        assert!(matches!(plan(&map, &grid, f64::NAN, None), Err(PlanError::BadConfig { .. })));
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
        assert!(plan(&map, &Grid::new(&map), 0.0, None).is_ok());
        assert!(plan(&map, &Grid::new(&map), 0.2, None).is_err(), "the goal keeps 0.1 m only");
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
        assert!(pull_tight(&[[-1.0, 0.75], [1.0, 0.75]], &map, |_, _| 0.0).is_none());
        let line = [[-1.0, 0.0], [-0.5, 0.0], [0.5, 0.0], [1.0, 0.0]];
        let open = pull_tight(&line, &map, |_, _| 0.0).unwrap();
        assert_eq!(open.points(), [[-1.0, 0.0], [1.0, 0.0]]);
    }
}
