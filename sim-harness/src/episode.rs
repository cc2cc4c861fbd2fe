//! One episode of the paper's evaluation: map, plan, and the closed loop
//! until the first collision, the goal, or `1000 · level²` control periods.

use std::sync::Arc;

use monitor_core::{Alarms, Checks, Model, ModelError, PathError, Point, SearchConfig, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::board::{Board, BoardMonitor, Hardware};
use crate::estimator::FilterError;
use crate::map::passage::Grid;
use crate::map::{Level, Map, geometry::distance};
use crate::metrics::{EpisodeResult, Outcome};
use crate::planner::{Algorithm, Path, PlanError, PlannerConfig, Preference, passage_path, plan};
use crate::robot::{RobotKind, make_robot};
use crate::trace::{EpisodeHeader, StepRecord, TraceLine};

/// What every episode of a run shares.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
    /// A fixed map for every episode (a hand-built one, say); `None` draws a
    /// seeded map of `robot` and `level` per episode.
    pub map: Option<Arc<Map>>,
    /// The robot.
    pub robot: RobotKind,
    /// The map level.
    pub level: Level,
    /// The planner.
    pub algorithm: Algorithm,
    /// Preferred planner clearance beyond robot and hazard radius, metres;
    /// `None` keeps the planner's default. The monitor needs room to certify a
    /// circle, so a path that grazes the planner's minimum clearance makes it
    /// hold; where no path keeps a positive preferred margin, the planner
    /// retries with the map's widest passage (where less), then none
    /// ([`fallback_margins`]), each by the sampling planner and then by the
    /// passage grid's own path, so a narrow map is still attempted rather than
    /// counted as a planner failure.
    pub planner_margin: Option<f64>,
    /// The room the planner prefers beyond that clearance, as a toll on narrow stretches
    /// ([`Preference`], [`crate::shipped::planner_room`]); `None`: the shortest path.
    pub planner_room: Option<Preference>,
    /// The board's sensor and actuator imperfections.
    pub hardware: Hardware,
    /// The monitor's line search.
    pub search: SearchConfig,
    /// The monitor's runtime checks of the certificate.
    pub checks: Checks,
}

/// An episode that could not run for a reason that is not an outcome.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EpisodeError {
    /// The model does not fit the board's monitor.
    #[error("model rejected by the monitor: {0}")]
    Model(ModelError),
    /// The planned path does not fit the monitor.
    #[error("episode {episode}: path rejected by the monitor: {source}")]
    Path {
        /// Episode index.
        episode: usize,
        /// Why.
        source: PathError,
    },
    /// The board's settings are out of range.
    #[error("board rejected: {0}")]
    Board(FilterError),
}

/// The step budget of a level: `1000 · level²`.
pub fn step_budget(level: Level) -> usize {
    1000 * usize::from(level.number()).pow(2)
}

/// A seed for one independent random stream of an episode.
pub(crate) fn stream(seed: u64, stream: u64) -> u64 {
    seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// Runs episode `episode` with seed `seed`, appending its trace to `trace` if given.
///
/// # Errors
/// [`EpisodeError`] when the model or the planned path does not fit the monitor.
pub fn run_episode(
    model: &Model<'_>,
    config: &EpisodeConfig,
    episode: usize,
    seed: u64,
    mut trace: Option<&mut Vec<TraceLine>>,
) -> Result<EpisodeResult, EpisodeError> {
    let mut result = EpisodeResult::empty(episode, seed);
    let map = match &config.map {
        Some(map) => Map::clone(map),
        None => {
            let Ok(generated) = Map::generate(config.robot, config.level, seed) else {
                return Ok(result);
            };
            result.map_rejected_draws = generated.report.rejected_draws;
            generated.map
        }
    };
    let planned = plan_with_fallback(
        &map,
        config.algorithm,
        config.planner_margin,
        config.planner_room,
        seed,
    );
    (result.planner_margin, result.passage) = (planned.margin, planned.passage);
    if let Some(trace) = trace.as_deref_mut() {
        let path = planned.path.as_ref().map(|p| p.points().to_vec()).unwrap_or_default();
        trace.push(TraceLine::Episode(header(&map, episode, seed, path)));
    }
    let Ok(path) = planned.path else {
        result.outcome = Outcome::PlanFailed;
        return Ok(result);
    };
    result.path_length = path.length();
    let mut monitor = BoardMonitor::new(model, config.search).map_err(EpisodeError::Model)?;
    monitor.set_checks(config.checks).map_err(EpisodeError::Model)?;
    let waypoints: Vec<Point> =
        path.points().iter().map(|p| Point::new(p[0] as f32, p[1] as f32)).collect();
    monitor.set_path(&waypoints).map_err(|source| EpisodeError::Path { episode, source })?;
    let mut robot = make_robot(config.robot);
    robot.reset(&mut ChaCha8Rng::seed_from_u64(stream(seed, 2)), map.start());
    let board = Board::new(robot, monitor, map.hazards(), config.hardware, stream(seed, 3))
        .map_err(EpisodeError::Board)?;
    run_loop(board, &map, config, &mut result, trace);
    Ok(result)
}

/// The planner margins tried in turn after the sampling planner fails at `preferred`: the
/// lower bound of the map's widest passage `passage` where that is less (the widest margin
/// a path is known to keep, so the monitor's circles get all the room the map has), else
/// `preferred` itself again, for the passage grid's path; then none. The passage is
/// rounded down to the millimetre.
pub fn fallback_margins(preferred: f64, passage: f64) -> Vec<f64> {
    let widest = preferred.min((passage * 1000.0).floor().max(0.0) / 1000.0);
    if widest > 0.0 { vec![widest, 0.0] } else { vec![0.0] }
}

/// What the planner found for an episode.
pub(crate) struct Planned {
    /// The path, or the last attempt's error.
    pub path: Result<Path, PlanError>,
    /// The margin of the last attempt: the path's, when there is one.
    pub margin: f64,
    /// The lower bound of the map's widest passage ([`crate::map::passage`]), measured
    /// only when a positive preferred margin did not plan.
    pub passage: Option<f64>,
}

/// The path of the preferred margin, else of the first of [`fallback_margins`] that plans,
/// by the sampling planner or, where its budget runs out, by the passage grid
/// ([`passage_path`]), which finds a path whenever the margin is within the passage; each
/// paying the toll of `room` ([`Preference`]) where one is given. Without a positive
/// preferred margin the planner's default is the only try.
pub(crate) fn plan_with_fallback(
    map: &Map,
    algorithm: Algorithm,
    planner_margin: Option<f64>,
    room: Option<Preference>,
    seed: u64,
) -> Planned {
    let mut planner = PlannerConfig::for_map(map, algorithm);
    planner.margin = planner_margin.unwrap_or(planner.margin);
    planner.preference = room;
    let mut path = plan(map, &planner, stream(seed, 1));
    let (Some(preferred), Err(_)) = (planner_margin.filter(|&m| m > 0.0), &path) else {
        return Planned { path, margin: planner.margin, passage: None };
    };
    let grid = Grid::new(map);
    let passage = grid.widest(map.start(), map.goal()).lower;
    for margin in fallback_margins(preferred, passage) {
        planner.margin = margin;
        // The sampling planner has just failed at the preferred margin, and a retry draws
        // the same samples.
        if margin < preferred {
            path = plan(map, &planner, stream(seed, 1));
        }
        // Past the passage's lower bound the grid has no path, and would search all of
        // its open cells to learn it.
        if margin <= passage {
            path = path.or_else(|_| passage_path::plan(map, &grid, margin, room));
        }
        if path.is_ok() {
            break;
        }
    }
    Planned { path, margin: planner.margin, passage: Some(passage) }
}

fn run_loop(
    mut board: Board<'_>,
    map: &Map,
    config: &EpisodeConfig,
    result: &mut EpisodeResult,
    mut trace: Option<&mut Vec<TraceLine>>,
) {
    let tolerance = config.robot.geometry().goal_tolerance;
    result.outcome = Outcome::Timeout;
    for step in 0..step_budget(config.level) {
        let (position, heading) = (board.robot().position(), board.robot().heading());
        let out = board.period();
        result.steps = step + 1;
        match out.decision.status {
            Status::Hold => result.holds += 1,
            Status::Fault(_) => result.faults += 1,
            Status::Tracking | Status::Reached => {}
        }
        let alarms = out.telemetry.alarms;
        result.lyapunov_alarms += usize::from(alarms.contains(Alarms::LYAPUNOV_RISE));
        result.circle_alarms += usize::from(alarms.contains(Alarms::OUTSIDE_CIRCLE));
        result.frozen_alarms += usize::from(alarms.contains(Alarms::POSITION_FROZEN));
        if !alarms.is_empty() && result.first_alarm.is_none() {
            result.first_alarm = Some(step);
        }
        if let Some(trace) = trace.as_deref_mut() {
            trace.push(TraceLine::Step(record(
                result.episode,
                step,
                position,
                heading,
                &out.decision,
                alarms,
            )));
        }
        let now = board.robot().position();
        if map.in_collision(now) {
            result.outcome = Outcome::Collision;
            return;
        }
        if distance(now, map.goal()) <= tolerance {
            result.outcome = Outcome::Reached;
            return;
        }
    }
}

fn header(map: &Map, episode: usize, seed: u64, path: Vec<[f64; 2]>) -> EpisodeHeader {
    let bounds = map.bounds();
    EpisodeHeader {
        episode,
        seed,
        robot: map.robot(),
        bounds: [bounds.lower, bounds.upper],
        start: map.start(),
        goal: map.goal(),
        hazard_radius: map.hazard_radius(),
        hazards: map.hazards().to_vec(),
        path,
    }
}

fn record(
    episode: usize,
    step: usize,
    position: [f64; 2],
    heading: f64,
    d: &monitor_core::Decision,
    alarms: Alarms,
) -> StepRecord {
    let status = match d.status {
        Status::Tracking => "tracking".to_owned(),
        Status::Hold => "hold".to_owned(),
        Status::Reached => "reached".to_owned(),
        Status::Fault(reason) => format!("fault:{reason}"),
    };
    StepRecord {
        episode,
        step,
        position,
        heading,
        sink: [d.sink.x, d.sink.y],
        radius: d.radius,
        level: d.level,
        status,
        action: d.action.as_slice().to_vec(),
        alarms: alarms.bits(),
    }
}

#[cfg(test)]
mod tests {
    use super::{Algorithm, Map, fallback_margins, plan_with_fallback, stream};
    use crate::map::{Bounds, Level};
    use crate::planner::{FreeSpace, PlannerConfig, plan};
    use crate::robot::RobotKind;

    #[test]
    fn margins_fall_back_through_the_widest_passage() {
        assert_eq!(fallback_margins(0.2, 0.5), [0.2, 0.0]);
        assert_eq!(fallback_margins(0.2, 0.1378), [0.137, 0.0]);
        assert_eq!(fallback_margins(0.2, -0.1), [0.0]);
    }

    /// A wall across the map with one gap that keeps 0.25 m beyond robot + hazard radius.
    fn gap_map() -> Map {
        let wall = [0.75, 1.45, 2.0].iter().flat_map(|&y| [[0.0, y], [0.0, -y]]).collect();
        Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, 0.0], [1.8, 0.0], wall)
            .unwrap()
    }

    #[test]
    fn the_passage_is_measured_only_when_the_preferred_margin_fails() {
        let map = gap_map();
        let open = plan_with_fallback(&map, Algorithm::RrtStar, Some(0.2), None, 1);
        assert!(open.path.is_ok() && open.margin == 0.2 && open.passage.is_none());

        let narrow = plan_with_fallback(&map, Algorithm::RrtStar, Some(0.3), None, 1);
        let passage = narrow.passage.expect("measured after 0.3 failed");
        assert!((0.24..=0.25).contains(&passage), "{passage}");
        assert!(narrow.path.is_ok(), "a fallback plans");
        assert!(fallback_margins(0.3, passage).contains(&narrow.margin), "{}", narrow.margin);
    }

    #[test]
    fn the_grid_plans_the_passage_where_rrt_star_runs_out_of_budget() {
        // Sweeping, level 1, seed 10: its widest passage keeps 22 mm, which RRT* misses.
        let map = Map::generate(RobotKind::Sweeping, Level::ONE, 10).unwrap().map;
        let planned = plan_with_fallback(&map, Algorithm::RrtStar, Some(0.05), None, 10);
        let passage = planned.passage.expect("0.05 m does not plan");
        assert!((0.02..0.03).contains(&passage), "{passage}");
        let mut rrt_star = PlannerConfig::for_map(&map, Algorithm::RrtStar);
        rrt_star.margin = planned.margin;
        assert!(plan(&map, &rrt_star, stream(10, 1)).is_err(), "RRT* alone plans it");
        assert_eq!(planned.margin, fallback_margins(0.05, passage)[0]);
        let free = FreeSpace::new(&map, planned.margin);
        let path = planned.path.unwrap();
        assert!(path.segments().all(|(a, b)| free.segment_is_free(a, b)));

        // Seed 16: the passage keeps more than 0.05 m, which RRT* still misses; the grid
        // plans at the preferred margin itself.
        let map = Map::generate(RobotKind::Sweeping, Level::ONE, 16).unwrap().map;
        let planned = plan_with_fallback(&map, Algorithm::RrtStar, Some(0.05), None, 16);
        assert!(planned.passage.is_some_and(|p| p > 0.05), "{:?}", planned.passage);
        assert!(planned.path.is_ok() && planned.margin == 0.05);
    }
}
