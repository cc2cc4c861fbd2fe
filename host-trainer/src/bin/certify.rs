//! Quantizes a trained model, builds and checks its radius table, and writes
//! the bundle and the report.
//!
//! ```text
//! certify --robot point --model models/trained/point --out models/point.mfnl
//! certify --robot sweeping --analytic            # the exact sweeping model, report only
//! ```

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Parser;
use host_trainer::artifact::{Artifact, git_commit};
use host_trainer::export::report::write_report;
use host_trainer::export::robot::{RobotSpec, sweeping_exact};
use host_trainer::export::{ExportConfig, export_bundle};
use host_trainer::nn::Mlp;
use host_trainer::quantize::state_box::StateBox;
use host_trainer::v_function::VFunction;
use model_bundle::{OwnedBundle, OwnedProvenance};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_harness::robot::RobotKind;
use sim_harness::shipped;

/// Certify a trained model for the monitor.
#[derive(Debug, Parser)]
struct Args {
    /// Robot: sweeping, point or car.
    #[arg(long)]
    robot: RobotKind,
    /// Directory of the trained model (`v.json`, `policy.json`, `obs_box.json`, `provenance.json`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Certify sim-harness's exact sweeping model instead of a trained one.
    #[arg(long)]
    analytic: bool,
    /// Bundle file to write.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Report stem: writes `<stem>.md` and `<stem>.csv` (default `results/certify-<robot>`).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Number of table keys.
    #[arg(long, default_value_t = 64)]
    keys: usize,
    /// Random starts per key.
    #[arg(long, default_value_t = 1024)]
    starts: usize,
    /// Uniform box states of the error measurement.
    #[arg(long, default_value_t = 1_000_000)]
    error_samples: usize,
    /// Accepted states of the independent check, over all keys.
    #[arg(long, default_value_t = 1_000_000)]
    check_samples: usize,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Hidden-layer output scale over the largest calibration activation.
    #[arg(long, default_value_t = 1.1)]
    headroom: f32,
    /// Padding of each intrinsic dimension of the input box beyond its visited range, as a
    /// fraction of that range [default: the robot's, 0.25].
    #[arg(long)]
    box_margin: Option<f32>,
    /// Multiplier on the worst measured `|V_q − V_f|` that makes the stored bound b; the
    /// independent check refuses a bundle whose b it finds exceeded.
    #[arg(long, default_value_t = ExportConfig::default().bound_factor)]
    bound_factor: f32,
    /// Store this V error bound instead of the measured one, and write the
    /// bundle even where the independent check refutes it: an experiment on
    /// what a finer V would buy. The bundle's provenance says it is
    /// uncertified; never flash it. Needs --report, and refuses the shipped
    /// bundles' folder and reports, so that neither can be overwritten.
    #[arg(long, conflicts_with = "bound_factor")]
    what_if_bound: Option<f32>,
}

/// States of the visited range, as the calibration set.
const CALIBRATION_STATES: usize = 65_536;

fn main() -> Result<()> {
    let args = Args::parse();
    let spec = RobotSpec::new(args.robot);
    let (v, policy, visited, sink, provenance) = load(&args)?;
    let mut config = ExportConfig {
        error_samples: args.error_samples,
        check_samples: args.check_samples,
        seed: args.seed,
        ..ExportConfig::default()
    };
    if !(args.bound_factor.is_finite() && args.bound_factor > 0.0) {
        bail!("--bound-factor {}: must be finite and positive", args.bound_factor);
    }
    config.bound_factor = args.bound_factor;
    // export_bundle rejects a bound that is not finite and non-negative.
    if args.what_if_bound.is_some() {
        refuse_shipped_paths(&args)?;
    }
    config.what_if_bound = args.what_if_bound;
    config.quantize.headroom = args.headroom;
    config.table.keys = args.keys;
    config.table.starts = args.starts;
    config.table.seed = args.seed;
    let g = spec.goal_half_width;
    let margin = args.box_margin.unwrap_or(spec.margin);
    if !(margin.is_finite() && margin >= 0.0) {
        bail!("--box-margin {margin}: must be finite and non-negative");
    }
    let state_box = StateBox::from_ranges(&visited.0, &visited.1, g, margin)?;
    // Calibration: uniform over the visited range (the artifact keeps its
    // bounds, not the replay states themselves).
    let calib_box = StateBox::from_ranges(&visited.0, &visited.1, g, 0.0)?;
    let calib = calib_box
        .sample_matrix(&mut ChaCha8Rng::seed_from_u64(args.seed ^ 0xCA11), CALIBRATION_STATES);
    let certified = export_bundle(&v, &policy, &sink, &calib, state_box, spec.geometry, &config)?;
    // The program's own path says where it was built, not how to rerun it.
    let rest: Vec<String> = std::env::args().skip(1).collect();
    let command =
        format!("cargo run --release -p host-trainer --bin certify -- {}", rest.join(" "));
    let stem = args
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("results/certify-{}", args.robot)));
    write_report(&certified, args.robot.name(), &command, &stem)?;
    let violations: usize = certified.checks.iter().map(|c| c.violations).sum();
    let misses: usize = certified.checks.iter().map(|c| c.bound_misses).sum();
    println!(
        "{}: bound {:.5}, table in {:.2} s, check violations {violations}, bound misses {misses}, report {}.md",
        args.robot,
        certified.table.bound,
        certified.table_seconds,
        stem.display()
    );
    if violations + misses > 0 && args.what_if_bound.is_none() {
        bail!("the independent check failed: no bundle written (the report says where)");
    }
    if let Some(out) = &args.out {
        let names = spec.observation_names();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let bundle = OwnedBundle::new(spec.robot_id(), &names, provenance, certified.arrays);
        bundle.write(out).with_context(|| format!("writing {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// A what-if run may write neither into `models/` (what the simulator, codegen
/// and the firmware read) nor over the committed report of its robot.
fn refuse_shipped_paths(args: &Args) -> Result<()> {
    let Some(report) = &args.report else {
        bail!("--what-if-bound needs --report: the default report is the certified one");
    };
    let models = shipped::models_dir();
    let results = models.join("../results");
    let same_dir = |path: &Path, dir: &Path| {
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        matches!((parent.canonicalize(), dir.canonicalize()), (Ok(a), Ok(b)) if a == b)
    };
    if args.out.as_deref().is_some_and(|out| same_dir(out, &models)) {
        bail!("--what-if-bound writes an uncertified bundle: not into {}", models.display());
    }
    let certified_report = format!("certify-{}", args.robot);
    if same_dir(report, &results) && report.file_name().is_some_and(|n| *n == *certified_report) {
        bail!("--what-if-bound would overwrite the certified report {}", report.display());
    }
    Ok(())
}

/// Visited minimum and maximum per observation dimension.
type Range = (Vec<f32>, Vec<f32>);

/// What [`load`] returns.
type Loaded = (VFunction, Mlp, Range, Vec<f32>, OwnedProvenance);

/// The networks, the visited range, the training sink and the provenance.
fn load(args: &Args) -> Result<Loaded> {
    let created_by = match args.what_if_bound {
        None => format!("certify {}", env!("CARGO_PKG_VERSION")),
        Some(b) => format!("certify {} what-if b {b}: uncertified", env!("CARGO_PKG_VERSION")),
    };
    if args.analytic {
        if args.robot != RobotKind::Sweeping {
            bail!("--analytic exists for the sweeping robot only, not {}", args.robot);
        }
        let (v, pi) = sweeping_exact();
        let provenance = OwnedProvenance { seed: 0, commit: git_commit(), steps: 0, created_by };
        return Ok((v, pi, (vec![0.0; 2], vec![0.0; 2]), vec![0.0; 2], provenance));
    }
    let Some(dir) = &args.model else { bail!("give --model DIR or --analytic") };
    let artifact = Artifact::load(dir).with_context(|| format!("loading {}", dir.display()))?;
    let Some(v) = artifact.v else {
        bail!("{}: no v.json (a TD3 baseline has no V to certify)", dir.display())
    };
    if artifact.provenance.robot != args.robot {
        bail!("{} holds a {} model, not {}", dir.display(), artifact.provenance.robot, args.robot);
    }
    let p = &artifact.provenance;
    let provenance = OwnedProvenance {
        seed: p.seed,
        commit: p.git_commit.clone(),
        steps: p.steps as u64,
        created_by,
    };
    let sink = artifact.provenance.sink.clone();
    let visited = (artifact.obs_box.min, artifact.obs_box.max);
    Ok((v, artifact.policy, visited, sink, provenance))
}
