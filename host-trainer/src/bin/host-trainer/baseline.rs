//! `host-trainer baseline`: an E2E controller as the E2E or H-E2E baseline.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use host_trainer::artifact::Artifact;
use host_trainer::baseline::MlpPolicy;
use sim_harness::baseline::{self, BaselineConfig, Guidance, Noise};
use sim_harness::estimator::PositionEstimator;
use sim_harness::map::Level;
use sim_harness::metrics::{Summary, write_csv};

#[derive(clap::Args)]
pub(crate) struct BaselineArgs {
    /// Model folder of a controller trained among hazards.
    #[arg(long)]
    model: PathBuf,
    /// `e2e`: straight at the goal; `h-e2e`: along the planner's waypoints.
    #[arg(long)]
    method: Method,
    /// Map level, 1 to 3.
    #[arg(long)]
    level: u8,
    /// Episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of episode 0 (episode i uses seed + i, as `sim-harness eval` does).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Preferred planner clearance for h-e2e, metres (default: the one the monitor's
    /// evaluation uses, so both follow the same paths).
    #[arg(long, value_parser = non_negative, allow_negative_numbers = true)]
    planner_margin: Option<f64>,
    /// The room the planner prefers for h-e2e, metres (0: the shortest path; default: the
    /// monitor's evaluation's).
    #[arg(long, value_parser = non_negative, allow_negative_numbers = true)]
    planner_room: Option<f64>,
    /// Standard deviation of the position reading, metres.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative, allow_negative_numbers = true)]
    position_noise: f64,
    /// Standard deviation of every other sensor reading.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative, allow_negative_numbers = true)]
    sensor_noise: f64,
    /// The policy reads the position estimate of this gain in (0, 1], the reading fused
    /// with the odometry (`sim_harness::estimator`), as `sim-harness eval
    /// --position-filter` gives the monitor.
    #[arg(long, value_parser = gain, allow_negative_numbers = true)]
    position_filter: Option<f64>,
    /// Per-episode results.
    #[arg(long)]
    csv: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Method {
    E2e,
    #[value(name = "h-e2e")]
    HE2e,
}

fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v >= 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("{s:?} is not a finite non-negative number")),
    }
}

fn gain(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 1.0 => Ok(v),
        _ => Err(format!("{s:?} is not a gain in (0, 1]")),
    }
}

pub(crate) fn run(a: BaselineArgs) -> Result<()> {
    let level = Level::new(a.level).with_context(|| format!("bad --level {}", a.level))?;
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let model = Artifact::load(&a.model)?;
    let policy = MlpPolicy::of(&model).with_context(|| a.model.display().to_string())?;
    let robot = model.provenance.robot;
    let guidance = match a.method {
        Method::E2e => Guidance::Goal,
        Method::HE2e => Guidance::Waypoints,
    };
    let mut config = BaselineConfig::new(robot, level, guidance);
    config.planner_margin = a.planner_margin.or(config.planner_margin);
    config.planner_room = sim_harness::shipped::planner_room_arg(robot, a.planner_room);
    let filter = a.position_filter.map(PositionEstimator::new).transpose()?;
    config.noise = Noise { position: a.position_noise, sensor: a.sensor_noise, filter };
    let started = std::time::Instant::now();
    let results = baseline::evaluate(&policy, &config, a.episodes, a.seed);
    let wall = started.elapsed().as_secs_f64();
    let s = Summary::of(&results);
    println!("| robot | level | method | episodes | seed | {} | wall s |", Summary::PAPER_HEADER);
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let method = if a.method == Method::E2e { "e2e" } else { "h-e2e" };
    println!(
        "| {robot} | {} | {method} | {} | {} | {} | {wall:.1} |",
        a.level,
        s.episodes,
        a.seed,
        s.paper_cells()
    );
    if let Some(path) = &a.csv {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
        }
        let mut out = std::io::BufWriter::new(
            std::fs::File::create(path).with_context(|| path.display().to_string())?,
        );
        write_csv(&mut out, &results).with_context(|| path.display().to_string())?;
        out.flush().with_context(|| path.display().to_string())?;
    }
    Ok(())
}
