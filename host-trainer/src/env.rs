//! Goal-conditioned, hazard-free training environments over any [`Robot`].
//!
//! The observation is the robot's own: `[goal − position, intrinsic sensors]` (world frame,
//! `sim_harness::robot`). The reward is Eq. 10 of the paper scaled by `progress_scale` (10 in
//! the authors' code), plus `arrival_bonus` (20) on the step that ends within the robot's goal
//! tolerance (with `goals.arrival_step`, only if the robot moved at most that far on the step).
//! Arrival is terminal (no bootstrapping); running out of steps is a truncation.
//!
//! **Sink.** Because the observation is goal-relative, the sink `s_o` is the same vector for
//! every goal: the goal vector at zero followed by [`Robot::rest_intrinsic_obs`] (the sweeping
//! robot: `[0, 0]`; the point: accelerometer `(0, 0, 9.81)`, gyro, magnetometer and velocimeter
//! zero; the car: the same with zero ball velocity and a zero ball orientation matrix).
//!
//! **Hazards.** With a [`HazardTask`] (the E2E baseline), every episode runs in a fresh seeded
//! map of the task's level, from a free point to a free goal drawn as above (a goal-conditioned
//! controller, so that H-E2E can steer it along waypoints; "free" is the planner's clearance,
//! robot plus hazard radius, inside the map), the observation appends the nearest
//! hazards (`sim_harness::baseline::observe`), a step that ends in a hazard costs the task's
//! penalty, and a collision ends the episode if the task says so. Training maps are drawn with
//! the top bit of the seed set, so they never repeat an evaluation map (seeds `0..2^63`).
//!
//! **Goals.** [`GoalSampler`] mixes near goals (the monitor's sink regime, a sink a few tenths
//! of a metre ahead) with far goals, and on arrival [`EnvBatch`] may draw the next goal around
//! the robot as it is, still moving, so that the policy and V see moving starts too.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sim_harness::baseline;
use sim_harness::map::Map;
use sim_harness::robot::{Robot, RobotKind, make_robot};

use crate::config::{GoalConfig, HazardTask, TrainConfig};

/// Draws goals around a position: distance from the near or the far range, direction uniform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalSampler {
    /// The distribution.
    pub config: GoalConfig,
}

impl GoalSampler {
    /// A goal around `from`.
    pub fn sample(&self, rng: &mut dyn RngCore, from: [f64; 2]) -> [f64; 2] {
        let c = &self.config;
        let range = if rng.random::<f64>() < c.near_fraction { c.near } else { c.far };
        let r = if range[1] > range[0] { rng.random_range(range[0]..range[1]) } else { range[0] };
        let phi = rng.random_range(0.0..std::f64::consts::TAU);
        [from[0] + r * phi.cos(), from[1] + r * phi.sin()]
    }
}

/// The result of one [`GoalEnv::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Observation after the step.
    pub obs: Vec<f64>,
    /// Reward of the step.
    pub reward: f64,
    /// The episode ended (arrival or truncation).
    pub done: bool,
    /// The robot ended within the goal tolerance: terminal, do not bootstrap.
    pub reached: bool,
    /// The episode ran out of steps: not terminal, bootstrap.
    pub truncated: bool,
    /// The robot's centre ended the step inside a hazard.
    pub collided: bool,
    /// Arrival, or a collision that ends the episode: do not bootstrap.
    pub terminal: bool,
    /// Distance to the goal after the step, metres.
    pub distance: f64,
}

/// Settings of a [`GoalEnv`] other than the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSettings {
    /// The goal distribution and episode limit.
    pub goals: GoalConfig,
    /// Reward per metre of progress.
    pub progress_scale: f64,
    /// Reward on arrival.
    pub arrival_bonus: f64,
    /// Train among hazards instead of on an empty floor.
    pub hazards: Option<HazardTask>,
}

impl EnvSettings {
    /// The environment part of a training configuration.
    pub fn from_config(c: &TrainConfig) -> EnvSettings {
        EnvSettings {
            goals: c.goals,
            progress_scale: c.progress_scale,
            arrival_bonus: c.arrival_bonus,
            hazards: c.hazards,
        }
    }
}

/// One robot chasing goals, on an empty floor or, with a hazard task, among hazards.
#[derive(Debug, Clone)]
pub struct GoalEnv {
    robot: Box<dyn Robot>,
    settings: EnvSettings,
    goal: [f64; 2],
    steps: usize,
    tolerance: f64,
    /// The map of the episode, with a hazard task.
    map: Option<Map>,
}

impl GoalEnv {
    /// An environment for `kind`; call [`GoalEnv::reset`] before stepping.
    pub fn new(kind: RobotKind, settings: EnvSettings) -> GoalEnv {
        GoalEnv {
            robot: make_robot(kind),
            settings,
            goal: [0.0; 2],
            steps: 0,
            tolerance: settings.goals.tolerance_for(kind),
            map: None,
        }
    }

    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        match self.settings.hazards {
            Some(_) => baseline::obs_dim(self.robot.as_ref()),
            None => self.robot.obs_dim(),
        }
    }

    /// Action length.
    pub fn action_dim(&self) -> usize {
        self.robot.action_dim()
    }

    /// The robot.
    pub fn robot(&self) -> &dyn Robot {
        self.robot.as_ref()
    }

    /// The current goal.
    pub fn goal(&self) -> [f64; 2] {
        self.goal
    }

    /// The sink observation `s_o` (module docs); the same for every goal.
    pub fn sink_obs(&self) -> Vec<f64> {
        let mut s = vec![0.0; self.obs_dim()];
        self.robot.rest_intrinsic_obs(&mut s[2..]);
        s
    }

    /// Observations of the robot at rest on its goal, at `count` headings drawn with `seed`: the
    /// states the sink stands for (the magnetometer turns with the heading; `s_o` keeps 0).
    pub fn rest_obs(&self, count: usize, seed: u64) -> Vec<Vec<f32>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0x4e57);
        let mut robot = self.robot.boxed_clone();
        let mut out = vec![0.0; self.obs_dim()];
        (0..count)
            .map(|_| {
                robot.reset(&mut rng, [0.0, 0.0]);
                robot.observation([0.0, 0.0], &mut out);
                out.iter().map(|&x| x as f32).collect()
            })
            .collect()
    }

    /// Puts the robot at rest at the origin with a random heading and draws a goal; with a
    /// hazard task, draws a map, a free start and a free goal around it (module docs).
    ///
    /// A goal that leaves the map or nears a hazard is redrawn, so with a hazard task far
    /// goals are rarer than the goal distribution says. After 1000 misses the map is redrawn;
    /// after 100 maps the episode runs from the map's own start to its goal, which are free by
    /// construction (a goal range that no map can hold).
    pub fn reset(&mut self, rng: &mut dyn RngCore) -> Vec<f64> {
        let Some(task) = self.settings.hazards else {
            self.robot.reset(rng, [0.0, 0.0]);
            return self.retarget(rng);
        };
        let sampler = GoalSampler { config: self.settings.goals };
        let mut map = draw_map(self.robot.kind(), task, rng);
        let mut episode = None;
        for _ in 0..100 {
            let uniform = |rng: &mut dyn RngCore| map.bounds().lerp(rng.random(), rng.random());
            if let Some(start) = free_point(&map, rng, uniform) {
                self.robot.reset(rng, start);
                episode = free_point(&map, rng, |rng| sampler.sample(rng, start));
            }
            if episode.is_some() {
                break;
            }
            map = draw_map(self.robot.kind(), task, rng);
        }
        self.goal = episode.unwrap_or_else(|| {
            self.robot.reset(rng, map.start());
            map.goal()
        });
        self.map = Some(map);
        self.steps = 0;
        self.observation()
    }

    /// Draws a new goal around the robot as it is (possibly moving) and restarts the step count.
    pub fn retarget(&mut self, rng: &mut dyn RngCore) -> Vec<f64> {
        let sampler = GoalSampler { config: self.settings.goals };
        self.goal = sampler.sample(rng, self.robot.position());
        self.steps = 0;
        self.observation()
    }

    /// Sets the goal explicitly (evaluation) and restarts the step count.
    pub fn set_goal(&mut self, goal: [f64; 2]) -> Vec<f64> {
        self.goal = goal;
        self.steps = 0;
        self.observation()
    }

    /// The current observation.
    pub fn observation(&self) -> Vec<f64> {
        let mut o = vec![0.0; self.obs_dim()];
        self.robot.observation(self.goal, &mut o);
        if let Some(map) = &self.map {
            let intrinsic = o[2..self.robot.obs_dim()].to_vec();
            baseline::observe(self.robot.position(), &intrinsic, self.goal, map.hazards(), &mut o);
        }
        o
    }

    /// Distance from the robot to the goal.
    pub fn distance(&self) -> f64 {
        let p = self.robot.position();
        (self.goal[0] - p[0]).hypot(self.goal[1] - p[1])
    }

    /// Applies `action` for one control step.
    ///
    /// # Panics
    /// If `action.len() < self.action_dim()`.
    pub fn step(&mut self, action: &[f64]) -> Transition {
        let (before, from) = (self.distance(), self.robot.position());
        self.robot.step(action);
        self.steps += 1;
        let (distance, to) = (self.distance(), self.robot.position());
        let moved = (to[0] - from[0]).hypot(to[1] - from[1]);
        let slow = self.settings.goals.arrival_step.is_none_or(|longest| moved <= longest);
        let reached = distance <= self.tolerance && slow;
        let collided = self.map.as_ref().is_some_and(|m| m.in_collision(self.robot.position()));
        let ends = self.settings.hazards.is_some_and(|t| t.collision_ends);
        let terminal = reached || (collided && ends);
        let truncated = !terminal && self.steps >= self.settings.goals.max_episode_steps;
        let mut reward = self.settings.progress_scale * (before - distance);
        if reached {
            reward += self.settings.arrival_bonus;
        }
        if let (true, Some(task)) = (collided, self.settings.hazards) {
            reward -= task.penalty;
        }
        Transition {
            obs: self.observation(),
            reward,
            done: terminal || truncated,
            reached,
            truncated,
            collided,
            terminal,
            distance,
        }
    }
}

/// A training map of `task`'s level, seeded from `rng` with the top bit set (module docs).
///
/// # Panics
/// If 100 draws in a row fail, which the reference maps' keepouts rule out.
fn draw_map(kind: RobotKind, task: HazardTask, rng: &mut dyn RngCore) -> Map {
    (0..100)
        .find_map(|_| Map::generate(kind, task.level(), rng.next_u64() | 1 << 63).ok())
        .expect("a reference map generates within 100 seeds")
        .map
}

/// The first of 1001 of `draw`'s points that lies in `map` and clears every hazard by the
/// robot's and the hazard's radius (the planner's clearance).
fn free_point(
    map: &Map,
    rng: &mut dyn RngCore,
    mut draw: impl FnMut(&mut dyn RngCore) -> [f64; 2],
) -> Option<[f64; 2]> {
    let clearance = map.robot().geometry().robot_radius + map.hazard_radius();
    let free = |p: &[f64; 2]| {
        map.bounds().contains(*p) && map.nearest_hazard(*p).is_none_or(|(_, d)| d > clearance)
    };
    (0..=1000).map(|_| draw(rng)).find(free)
}

/// One environment's share of a batch step: environment, stream, observation, running return
/// and action.
type Lane<'a> =
    (((&'a mut GoalEnv, &'a mut ChaCha8Rng), &'a mut Vec<f64>), (&'a mut f64, &'a Vec<f64>));

/// One transition of an [`EnvBatch`], with the observation it started from.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchStep {
    /// Observation before the step.
    pub obs: Vec<f64>,
    /// The action applied (after clipping to `[-1, 1]`).
    pub action: Vec<f64>,
    /// The step itself; `transition.obs` is the true next observation even when the
    /// environment was reset afterwards.
    pub transition: Transition,
    /// On the last step of an episode, its undiscounted return.
    pub episode_return: Option<f64>,
}

/// `N` environments, each with its own random stream, reset automatically when an episode ends.
///
/// Stepping is independent per environment, so the result is the same whether the batch runs
/// sequentially or on rayon's pool ([`EnvBatch::parallel`]).
#[derive(Debug, Clone)]
pub struct EnvBatch {
    envs: Vec<GoalEnv>,
    rngs: Vec<ChaCha8Rng>,
    obs: Vec<Vec<f64>>,
    returns: Vec<f64>,
    chain_prob: f64,
    /// Step the environments on rayon's pool (worth it for the car, not for the point).
    pub parallel: bool,
}

impl EnvBatch {
    /// `n` environments of `kind`; environment `i` draws from stream `i` of a ChaCha8 seeded
    /// with `seed`.
    pub fn new(kind: RobotKind, settings: EnvSettings, n: usize, seed: u64) -> EnvBatch {
        let mut envs: Vec<GoalEnv> = (0..n).map(|_| GoalEnv::new(kind, settings)).collect();
        let mut rngs: Vec<ChaCha8Rng> = (0..n)
            .map(|i| {
                let mut r = ChaCha8Rng::seed_from_u64(seed);
                r.set_stream(i as u64 + 1);
                r
            })
            .collect();
        let obs = envs.iter_mut().zip(&mut rngs).map(|(e, r)| e.reset(r)).collect();
        EnvBatch {
            envs,
            rngs,
            obs,
            returns: vec![0.0; n],
            chain_prob: if settings.hazards.is_some() { 0.0 } else { settings.goals.chain_prob },
            parallel: kind == RobotKind::Car,
        }
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The current observation of every environment.
    pub fn observations(&self) -> &[Vec<f64>] {
        &self.obs
    }

    /// The environments.
    pub fn envs(&self) -> &[GoalEnv] {
        &self.envs
    }

    /// Steps environment `i` with `actions[i]`; ended episodes restart (at rest, or with
    /// probability `chain_prob` after an arrival, from the moving robot towards a new goal).
    ///
    /// # Panics
    /// If `actions.len() != self.len()`.
    pub fn step(&mut self, actions: &[Vec<f64>]) -> Vec<BatchStep> {
        assert_eq!(actions.len(), self.envs.len(), "one action per environment");
        let chain = self.chain_prob;
        let one = |(((env, rng), obs), (ret, action)): Lane<'_>| {
            let action: Vec<f64> = action.iter().map(|a| a.clamp(-1.0, 1.0)).collect();
            let t = env.step(&action);
            *ret += t.reward;
            let mut episode_return = None;
            let next = if t.done {
                episode_return = Some(std::mem::take(ret));
                if t.reached && rng.random::<f64>() < chain {
                    env.retarget(rng)
                } else {
                    env.reset(rng)
                }
            } else {
                t.obs.clone()
            };
            let start = std::mem::replace(obs, next);
            BatchStep { obs: start, action, transition: t, episode_return }
        };
        if self.parallel {
            let zipped = self.envs.par_iter_mut().zip(&mut self.rngs).zip(&mut self.obs);
            let rest = self.returns.par_iter_mut().zip(actions);
            zipped.zip(rest).map(one).collect()
        } else {
            let zipped = self.envs.iter_mut().zip(&mut self.rngs).zip(&mut self.obs);
            let rest = self.returns.iter_mut().zip(actions);
            zipped.zip(rest).map(one).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Algo;
    use sim_harness::map::Level;

    fn settings(kind: RobotKind) -> EnvSettings {
        EnvSettings::from_config(&TrainConfig::defaults(kind, Algo::Colearn))
    }

    #[test]
    fn reward_is_scaled_progress_plus_bonus() {
        let mut env = GoalEnv::new(RobotKind::Sweeping, settings(RobotKind::Sweeping));
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        env.reset(&mut rng);
        env.set_goal([0.115, 0.0]);
        let t = env.step(&[1.0, 0.0]);
        assert!((t.reward - 10.0 * 0.01).abs() < 1e-9, "{t:?}");
        assert!(!t.done);
        let t = env.step(&[1.0, 0.0]);
        assert!(t.reached && t.done && !t.truncated);
        assert!((t.reward - (0.1 + 20.0)).abs() < 1e-9, "{t:?}");
        assert!((t.obs[0] - 0.095).abs() < 1e-12);
    }

    #[test]
    fn sink_is_goal_zero_at_rest() {
        let env = GoalEnv::new(RobotKind::Point, settings(RobotKind::Point));
        let s = env.sink_obs();
        assert_eq!(s.len(), 14);
        assert_eq!(&s[..2], &[0.0, 0.0]);
        assert!((s[4] - 9.81).abs() < 1e-9, "accelerometer z first: {s:?}");
        assert_eq!(s.iter().filter(|v| **v != 0.0).count(), 1);
    }

    #[test]
    fn batch_is_seeded_and_order_free() {
        let kind = RobotKind::Point;
        let run = |parallel: bool| {
            let mut b = EnvBatch::new(kind, settings(kind), 3, 11);
            b.parallel = parallel;
            let mut out = Vec::new();
            for k in 0..50 {
                let a: Vec<Vec<f64>> = (0..3).map(|i| vec![((k + i) as f64).sin(), 0.5]).collect();
                out.extend(b.step(&a).into_iter().map(|s| s.transition.obs));
            }
            out
        };
        assert_eq!(run(false), run(true));
        let b1 = EnvBatch::new(kind, settings(kind), 2, 11);
        assert_ne!(b1.observations()[0], b1.observations()[1], "streams differ per env");
    }

    fn hazard_settings(collision_ends: bool) -> EnvSettings {
        let task = HazardTask { level: 1, penalty: 0.5, collision_ends };
        EnvSettings { hazards: Some(task), ..settings(RobotKind::Sweeping) }
    }

    /// Steps the sweeping robot straight into its nearest hazard; returns the transitions.
    fn drive_into_hazard(env: &mut GoalEnv) -> Vec<Transition> {
        let mut out = Vec::new();
        for _ in 0..400 {
            let obs = env.observation();
            let (hx, hy) = (obs[2], obs[3]);
            let n = hx.hypot(hy).max(1e-9);
            let t = env.step(&[hx / n, hy / n]);
            let stop = t.collided || t.done;
            out.push(t);
            if stop {
                break;
            }
        }
        out
    }

    #[test]
    fn hazard_task_observes_hazards_and_charges_collisions() {
        let mut env = GoalEnv::new(RobotKind::Sweeping, hazard_settings(false));
        let obs = env.reset(&mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(obs.len(), 2 + 16);
        assert_eq!(env.obs_dim(), 18);
        let steps = drive_into_hazard(&mut env);
        let hit = steps.last().expect("at least one step");
        assert!(hit.collided && !hit.terminal && !hit.done, "{hit:?}");
        let progress = 10.0 * 0.01;
        assert!(hit.reward < -0.5 + progress + 1e-9, "penalty charged: {}", hit.reward);
        assert!(steps[..steps.len() - 1].iter().all(|t| !t.collided));

        let mut env = GoalEnv::new(RobotKind::Sweeping, hazard_settings(true));
        env.reset(&mut ChaCha8Rng::seed_from_u64(5));
        let hit = drive_into_hazard(&mut env).pop().expect("a step");
        assert!(hit.collided && hit.terminal && hit.done && !hit.truncated, "{hit:?}");
    }

    #[test]
    fn hazard_task_draws_a_fresh_free_map_each_episode() {
        let mut env = GoalEnv::new(RobotKind::Sweeping, hazard_settings(true));
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let evaluation: Vec<Vec<[f64; 2]>> = (0..100)
            .map(|s| {
                Map::generate(RobotKind::Sweeping, Level::ONE, s).unwrap().map.hazards().to_vec()
            })
            .collect();
        let mut seen: Vec<Vec<[f64; 2]>> = Vec::new();
        let clearance = 0.1 + 0.15;
        for _ in 0..50 {
            env.reset(&mut rng);
            let map = env.map.as_ref().expect("a map");
            let hazards = map.hazards().to_vec();
            assert!(!seen.contains(&hazards) && !evaluation.contains(&hazards), "a fresh map");
            seen.push(hazards);
            for p in [env.robot.position(), env.goal] {
                assert!(map.bounds().contains(p));
                assert!(map.nearest_hazard(p).is_some_and(|(_, d)| d > clearance), "{p:?}");
            }
        }
    }

    #[test]
    fn arrival_step_withholds_arrival_at_speed() {
        let mut s = settings(RobotKind::Sweeping);
        s.goals.arrival_step = Some(0.005);
        let mut env = GoalEnv::new(RobotKind::Sweeping, s);
        env.reset(&mut ChaCha8Rng::seed_from_u64(3));
        let p = env.robot.position();
        env.set_goal([p[0] + 0.05, p[1]]);
        let fast = env.step(&[1.0, 0.0]);
        assert!(fast.distance <= 0.1 && !fast.reached && !fast.done, "{fast:?}");
        let slow = env.step(&[0.3, 0.0]);
        assert!(slow.reached && slow.terminal, "{slow:?}");
        assert!(slow.reward > 20.0, "the bonus is paid: {}", slow.reward);
        // Without the option the same fast step arrives.
        let mut env = GoalEnv::new(RobotKind::Sweeping, settings(RobotKind::Sweeping));
        env.reset(&mut ChaCha8Rng::seed_from_u64(3));
        let p = env.robot.position();
        env.set_goal([p[0] + 0.05, p[1]]);
        assert!(env.step(&[1.0, 0.0]).reached);
    }

    #[test]
    fn truncation_is_not_arrival() {
        let mut s = settings(RobotKind::Sweeping);
        s.goals.max_episode_steps = 5;
        let mut b = EnvBatch::new(RobotKind::Sweeping, s, 1, 0);
        let steps: Vec<BatchStep> = (0..5).flat_map(|_| b.step(&[vec![0.0, 0.0]])).collect();
        let last = &steps[4].transition;
        assert!(last.truncated && last.done && !last.reached);
        assert!(steps[4].episode_return.is_some());
        assert!(steps[..4].iter().all(|s| !s.transition.done));
    }
}
