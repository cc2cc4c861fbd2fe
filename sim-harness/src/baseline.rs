//! The learned baselines of the paper's evaluation (Sec. IV): a policy that
//! sees the hazards, driven straight at the goal (E2E) or along the planner's
//! waypoints (H-E2E), in the same seeded maps and under the same episode rules
//! as the monitor ([`crate::episode`]).
//!
//! **Observation** ([`observe`]): the robot's own `[target − position,
//! intrinsic]`, then the vectors `hazard − position` to the
//! [`NEAREST_HAZARDS`] nearest hazard centres, nearest first, world frame (as
//! the goal vector). A map with fewer hazards pads with [`FAR_HAZARD`], a
//! vector no hazard of the paper's maps is as far as. Ties in distance keep the
//! map's order, so the observation is a function of the map alone.
//!
//! **Noise** ([`Noise`]): the position reading and every intrinsic reading get
//! independent Gaussian noise, drawn from the episode's seed; the goal,
//! waypoint and hazard vectors all come from the noisy position, as they would
//! on a robot that localises itself.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use crate::episode::{plan_with_fallback, step_budget, stream};
use crate::estimator::PositionEstimator;
use crate::map::{Level, Map, Point, geometry::distance};
use crate::metrics::{EpisodeResult, Outcome};
use crate::planner::{Algorithm, Preference};
use crate::robot::{Robot, RobotKind, make_robot};

/// Hazards whose vectors the observation carries (the paper's E2E).
pub const NEAREST_HAZARDS: usize = 8;

/// The vector that stands for a missing hazard: farther than any hazard of
/// the largest map (`[-8, 8]²`) can be.
pub const FAR_HAZARD: [f64; 2] = [100.0, 0.0];

/// A controller from observation to action, shared by the episodes of a run.
pub trait Policy: Sync {
    /// The action for `obs`, each entry in `[-1, 1]` or clipped by the robot.
    fn act(&self, obs: &[f64]) -> Vec<f64>;
}

/// Where the policy is told to go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Guidance {
    /// The goal itself (E2E): no planner runs.
    Goal,
    /// The planner's waypoints in turn (H-E2E), each passed within the robot's
    /// waypoint tolerance.
    Waypoints,
}

/// Standard deviations of the sensor noise.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Noise {
    /// Of the position reading, metres.
    pub position: f64,
    /// Of every intrinsic reading, in its own unit.
    pub sensor: f64,
    /// The policy reads this estimate of the position ([`crate::estimator`], fresh for each
    /// episode), as the monitor's board can; `None` reads the raw position.
    pub filter: Option<PositionEstimator>,
}

/// What every episode of a baseline run shares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineConfig {
    /// The robot.
    pub robot: RobotKind,
    /// The map level.
    pub level: Level,
    /// Goal or waypoints.
    pub guidance: Guidance,
    /// The planner, for [`Guidance::Waypoints`].
    pub algorithm: Algorithm,
    /// Preferred planner clearance, as [`crate::episode::EpisodeConfig::planner_margin`].
    pub planner_margin: Option<f64>,
    /// The room the planner prefers, as [`crate::episode::EpisodeConfig::planner_room`].
    pub planner_room: Option<Preference>,
    /// Sensor noise.
    pub noise: Noise,
}

impl BaselineConfig {
    /// A clean run of `robot` at `level`: RRT\*, the planner margin and room the monitor's
    /// runs use ([`crate::shipped::planner_margin`], [`crate::shipped::planner_room`]), so
    /// H-E2E follows the monitor's paths, no noise.
    pub fn new(robot: RobotKind, level: Level, guidance: Guidance) -> Self {
        Self {
            robot,
            level,
            guidance,
            algorithm: Algorithm::RrtStar,
            planner_margin: Some(crate::shipped::planner_margin(robot)),
            planner_room: Some(crate::shipped::planner_room(robot)),
            noise: Noise::default(),
        }
    }
}

/// Length of the observation of `robot` ([`observe`]).
pub fn obs_dim(robot: &dyn Robot) -> usize {
    robot.obs_dim() + 2 * NEAREST_HAZARDS
}

/// Writes the observation (module docs) of a robot that reads its position as
/// `position` and its intrinsic sensors as `intrinsic`, towards `target`, into
/// `out`, which it clears first.
pub fn observe(
    position: Point,
    intrinsic: &[f64],
    target: Point,
    hazards: &[Point],
    out: &mut Vec<f64>,
) {
    out.clear();
    out.extend([target[0] - position[0], target[1] - position[1]]);
    out.extend_from_slice(intrinsic);
    let mut near: Vec<(f64, Point)> = hazards
        .iter()
        .map(|h| {
            let v = [h[0] - position[0], h[1] - position[1]];
            (v[0] * v[0] + v[1] * v[1], v)
        })
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.resize(NEAREST_HAZARDS.max(near.len()), (f64::INFINITY, FAR_HAZARD));
    out.extend(near.iter().take(NEAREST_HAZARDS).flat_map(|(_, v)| *v));
}

/// Runs episode `episode` with seed `seed`: the same map as the monitor's
/// episode of that seed, and for [`Guidance::Waypoints`] the same path.
pub fn run_episode(
    policy: &dyn Policy,
    config: &BaselineConfig,
    episode: usize,
    seed: u64,
) -> EpisodeResult {
    let mut result = EpisodeResult::empty(episode, seed);
    let Ok(generated) = Map::generate(config.robot, config.level, seed) else {
        return result;
    };
    result.map_rejected_draws = generated.report.rejected_draws;
    let map = generated.map;
    let targets = match config.guidance {
        Guidance::Goal => vec![map.goal()],
        Guidance::Waypoints => {
            let (margin, room) = (config.planner_margin, config.planner_room);
            let planned = plan_with_fallback(&map, config.algorithm, margin, room, seed);
            (result.planner_margin, result.passage) = (planned.margin, planned.passage);
            let Ok(path) = planned.path else {
                result.outcome = Outcome::PlanFailed;
                return result;
            };
            result.path_length = path.length();
            path.points().iter().skip(1).copied().collect()
        }
    };
    let mut robot = make_robot(config.robot);
    robot.reset(&mut ChaCha8Rng::seed_from_u64(stream(seed, 2)), map.start());
    run_loop(policy, robot.as_mut(), &map, &targets, config, &mut result);
    result
}

fn run_loop(
    policy: &dyn Policy,
    robot: &mut dyn Robot,
    map: &Map,
    targets: &[Point],
    config: &BaselineConfig,
    result: &mut EpisodeResult,
) {
    let geometry = config.robot.geometry();
    let mut sensors = Sensors::new(config.noise, stream(result.seed, 3), robot.intrinsic_dim());
    let mut obs = Vec::with_capacity(obs_dim(robot));
    let mut next = 0;
    let mut action = vec![0.0; robot.action_dim()];
    result.outcome = Outcome::Timeout;
    for step in 0..step_budget(config.level) {
        let position = sensors.read(robot, &action);
        while next + 1 < targets.len()
            && distance(position, targets[next]) <= geometry.waypoint_tolerance
        {
            next += 1;
        }
        observe(position, &sensors.intrinsic, targets[next], map.hazards(), &mut obs);
        action = policy.act(&obs);
        robot.step(&action);
        result.steps = step + 1;
        let now = robot.position();
        if map.in_collision(now) {
            result.outcome = Outcome::Collision;
            return;
        }
        if distance(now, map.goal()) <= geometry.goal_tolerance {
            result.outcome = Outcome::Reached;
            return;
        }
    }
}

/// The robot's sensors, with noise.
struct Sensors {
    noise: Noise,
    rng: ChaCha8Rng,
    intrinsic: Vec<f64>,
}

impl Sensors {
    fn new(noise: Noise, seed: u64, intrinsic_dim: usize) -> Self {
        Self { noise, rng: ChaCha8Rng::seed_from_u64(seed), intrinsic: vec![0.0; intrinsic_dim] }
    }

    /// Samples every sensor, `applied` having driven the robot since the last
    /// reading; returns the position reading and keeps the intrinsic one.
    fn read(&mut self, robot: &dyn Robot, applied: &[f64]) -> Point {
        robot.intrinsic_obs(&mut self.intrinsic);
        let p = robot.position();
        let (sp, ss) = (self.noise.position, self.noise.sensor);
        let position = [p[0] + gauss(&mut self.rng, sp), p[1] + gauss(&mut self.rng, sp)];
        for x in &mut self.intrinsic {
            *x += gauss(&mut self.rng, ss);
        }
        match &mut self.noise.filter {
            Some(filter) => filter.update(robot, position, &self.intrinsic, applied),
            None => position,
        }
    }
}

/// A draw of `N(0, sigma²)`; nothing drawn for `sigma = 0`, so clean runs
/// are independent of the noise stream.
fn gauss(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    match Normal::new(0.0, sigma) {
        Ok(normal) if sigma > 0.0 => normal.sample(rng),
        _ => 0.0,
    }
}

/// Runs `episodes` episodes in parallel, seeds as in
/// [`crate::evaluation::episode_seed`]; results in episode order.
pub fn evaluate(
    policy: &dyn Policy,
    config: &BaselineConfig,
    episodes: usize,
    seed: u64,
) -> Vec<EpisodeResult> {
    (0..episodes)
        .into_par_iter()
        .map(|i| run_episode(policy, config, i, crate::evaluation::episode_seed(seed, i)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps straight at the first two observation entries: the target vector.
    struct Straight;

    impl Policy for Straight {
        fn act(&self, obs: &[f64]) -> Vec<f64> {
            let n = obs[0].hypot(obs[1]).max(1e-9);
            vec![obs[0] / n, obs[1] / n]
        }
    }

    fn config(guidance: Guidance) -> BaselineConfig {
        BaselineConfig::new(RobotKind::Sweeping, Level::ONE, guidance)
    }

    #[test]
    fn observation_lists_nearest_hazards_first_and_pads() {
        let hazards = [[3.0, 0.0], [1.0, 0.0], [0.0, -2.0]];
        let mut obs = Vec::new();
        observe([0.0, 0.0], &[7.0], [0.5, 0.5], &hazards, &mut obs);
        assert_eq!(obs.len(), 3 + 2 * NEAREST_HAZARDS);
        assert_eq!(&obs[..7], &[0.5, 0.5, 7.0, 1.0, 0.0, 0.0, -2.0]);
        assert_eq!(&obs[7..9], &[3.0, 0.0]);
        assert_eq!(&obs[9..11], &FAR_HAZARD);
    }

    #[test]
    fn waypoints_steer_around_what_the_goal_runs_into() {
        let direct = evaluate(&Straight, &config(Guidance::Goal), 20, 0);
        let guided = evaluate(&Straight, &config(Guidance::Waypoints), 20, 0);
        let count = |r: &[EpisodeResult], o: Outcome| r.iter().filter(|e| e.outcome == o).count();
        let (dc, gc) = (count(&direct, Outcome::Collision), count(&guided, Outcome::Collision));
        assert!(dc > 0, "a straight line hits some hazard in 20 maps");
        assert!(gc < dc, "waypoints avoid hazards: {gc} vs {dc} collisions");
        assert!(count(&guided, Outcome::Reached) > count(&direct, Outcome::Reached));
    }

    #[test]
    fn runs_are_seeded_and_noise_changes_them() {
        let c = config(Guidance::Waypoints);
        assert_eq!(evaluate(&Straight, &c, 4, 7), evaluate(&Straight, &c, 4, 7));
        let noisy =
            BaselineConfig { noise: Noise { position: 0.05, sensor: 0.0, filter: None }, ..c };
        assert_ne!(evaluate(&Straight, &c, 4, 7), evaluate(&Straight, &noisy, 4, 7));
    }
}
