//! Episode outcomes and the paper's metrics over a set of episodes.

use std::io::Write;

use serde::Serialize;

/// How an episode ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The robot came within the goal tolerance.
    Reached,
    /// The robot's centre entered a hazard circle.
    Collision,
    /// The step budget `1000 · level²` ran out.
    Timeout,
    /// The map could not be generated; nothing ran.
    MapFailed,
    /// The planner found no path; nothing ran.
    PlanFailed,
}

/// What one episode did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// Episode index within the run.
    pub episode: usize,
    /// The episode's seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Control periods run.
    pub steps: usize,
    /// Periods whose decision was `Hold`.
    pub holds: usize,
    /// Periods whose decision was `Fault`.
    pub faults: usize,
    /// Periods whose Lyapunov check raised an alarm.
    pub lyapunov_alarms: usize,
    /// Periods whose certified-circle check raised an alarm.
    pub circle_alarms: usize,
    /// Periods whose frozen-position check raised an alarm.
    pub frozen_alarms: usize,
    /// The first period with any alarm.
    pub first_alarm: Option<usize>,
    /// Length of the planned path, metres (0 without a path).
    pub path_length: f64,
    /// Hazard candidates the map generator rejected.
    pub map_rejected_draws: u64,
    /// Planner clearance the path was found with, beyond robot and hazard radius (metres).
    pub planner_margin: f64,
    /// Lower bound of the map's widest passage, the same kind of margin
    /// ([`crate::map::passage`]), measured only when the sampling planner found no path at
    /// the preferred margin.
    pub passage: Option<f64>,
}

impl Outcome {
    /// Snake-case name, as the CSV files spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Collision => "collision",
            Outcome::Timeout => "timeout",
            Outcome::MapFailed => "map_failed",
            Outcome::PlanFailed => "plan_failed",
        }
    }
}

impl EpisodeResult {
    /// Episode `episode` with seed `seed` before it ran: no map yet.
    pub fn empty(episode: usize, seed: u64) -> Self {
        Self {
            episode,
            seed,
            outcome: Outcome::MapFailed,
            steps: 0,
            holds: 0,
            faults: 0,
            lyapunov_alarms: 0,
            circle_alarms: 0,
            frozen_alarms: 0,
            first_alarm: None,
            path_length: 0.0,
            map_rejected_draws: 0,
            planner_margin: 0.0,
            passage: None,
        }
    }
}

/// The paper's metrics over a set of episodes, plus the monitor's own counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Episodes run or attempted.
    pub episodes: usize,
    /// Fraction that ended in a collision (over all episodes).
    pub safety_violation: f64,
    /// Fraction that reached the goal (over all episodes).
    pub reach_rate: f64,
    /// Mean steps over the episodes that reached the goal.
    pub steps_mean: f64,
    /// Standard deviation of those steps (population).
    pub steps_std: f64,
    /// Episodes that timed out.
    pub timeouts: usize,
    /// Episodes without a map.
    pub map_failures: usize,
    /// Episodes without a path.
    pub plan_failures: usize,
    /// Fraction of all control periods that held.
    pub hold_fraction: f64,
    /// Control periods that held.
    pub holds: usize,
    /// Control periods that faulted.
    pub faults: usize,
    /// Control periods with a Lyapunov-rise alarm.
    pub lyapunov_alarms: usize,
    /// Control periods with an outside-the-circle alarm.
    pub circle_alarms: usize,
    /// Control periods with a frozen-position alarm.
    pub frozen_alarms: usize,
    /// Episodes with at least one alarm.
    pub alarmed_episodes: usize,
    /// Episodes that ended in a collision after at least one alarm.
    pub alarmed_collisions: usize,
}

impl Summary {
    /// The header cells of [`Summary::paper_cells`].
    pub const PAPER_HEADER: &'static str =
        "safety violation | reach rate | steps to reach | timeouts | plan failures | map failures";

    /// The paper's metrics and the episodes lost before or after the loop, as markdown table
    /// cells (no outer bars): the columns of [`Summary::PAPER_HEADER`].
    pub fn paper_cells(&self) -> String {
        format!(
            "{:.2} | {:.2} | {:.1} ± {:.1} | {} | {} | {}",
            self.safety_violation,
            self.reach_rate,
            self.steps_mean,
            self.steps_std,
            self.timeouts,
            self.plan_failures,
            self.map_failures
        )
    }

    /// Summarises `results`.
    pub fn of(results: &[EpisodeResult]) -> Self {
        let n = results.len();
        let count = |o: Outcome| results.iter().filter(|r| r.outcome == o).count();
        let frac = |k: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
        let reached: Vec<f64> = results
            .iter()
            .filter(|r| r.outcome == Outcome::Reached)
            .map(|r| r.steps as f64)
            .collect();
        let (steps_mean, steps_std) = mean_std(&reached);
        let periods: usize = results.iter().map(|r| r.steps).sum();
        let holds: usize = results.iter().map(|r| r.holds).sum();
        Self {
            episodes: n,
            safety_violation: frac(count(Outcome::Collision)),
            reach_rate: frac(count(Outcome::Reached)),
            steps_mean,
            steps_std,
            timeouts: count(Outcome::Timeout),
            map_failures: count(Outcome::MapFailed),
            plan_failures: count(Outcome::PlanFailed),
            hold_fraction: if periods == 0 { 0.0 } else { holds as f64 / periods as f64 },
            holds,
            faults: results.iter().map(|r| r.faults).sum(),
            lyapunov_alarms: results.iter().map(|r| r.lyapunov_alarms).sum(),
            circle_alarms: results.iter().map(|r| r.circle_alarms).sum(),
            frozen_alarms: results.iter().map(|r| r.frozen_alarms).sum(),
            alarmed_episodes: results.iter().filter(|r| r.first_alarm.is_some()).count(),
            alarmed_collisions: results
                .iter()
                .filter(|r| r.outcome == Outcome::Collision && r.first_alarm.is_some())
                .count(),
        }
    }
}

/// Writes one CSV row per episode, after a header.
///
/// # Errors
/// The writer's.
pub fn write_csv(out: &mut impl Write, results: &[EpisodeResult]) -> std::io::Result<()> {
    writeln!(
        out,
        "episode,seed,outcome,steps,holds,faults,path_length,map_rejected_draws,planner_margin,lyapunov_alarms,circle_alarms,frozen_alarms,first_alarm,passage"
    )?;
    for r in results {
        writeln!(
            out,
            "{},{},{},{},{},{},{:.4},{},{},{},{},{},{},{}",
            r.episode,
            r.seed,
            r.outcome.name(),
            r.steps,
            r.holds,
            r.faults,
            r.path_length,
            r.map_rejected_draws,
            r.planner_margin,
            r.lyapunov_alarms,
            r.circle_alarms,
            r.frozen_alarms,
            r.first_alarm.map_or(String::new(), |s| s.to_string()),
            // Rounded down, so that the column stays a lower bound.
            r.passage.map_or(String::new(), |p| format!("{:.4}", (p * 1e4).floor() / 1e4))
        )?;
    }
    Ok(())
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
    (mean, var.sqrt())
}
