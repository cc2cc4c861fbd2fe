//! `host-trainer`: train, post-learn, evaluate, plot and benchmark.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use host_trainer::artifact::{Artifact, Provenance, git_commit};
use host_trainer::bench::UpdateBench;
use host_trainer::config::{Algo, TrainConfig, blind_columns};
use host_trainer::env::{EnvSettings, GoalEnv};
use host_trainer::evaluate::{
    LyapunovQuality, ObsBox, ReachSummary, Rollouts, collect, lyapunov_quality, quality_of,
    reach_rate,
};
use host_trainer::learner::Learner;
use host_trainer::log::{MetricLog, read_columns, superseded_path};
use host_trainer::lyapunov::RiskMargins;
use host_trainer::nn::{Matrix, Mlp};
use host_trainer::plot::{Curve, Run, plot_curves};
use host_trainer::postlearn::{PostLearnConfig, post_learn};
use host_trainer::quantize::eval::QuantEval;
use host_trainer::train::RunDir;
use host_trainer::v_function::VFunction;
use indicatif::{ProgressBar, ProgressStyle};
use model_bundle::OwnedBundle;
use sim_harness::robot::RobotKind;

mod baseline;

/// Seed offsets of the final measurements, so that every model of a robot is measured on the
/// same episodes and goals.
const REACH_SEED: u64 = 1_000;
const QUALITY_SEED: u64 = 2_000;

#[derive(Parser)]
#[command(version, about = "Co-learning of a policy and its Twin Neural Lyapunov Function")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a controller (and V when co-learning), then measure and save it.
    Train(TrainArgs),
    /// Fit V and the Lyapunov-Q to a frozen controller.
    Postlearn(PostArgs),
    /// Reach rate and Lyapunov quality of a saved model.
    Eval(EvalArgs),
    /// Draw training curves from CSV logs.
    Plot(PlotArgs),
    /// Full co-learning updates per second.
    Bench(BenchArgs),
    /// Run an E2E controller (trained with `[hazards]`) as the E2E or H-E2E baseline in the
    /// evaluation's seeded maps.
    Baseline(baseline::BaselineArgs),
}

#[derive(clap::Args)]
struct TrainArgs {
    /// Robot (defaults come from it); overrides the TOML file.
    #[arg(long)]
    robot: Option<RobotKind>,
    /// Learner: colearn, td3 or ppo.
    #[arg(long, value_parser = parse_algo)]
    algo: Option<Algo>,
    /// Environment steps.
    #[arg(long)]
    steps: Option<usize>,
    /// Seed.
    #[arg(long)]
    seed: Option<u64>,
    /// TOML configuration; fields it omits come from the robot's defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run folder: train.csv, checkpoint.bin, config.toml, model/.
    #[arg(long)]
    out: PathBuf,
    /// Continue from `<out>/checkpoint.bin` (with `--steps`, to a new total). Log rows written
    /// after that checkpoint move to `<out>/train.superseded.csv`.
    #[arg(long)]
    resume: bool,
    /// Also copy the saved model here (e.g. models/trained/point).
    #[arg(long)]
    export: Option<PathBuf>,
    /// Episodes of the final reach-rate measurement.
    #[arg(long, default_value_t = 1000)]
    eval_episodes: usize,
    /// Transitions of the final Lyapunov-quality measurement.
    #[arg(long, default_value_t = 100_000)]
    eval_transitions: usize,
}

#[derive(clap::Args)]
struct PostArgs {
    /// Folder with the frozen controller's policy.json (and provenance.json).
    #[arg(long)]
    model: PathBuf,
    /// Output folder of the post-learned model.
    #[arg(long)]
    out: PathBuf,
    /// Transitions of training data.
    #[arg(long, default_value_t = 200_000)]
    transitions: usize,
    /// V updates.
    #[arg(long, default_value_t = 20_000)]
    updates: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = 256)]
    batch_size: usize,
    /// Seed of the data and the initialisation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Transitions of the Lyapunov-quality measurement.
    #[arg(long, default_value_t = 100_000)]
    eval_transitions: usize,
    /// Constant decrease margin (default: the controller's training config).
    #[arg(long)]
    margin: Option<f32>,
    /// Weight of the rest-state term (default: the controller's training config).
    #[arg(long)]
    rest_weight: Option<f32>,
    /// Observation entry V ignores, repeatable: a sensor or `sensor.i` (default: the
    /// controller's training config).
    #[arg(long = "v-blind")]
    v_blind: Vec<String>,
    /// Slope of the goal floor, V per metre of goal distance over the certified box (default:
    /// no floor).
    #[arg(long, conflicts_with = "goal_cone")]
    goal_floor: Option<f32>,
    /// Forms V as the cone |net| + K·‖g‖, with K in V per metre of goal distance (default: V is
    /// the network's output).
    #[arg(long, value_name = "K", value_parser = positive_f32)]
    goal_cone: Option<f32>,
}

fn positive_f32(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(k) if k.is_finite() && k > 0.0 => Ok(k),
        Ok(k) => Err(format!("{k} is not a finite positive slope")),
        Err(e) => Err(e.to_string()),
    }
}

#[derive(clap::Args)]
struct EvalArgs {
    /// Model folder.
    #[arg(long)]
    model: PathBuf,
    /// Reach-rate episodes.
    #[arg(long, default_value_t = 1000)]
    episodes: usize,
    /// Lyapunov-quality transitions.
    #[arg(long, default_value_t = 100_000)]
    transitions: usize,
    /// Seed (the training seed reproduces the numbers stored at export).
    #[arg(long)]
    seed: Option<u64>,
    /// Also print where V fails (by distance to the goal, step length, receding steps).
    #[arg(long)]
    breakdown: bool,
    /// Also measure the int8 V of this bundle (a `certify` output of the model) on the
    /// same transitions.
    #[arg(long)]
    bundle: Option<PathBuf>,
}

#[derive(clap::Args)]
struct PlotArgs {
    /// `label=path/to/train.csv`, repeatable; runs that share a label are drawn as their mean
    /// with a min-max band.
    #[arg(long = "run", required = true)]
    runs: Vec<String>,
    /// Column to plot against env_steps.
    #[arg(long, default_value = "eval_return")]
    y: String,
    /// Picture (.svg).
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Robot whose default sizes are timed.
    #[arg(long, default_value = "point")]
    robot: RobotKind,
    /// Timed updates.
    #[arg(long, default_value_t = 300)]
    iters: usize,
    /// Batch size (default: the robot's).
    #[arg(long)]
    batch_size: Option<usize>,
}

fn parse_algo(s: &str) -> Result<Algo, String> {
    match s {
        "colearn" => Ok(Algo::Colearn),
        "td3" => Ok(Algo::Td3),
        "ppo" => Ok(Algo::Ppo),
        _ => Err(format!("unknown algo {s:?}: expected colearn, td3 or ppo")),
    }
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Train(a) => train(a),
        Command::Postlearn(a) => postlearn(a),
        Command::Eval(a) => eval(a),
        Command::Plot(a) => plot(a),
        Command::Bench(a) => bench(a),
        Command::Baseline(a) => baseline::run(a),
    }
}

fn config_of(a: &TrainArgs) -> Result<TrainConfig> {
    let mut c = match (&a.config, a.robot) {
        (Some(path), _) => TrainConfig::from_toml_file(path)?,
        (None, Some(robot)) => TrainConfig::defaults(robot, a.algo.unwrap_or(Algo::Colearn)),
        (None, None) => bail!("give --robot or --config"),
    };
    if let Some(r) = a.robot.filter(|r| *r != c.robot) {
        let algo = a.algo.unwrap_or(c.algo);
        c = TrainConfig { seed: c.seed, steps: c.steps, ..TrainConfig::defaults(r, algo) };
    }
    c.algo = a.algo.unwrap_or(c.algo);
    c.steps = a.steps.unwrap_or(c.steps);
    c.seed = a.seed.unwrap_or(c.seed);
    c.validate()?;
    Ok(c)
}

fn train(a: TrainArgs) -> Result<()> {
    let dir = RunDir(a.out.clone());
    std::fs::create_dir_all(&dir.0).with_context(|| format!("creating {}", dir.0.display()))?;
    let mut trainer = if a.resume {
        // The run's own config says which learner wrote the checkpoint.
        let algo = TrainConfig::from_toml_file(&dir.config())?.algo;
        let mut t = Learner::load(&dir.checkpoint(), algo)?;
        if let Some(s) = a.steps {
            t.config_mut().steps = s;
        }
        t
    } else {
        let _ = std::fs::remove_file(dir.log());
        let _ = std::fs::remove_file(superseded_path(&dir.log()));
        Learner::new(config_of(&a)?)?
    };
    std::fs::write(dir.config(), trainer.config().to_toml())
        .with_context(|| dir.config().display().to_string())?;
    let mut log = MetricLog::resume(&dir.log(), trainer.env_steps())?;
    let bar = ProgressBar::new(trainer.config().steps as u64);
    bar.set_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} {per_sec} eta {eta} {msg}",
    )?);
    bar.set_position(trainer.env_steps() as u64);
    trainer.run(&mut log, Some(&dir.checkpoint()), &mut |steps, msg| {
        bar.set_position(steps as u64);
        if !msg.is_empty() {
            bar.set_message(msg.to_owned());
        }
    })?;
    bar.finish();
    let c = trainer.config();
    let policy = trainer.export_policy();
    let v = trainer.export_v();
    let provenance = Provenance {
        robot: c.robot,
        algo: c.algo.name().into(),
        seed: c.seed,
        steps: trainer.env_steps(),
        git_commit: git_commit(),
        sink: trainer.sink().to_vec(),
        abs_v_sink: None,
        reach: None,
        lyapunov: None,
        config: c.to_toml(),
    };
    println!("wall seconds (training): {:.1}", trainer.elapsed());
    let art = measure(
        policy,
        v,
        provenance,
        EnvSettings::from_config(c),
        c.seed,
        a.eval_episodes,
        a.eval_transitions,
    );
    art.save(&dir.0.join("model"))?;
    if let Some(export) = &a.export {
        art.save(export)?;
    }
    Ok(())
}

/// Measures reach rate, Lyapunov quality and the observation box, and prints them.
fn measure(
    policy: Mlp,
    v: Option<VFunction>,
    mut provenance: Provenance,
    env: EnvSettings,
    seed: u64,
    episodes: usize,
    transitions: usize,
) -> Artifact {
    let robot = provenance.robot;
    let reach =
        (episodes > 0).then(|| reach_rate(&policy, robot, env, episodes, seed + REACH_SEED));
    let data = collect(&policy, robot, env, transitions.max(1), seed + QUALITY_SEED);
    let lyapunov = v.as_ref().map(|v| lyapunov_quality(v, &data, &provenance.sink));
    provenance.abs_v_sink = lyapunov.map(|q| q.abs_v_sink);
    provenance.reach = reach;
    provenance.lyapunov = lyapunov;
    print_measures(reach.as_ref(), lyapunov.as_ref());
    Artifact { policy, v, obs_box: ObsBox::of(&data.obs), provenance }
}

fn print_measures(reach: Option<&ReachSummary>, q: Option<&LyapunovQuality>) {
    if let Some(r) = reach {
        println!(
            "reach rate {:.4} over {} episodes, mean return {:.2}, mean steps {:.1}",
            r.reach_rate, r.episodes, r.mean_return, r.mean_steps_reached
        );
    }
    if let Some(q) = q {
        println!(
            "lyapunov over {} transitions: V(s)>0 {:.5}  V(s')>0 {:.5}  decrease {:.5}  all {:.5}  |V(s_o)| {:.2e}",
            q.transitions, q.positive_s, q.positive_next, q.decrease, q.satisfied, q.abs_v_sink
        );
    }
}

fn env_of(model: &Artifact) -> Result<EnvSettings> {
    let c: TrainConfig =
        toml::from_str(&model.provenance.config).context("provenance.json: config")?;
    Ok(EnvSettings::from_config(&c))
}

fn postlearn(a: PostArgs) -> Result<()> {
    let model = Artifact::load(&a.model)?;
    let env = env_of(&model)?;
    let c: TrainConfig = toml::from_str(&model.provenance.config)?;
    let robot = model.provenance.robot;
    let cfg = PostLearnConfig {
        robot,
        env,
        transitions: a.transitions,
        updates: a.updates,
        batch_size: a.batch_size,
        hidden: TrainConfig::defaults(robot, Algo::Colearn).lyap_hidden,
        lr: c.lr_lyap,
        margins: RiskMargins {
            decrease: a.margin.unwrap_or(c.lyap_margin),
            positive: c.lyap_pos_margin,
        },
        rest: (
            a.rest_weight.unwrap_or(c.lyap_rest_weight),
            TrainConfig::defaults(robot, Algo::Colearn).lyap_rest_states,
        ),
        blind: blind_columns(robot, if a.v_blind.is_empty() { &c.lyap_blind } else { &a.v_blind })?,
        floor_slope: a.goal_floor,
        cone_slope: a.goal_cone,
        seed: a.seed,
    };
    let t = std::time::Instant::now();
    let fitted = post_learn(&model.policy, &cfg);
    println!(
        "post-learned V in {:.1} s, final batch satisfaction {:.5}",
        t.elapsed().as_secs_f64(),
        fitted.final_batch_satisfied
    );
    let provenance = Provenance {
        algo: {
            let base = controller_algo(&model.provenance.algo);
            match (a.goal_floor, a.goal_cone) {
                (Some(k), _) => format!("postlearn({base}, goal floor {k})"),
                (_, Some(k)) => format!("postlearn({base}, goal cone {k})"),
                (None, None) => format!("postlearn({base})"),
            }
        },
        steps: a.updates,
        git_commit: git_commit(),
        sink: fitted.sink.clone(),
        ..model.provenance.clone()
    };
    let art = measure(
        model.policy,
        Some(fitted.v),
        provenance,
        env,
        model.provenance.seed,
        0,
        a.eval_transitions,
    );
    art.save(&a.out)?;
    Ok(())
}

/// The algorithm that trained the controller of a model labelled `algo`: a post-learned
/// model keeps its controller and only replaces V, so `postlearn(colearn, …)` names `colearn`.
fn controller_algo(algo: &str) -> &str {
    match algo.strip_prefix("postlearn(") {
        Some(inner) => controller_algo(inner.split([',', ')']).next().unwrap_or(inner)),
        None => algo,
    }
}

fn eval(a: EvalArgs) -> Result<()> {
    let model = Artifact::load(&a.model)?;
    let env = env_of(&model)?;
    let seed = a.seed.unwrap_or(model.provenance.seed);
    let sink = GoalEnv::new(model.provenance.robot, env).sink_obs();
    check_dims(&model.policy, sink.len(), &a.model)?;
    // The breakdown and the int8 comparison read the same transitions, collected once.
    let robot = model.provenance.robot;
    let data = (a.breakdown || a.bundle.is_some())
        .then(|| collect(&model.policy, robot, env, a.transitions.max(1), seed + QUALITY_SEED));
    if let (true, Some(v), Some(data)) = (a.breakdown, &model.v, &data) {
        print!("{}", host_trainer::diagnose::format(&host_trainer::diagnose::breakdown(v, data)));
    }
    if let (Some(path), Some(data)) = (&a.bundle, &data) {
        compare_quantized(path, data, model.v.as_ref(), &model.provenance.sink)?;
    }
    let art =
        measure(model.policy, model.v, model.provenance, env, seed, a.episodes, a.transitions);
    println!("{}", serde_json::to_string_pretty(&art.provenance.lyapunov)?);
    Ok(())
}

/// Table III's numbers for the int8 V of the bundle at `path` and for the float `v`, on the
/// transitions whose both states lie in the bundle's input box (the monitor rejects the others).
fn compare_quantized(
    path: &Path,
    data: &Rollouts,
    v: Option<&VFunction>,
    sink: &[f32],
) -> Result<()> {
    let bundle = OwnedBundle::read(path)?;
    let q = QuantEval::new(&bundle.arrays)?;
    let (mut vs, mut vn, mut inside) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..data.obs.rows {
        if let (Ok(a), Ok(b)) = (q.value(data.obs.row(r)), q.value(data.next_obs.row(r))) {
            vs.push(a);
            vn.push(b);
            inside.push(r);
        }
    }
    println!(
        "{} of {} transitions inside the input box of {}",
        inside.len(),
        data.obs.rows,
        path.display()
    );
    let ties = vs.iter().zip(&vn).filter(|(a, b)| a == b).count();
    println!("int8 V ({ties} transitions with V(s') = V(s), counted as no decrease):");
    print_measures(None, Some(&quality_of(&vs, &vn, q.value(sink)?)));
    if let Some(v) = v {
        let rows = |m: &Matrix| {
            let mut out = Matrix::zeros(inside.len(), m.cols);
            inside.iter().enumerate().for_each(|(i, &r)| out.row_mut(i).copy_from_slice(m.row(r)));
            v.forward(&out).data
        };
        let at_sink = v.forward(&Matrix::from_rows(1, sink.len(), sink.to_vec())).data[0];
        println!("float V, the same transitions:");
        print_measures(None, Some(&quality_of(&rows(&data.obs), &rows(&data.next_obs), at_sink)));
    }
    Ok(())
}

fn check_dims(policy: &Mlp, obs_dim: usize, path: &Path) -> Result<()> {
    if policy.inputs() != obs_dim {
        bail!(
            "{}: policy takes {} inputs, the robot observes {obs_dim}",
            path.display(),
            policy.inputs()
        );
    }
    Ok(())
}

fn plot(a: PlotArgs) -> Result<()> {
    // Runs that share a label are seeds of one method: one mean curve with its band.
    let mut groups: Vec<(String, Vec<Run>)> = Vec::new();
    for run in &a.runs {
        let (label, path) =
            run.split_once('=').with_context(|| format!("--run {run:?}: expected label=path"))?;
        let points = read_columns(Path::new(path), "env_steps", &a.y)?;
        match groups.iter_mut().find(|(l, _)| l == label) {
            Some((_, runs)) => runs.push(points),
            None => groups.push((label.into(), vec![points])),
        }
    }
    let curves: Vec<Curve> = groups.iter().map(|(l, runs)| Curve::mean_of(l, runs)).collect();
    plot_curves(&curves, &a.y, &a.out)?;
    println!("wrote {}", a.out.display());
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
    let mut c = TrainConfig::defaults(a.robot, Algo::Colearn);
    c.batch_size = a.batch_size.unwrap_or(c.batch_size);
    let ups = UpdateBench::new(&c).updates_per_second(a.iters);
    println!("robot={} batch={} updates_per_s={ups:.1}", a.robot, c.batch_size);
    Ok(())
}
