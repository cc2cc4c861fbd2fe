//! The command-line tool: closed-loop evaluations and trajectory pictures.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};
use monitor_core::Checks;
use sim_harness::analytic;
use sim_harness::board::{DropoutMode, Hardware, Stuck, StuckSensor};
use sim_harness::episode::EpisodeConfig;
use sim_harness::evaluation::evaluate;
use sim_harness::map::{Level, Map};
use sim_harness::metrics::{self, EpisodeResult, Summary};
use sim_harness::planner::Algorithm;
use sim_harness::plot::plot_episode;
use sim_harness::robot::RobotKind;
use sim_harness::shipped;
use sim_harness::trace::TraceLine;

#[derive(Debug, Parser)]
#[command(
    name = "sim-harness",
    version,
    about = "Closed-loop evaluation of the neural Lyapunov monitor"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run seeded episodes and print the paper's metrics.
    Eval(Box<EvalArgs>),
    /// Draw one traced episode: hazards, path, certified circles and track.
    Plot(PlotArgs),
}

#[derive(Debug, Args)]
struct EvalArgs {
    /// The robot: sweeping, point or car.
    #[arg(long)]
    robot: RobotKind,
    /// Map level, 1 to 3.
    #[arg(long, default_value_t = 1)]
    level: u8,
    /// Run every episode on this map file (TOML or JSON) instead of seeded maps.
    #[arg(long)]
    map: Option<PathBuf>,
    /// The model bundle to run [default: the shipped `models/<robot>.mfnl`].
    #[arg(long)]
    model: Option<PathBuf>,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of episode 0; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The planner.
    #[arg(long, value_enum, default_value_t = PlannerArg::RrtStar)]
    planner: PlannerArg,
    /// Planner clearance beyond robot and hazard radius, metres [default: what
    /// the shipped model needs].
    #[arg(long)]
    planner_margin: Option<f64>,
    /// The room the planner prefers beyond that clearance, metres, as a toll on narrower
    /// stretches (0: the shortest path) [default: half a body clearance, as the shipped
    /// runs use].
    #[arg(long, value_parser = non_negative, allow_negative_numbers = true)]
    planner_room: Option<f64>,
    /// Write one CSV row per episode here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write a JSON-lines trace of every step here (see docs/TRACE.md).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Standard deviation of the position reading, metres.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative, allow_negative_numbers = true)]
    position_noise: f64,
    /// Standard deviation of the other sensor readings.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative, allow_negative_numbers = true)]
    sensor_noise: f64,
    /// Probability of a dropped sensor frame, in [0, 1].
    #[arg(long, default_value_t = 0.0, value_parser = probability, allow_negative_numbers = true)]
    dropout: f64,
    /// What a dropped frame reads as: the previous frame, or NaN.
    #[arg(long, value_enum, default_value_t = DropoutArg::Stale)]
    dropout_mode: DropoutArg,
    /// Actuator limit as a fraction of full range, in (0, 1].
    #[arg(long, default_value_t = 1.0, value_parser = fraction, allow_negative_numbers = true)]
    saturation: f64,
    /// A stuck sensor: from this control period on (from 0), the sensor of
    /// `--stuck-sensor` keeps its reading.
    #[arg(long)]
    stuck_at: Option<usize>,
    /// The sensor that `--stuck-at` freezes.
    #[arg(long, value_enum, default_value_t = StuckArg::Intrinsic, requires = "stuck_at")]
    stuck_sensor: StuckArg,
    /// Control delay: the actuators apply the action decided this many periods
    /// earlier.
    #[arg(
        long,
        default_value_t = 0,
        value_parser = clap::value_parser!(u16).range(0..=1000),
        allow_negative_numbers = true
    )]
    delay: u16,
    /// Constant error of the position reading, metres: `X,Y`.
    #[arg(long, value_parser = offset, allow_hyphen_values = true)]
    position_offset: Option<[f64; 2]>,
    /// Feed the monitor the board's position estimate, the reading fused with
    /// the odometry at this gain in (0, 1] (the sweeping robot's odometry is its commands; see
    /// `sim_harness::estimator`), instead of the raw reading.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true)]
    position_filter: Option<f64>,
    /// Turn the monitor's runtime checks of the certificate off.
    #[arg(long, conflicts_with_all = ["v_rise_bounds", "no_circle_check", "frozen_steps"])]
    no_checks: bool,
    /// Tolerance of the Lyapunov check, in multiples of the model's V error
    /// bound (`inf` turns that check off) [default: monitor-core's].
    #[arg(long, value_parser = non_negative_or_inf, allow_negative_numbers = true)]
    v_rise_bounds: Option<f32>,
    /// Turn the certified-circle check off.
    #[arg(long)]
    no_circle_check: bool,
    /// Repeated position readings under a driving action that raise the
    /// frozen-position alarm (0 turns that check off) [default: monitor-core's].
    #[arg(long, allow_negative_numbers = true)]
    frozen_steps: Option<u16>,
    /// Clearance every certified circle keeps from the hazards beyond robot
    /// and hazard radius, metres, in place of the model's: the bound of a
    /// position error that no check can see (an offset) [default: the model's].
    #[arg(long, value_parser = non_negative, allow_negative_numbers = true)]
    safety_margin: Option<f64>,
    /// Worker threads (0: one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PlannerArg {
    Rrt,
    RrtStar,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum DropoutArg {
    /// The previous frame again.
    Stale,
    /// A NaN frame, which the monitor rejects.
    Nan,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum StuckArg {
    /// The whole intrinsic observation.
    Intrinsic,
    /// The position.
    Position,
}

fn parse_f64(s: &str) -> Result<f64, String> {
    let x: f64 = s.trim().parse().map_err(|e| format!("not a number: {e}"))?;
    if x.is_nan() { Err("NaN is not allowed".into()) } else { Ok(x) }
}

/// A finite, non-negative value (a standard deviation).
fn non_negative(s: &str) -> Result<f64, String> {
    let x = parse_f64(s)?;
    if x.is_finite() && x >= 0.0 { Ok(x) } else { Err("must be finite and non-negative".into()) }
}

/// A probability in [0, 1].
fn probability(s: &str) -> Result<f64, String> {
    let x = parse_f64(s)?;
    if (0.0..=1.0).contains(&x) { Ok(x) } else { Err("must lie in [0, 1]".into()) }
}

/// A fraction in (0, 1].
fn fraction(s: &str) -> Result<f64, String> {
    let x = parse_f64(s)?;
    if x > 0.0 && x <= 1.0 { Ok(x) } else { Err("must lie in (0, 1]".into()) }
}

/// A non-negative `f32`, `inf` allowed.
fn non_negative_or_inf(s: &str) -> Result<f32, String> {
    let x = parse_f64(s)?;
    if x >= 0.0 { Ok(x as f32) } else { Err("must be non-negative (or inf)".into()) }
}

/// `X,Y` in metres, both finite.
fn offset(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [x, y] = parts.as_slice() else {
        return Err("expected X,Y in metres".into());
    };
    let (x, y) = (parse_f64(x)?, parse_f64(y)?);
    if x.is_finite() && y.is_finite() { Ok([x, y]) } else { Err("must be finite".into()) }
}

#[derive(Debug, Args)]
struct PlotArgs {
    /// A trace written by `eval --trace`.
    #[arg(long)]
    trace: PathBuf,
    /// The episode to draw.
    #[arg(long, default_value_t = 0)]
    episode: usize,
    /// Output picture, .svg or .png.
    #[arg(long)]
    out: PathBuf,
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Eval(args) => eval(&args),
        Command::Plot(args) => plot(&args),
    }
}

/// The board of the arguments; clap has checked every value's range.
fn hardware(args: &EvalArgs) -> Hardware {
    Hardware {
        position_noise: args.position_noise,
        sensor_noise: args.sensor_noise,
        resolution: 0.0,
        dropout: args.dropout,
        dropout_mode: match args.dropout_mode {
            DropoutArg::Stale => DropoutMode::Stale,
            DropoutArg::Nan => DropoutMode::Nan,
        },
        saturation: args.saturation,
        stuck: args.stuck_at.map(|from| Stuck {
            sensor: match args.stuck_sensor {
                StuckArg::Intrinsic => StuckSensor::Intrinsic,
                StuckArg::Position => StuckSensor::Position,
            },
            from,
        }),
        delay: usize::from(args.delay),
        position_offset: args.position_offset.unwrap_or([0.0; 2]),
        position_filter: args.position_filter,
    }
}

/// The monitor's runtime checks of the arguments.
fn checks(args: &EvalArgs) -> Result<Checks> {
    let checks = if args.no_checks {
        Checks::OFF
    } else {
        Checks {
            v_rise_bounds: args.v_rise_bounds.unwrap_or(Checks::DEFAULT.v_rise_bounds),
            circle: !args.no_circle_check,
            frozen_steps: args.frozen_steps.unwrap_or(Checks::DEFAULT.frozen_steps),
        }
    };
    checks.validate().context("--v-rise-bounds")?;
    Ok(checks)
}

fn eval(args: &EvalArgs) -> Result<()> {
    let level = Level::new(args.level).with_context(|| format!("bad --level {}", args.level))?;
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let map = match &args.map {
        Some(path) => Some(Arc::new(load_map(path, args.robot)?)),
        None => None,
    };
    let half_extent = map.as_ref().map_or(level.half_extent(args.robot), |m| {
        let b = m.bounds();
        b.lower.iter().chain(&b.upper).fold(0.0f64, |h, c| h.max(c.abs()))
    });
    let path = args.model.clone().unwrap_or_else(|| shipped::default_bundle(args.robot));
    let bundle = shipped::load(&path, args.robot, half_extent)
        .with_context(|| format!("loading the model for the {} robot", args.robot))?;
    let mut model = bundle.arrays.view();
    if let Some(margin) = args.safety_margin {
        model.geometry.safety_margin = margin as f32;
        model.validate().context("--safety-margin")?;
    }
    let config = EpisodeConfig {
        map,
        robot: args.robot,
        level,
        algorithm: match args.planner {
            PlannerArg::Rrt => Algorithm::Rrt,
            PlannerArg::RrtStar => Algorithm::RrtStar,
        },
        planner_margin: Some(args.planner_margin.unwrap_or(shipped::planner_margin(args.robot))),
        planner_room: shipped::planner_room_arg(args.robot, args.planner_room),
        hardware: hardware(args),
        search: analytic::search_config(args.robot),
        checks: checks(args)?,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?;
    let started = Instant::now();
    let evaluation = pool.install(|| {
        evaluate(&model, &config, args.episodes, args.seed, args.trace.is_some(), true)
    })?;
    let wall = started.elapsed();
    print_summary(args, &Summary::of(&evaluation.results), wall.as_secs_f64());
    if let Some(path) = &args.csv {
        write_csv(path, &evaluation.results)?;
    }
    if let Some(path) = &args.trace {
        write_trace(path, &evaluation.trace)?;
    }
    Ok(())
}

fn load_map(path: &Path, robot: RobotKind) -> Result<Map> {
    let map = Map::load(path).with_context(|| format!("loading map {}", path.display()))?;
    if map.robot() != robot {
        bail!("map {} is for the {} robot, not {robot}", path.display(), map.robot());
    }
    Ok(map)
}

fn print_summary(args: &EvalArgs, s: &Summary, wall: f64) {
    println!(
        "| robot | level | episodes | seed | {} | hold fraction | faults | wall s | holds | V-rise alarms | circle alarms | frozen alarms | alarmed episodes | alarmed collisions |",
        Summary::PAPER_HEADER
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {} | {} | {} | {} | {} | {:.3} | {} | {:.1} | {} | {} | {} | {} | {} | {} |",
        args.robot,
        args.level,
        s.episodes,
        args.seed,
        s.paper_cells(),
        s.hold_fraction,
        s.faults,
        wall,
        s.holds,
        s.lyapunov_alarms,
        s.circle_alarms,
        s.frozen_alarms,
        s.alarmed_episodes,
        s.alarmed_collisions
    );
}

/// Creates `path` for writing, and its folder if need be.
fn create(path: &Path) -> Result<BufWriter<File>> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(BufWriter::new(File::create(path).with_context(|| format!("creating {}", path.display()))?))
}

fn write_csv(path: &Path, results: &[EpisodeResult]) -> Result<()> {
    let mut out = create(path)?;
    metrics::write_csv(&mut out, results)?;
    out.flush().with_context(|| format!("writing {}", path.display()))
}

fn write_trace(path: &Path, trace: &[TraceLine]) -> Result<()> {
    let mut out = create(path)?;
    for line in trace {
        serde_json::to_writer(&mut out, line)?;
        out.write_all(b"\n")?;
    }
    out.flush().with_context(|| format!("writing {}", path.display()))
}

fn plot(args: &PlotArgs) -> Result<()> {
    let file =
        File::open(&args.trace).with_context(|| format!("opening {}", args.trace.display()))?;
    let mut lines = Vec::new();
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", args.trace.display()))?;
        let parsed: TraceLine = serde_json::from_str(&line)
            .with_context(|| format!("{}:{}: not a trace line", args.trace.display(), i + 1))?;
        lines.push(parsed);
    }
    plot_episode(&lines, args.episode, &args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}
