//! The models that ship in `models/`, each a bundle (`X.mfnl`) with its
//! generated source (`X.rs`):
//! 1. every generated file is current with its bundle;
//! 2. the generated static model, compiled in here, decides bit for bit as the
//!    model decoded from its bundle, step after step on seeded inputs;
//! 3. the sweeping bundle is current with sim-harness's analytic model.
//!
//! `BLESS=1 cargo test --test shipped_models` rewrites `models/sweeping.mfnl`
//! from the analytic model and regenerates every `models/*.rs`.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;

use model_bundle::{OwnedBundle, OwnedProvenance};
use monitor_core::{Model, Monitor, Point, RobotId, Status, StepInput, StepOutput};
use sim_harness::analytic::{search_config, sweeping_model};
use sim_harness::robot::RobotKind;

/// A shipped model compiled in from its generated source.
struct Shipped {
    name: &'static str,
    model: &'static Model<'static>,
    robot: &'static str,
    observation: &'static [&'static str],
    provenance: &'static monitor_core::bundle::Provenance<'static>,
}

/// Compiles in `models/NAME.rs` for each name: shipping a model is adding
/// its name here.
macro_rules! shipped {
    ($($name:ident),* $(,)?) => {
        $(mod $name {
            include!(concat!("../models/", stringify!($name), ".rs"));
        })*
        static SHIPPED: &[Shipped] = &[$(Shipped {
            name: stringify!($name),
            model: &$name::MODEL,
            robot: $name::ROBOT,
            observation: &$name::OBSERVATION,
            provenance: &$name::PROVENANCE,
        }),*];
    };
}

shipped!(sweeping, point, car);

/// The sweeping model's workspace bound: the level-3 map, [-4, 4]², with a
/// metre to spare, as `sim-harness eval` builds it.
const SWEEPING_WORKSPACE_BOUND: f32 = 5.0;

/// Serialises the tests that read and (under BLESS) write `models/`.
static FILES: Mutex<()> = Mutex::new(());

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

fn bless() -> bool {
    std::env::var_os("BLESS").is_some()
}

/// Names of the bundles in `models/`, sorted.
fn bundles() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(models_dir())
        .unwrap()
        .filter_map(|e| {
            let path = e.unwrap().path();
            let stem = path.file_stem()?.to_str()?.to_owned();
            (path.extension()? == "mfnl").then_some(stem)
        })
        .collect();
    names.sort();
    names
}

fn command(name: &str) -> String {
    format!("codegen models/{name}.mfnl --out models/{name}.rs")
}

#[test]
fn generated_sources_are_current_and_compiled_in() {
    let _files = FILES.lock().unwrap_or_else(|e| e.into_inner());
    let names = bundles();
    assert!(names.iter().any(|n| n == "sweeping"), "models/sweeping.mfnl is missing");
    for name in &names {
        let bundle = OwnedBundle::read(models_dir().join(format!("{name}.mfnl"))).unwrap();
        let options = codegen::Options::new(command(name));
        let expected = codegen::rust_source(&bundle.view(), &options);
        let path = models_dir().join(format!("{name}.rs"));
        if bless() {
            std::fs::write(&path, &expected).unwrap();
        }
        let current = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            current == expected,
            "stale: run `cargo run -p codegen -- {}`",
            &command(name)[8..]
        );
        assert!(
            SHIPPED.iter().any(|s| s.name == name),
            "models/{name}.rs is not compiled in: add `{name}` to `shipped!` in tests/shipped_models.rs"
        );
    }
    for shipped in SHIPPED {
        assert!(names.iter().any(|n| n == shipped.name), "models/{}.mfnl is missing", shipped.name);
    }
}

#[test]
fn sweeping_bundle_is_current_with_the_analytic_model() {
    let _files = FILES.lock().unwrap_or_else(|e| e.into_inner());
    let provenance = OwnedProvenance {
        seed: 0,
        commit: String::new(),
        steps: 0,
        created_by: "sim-harness analytic::sweeping_model, exact and untrained".into(),
    };
    let arrays = sweeping_model(SWEEPING_WORKSPACE_BOUND).unwrap();
    let bundle = OwnedBundle::new(RobotId::Sweeping, &["goal.x", "goal.y"], provenance, arrays);
    let path = models_dir().join("sweeping.mfnl");
    if bless() {
        bundle.write(&path).unwrap();
        let source =
            codegen::rust_source(&bundle.view(), &codegen::Options::new(command("sweeping")));
        std::fs::write(models_dir().join("sweeping.rs"), source).unwrap();
    }
    let shipped = std::fs::read(&path).unwrap_or_default();
    assert!(
        shipped == bundle.encode().unwrap(),
        "models/sweeping.mfnl is stale against sim_harness::analytic::sweeping_model: \
         rerun with BLESS=1 cargo test --test shipped_models"
    );
}

/// SplitMix64, so the inputs never depend on a crate's RNG version.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next() >> 40) as f32 / (1u64 << 24) as f32)
    }

    fn point(&mut self, half: f32) -> Point {
        Point::new(self.range(-half, half), self.range(-half, half))
    }
}

/// Every bit of a step's output, for exact comparison (NaN included).
fn fingerprint(out: &StepOutput) -> Vec<u64> {
    let (d, t) = (&out.decision, &out.telemetry);
    let mut bits: Vec<u64> = [d.sink.x, d.sink.y, d.radius, t.v].map(|x| x.to_bits().into()).into();
    bits.extend(d.action.as_slice().iter().map(|a| u64::from(a.to_bits())));
    bits.push(d.level.map_or(u64::MAX, u64::from));
    bits.extend([t.step, t.held_for, t.hazard_tests].map(u64::from));
    bits.extend([t.candidates, t.v_evaluations].map(u64::from));
    bits
}

/// Steps per seeded episode.
const STEPS: usize = 300;

/// Steps of one replay that tracked a certified sink, and that faulted.
#[derive(Debug, Default)]
struct Counts {
    tracked: usize,
    faults: usize,
}

/// A seeded episode: a random path among random hazards, the robot following
/// the action with noise, and now and then a rejected input.
fn replay(name: &str, a: &Model<'_>, b: &Model<'_>, robot: RobotKind, seed: u64) -> Counts {
    let config = search_config(robot);
    let mut left: Monitor<'_, 16, 64, 256> = Monitor::new(a, config).unwrap();
    let mut right: Monitor<'_, 16, 64, 256> = Monitor::new(b, config).unwrap();
    let mut rng = Rng(seed);
    let half = 0.5 * a.geometry.workspace_bound;
    let path: Vec<Point> = (0..2 + rng.next() % 6).map(|_| rng.point(half)).collect();
    left.set_path(&path).unwrap();
    right.set_path(&path).unwrap();
    let hazards: Vec<Point> = (0..rng.next() % 24).map(|_| rng.point(half)).collect();
    let steps: Vec<f32> = a.scaling.inv_step.iter().skip(2).map(|s| 100.0 / s).collect();
    let mut position = path[0] + Point::new(rng.range(-0.02, 0.02), rng.range(-0.02, 0.02));
    let (mut tracked, mut faults) = (0, 0);
    for step in 0..STEPS {
        let mut intrinsic: Vec<f32> = steps.iter().map(|&s| rng.range(-s, s)).collect();
        if let Some(x) = intrinsic.first_mut().filter(|_| rng.next().is_multiple_of(50)) {
            *x = f32::NAN;
        }
        // Now and then a sensor glitch: the monitor must fault alike on both.
        let glitch = rng.next().is_multiple_of(50);
        let sensed = if glitch { Point::new(f32::NAN, position.y) } else { position };
        let input = StepInput { position: sensed, intrinsic: &intrinsic, hazards: &hazards };
        let (x, y) = (left.step(&input), right.step(&input));
        assert_eq!(fingerprint(&x), fingerprint(&y), "{name}, seed {seed}, step {step}");
        assert_eq!(x.decision.status, y.decision.status, "{name}, seed {seed}, step {step}");
        tracked += usize::from(x.decision.status == Status::Tracking);
        faults += usize::from(matches!(x.decision.status, Status::Fault(_)));
        let action = x.decision.action.as_slice();
        let noise = Point::new(rng.range(-0.002, 0.002), rng.range(-0.002, 0.002));
        position += Point::new(action[0], action.get(1).copied().unwrap_or(0.0)) * 0.01 + noise;
    }
    Counts { tracked, faults }
}

#[test]
fn static_models_decide_as_their_bundles() {
    let bytes: Vec<(&Shipped, Vec<u8>)> = {
        let _files = FILES.lock().unwrap_or_else(|e| e.into_inner());
        let read = |s: &Shipped| std::fs::read(models_dir().join(format!("{}.mfnl", s.name)));
        SHIPPED.iter().map(|s| (s, read(s).unwrap())).collect()
    };
    for (shipped, bytes) in &bytes {
        let bundle = monitor_core::bundle::decode(bytes).unwrap();
        assert_eq!(shipped.robot, bundle.robot.name());
        assert_eq!(shipped.observation.join(","), bundle.observation.names);
        assert_eq!(shipped.provenance, &bundle.provenance);
        let robot = RobotKind::from_str(shipped.robot).unwrap();
        let (mut tracked, mut faults) = (0, 0);
        for seed in 0..64 {
            let counts = replay(shipped.name, shipped.model, &bundle.model, robot, seed);
            (tracked, faults) = (tracked + counts.tracked, faults + counts.faults);
        }
        eprintln!("{}: {tracked} of {} steps tracking, {faults} faults", shipped.name, 64 * STEPS);
        assert!(faults > 0, "{}: no fault exercised", shipped.name);
        // The replay is seeded, so these counts are fixed: they only prove that
        // the comparison reached the certified path (the point model certifies
        // rarely on random sensor readings: 885 steps).
        assert!(tracked > 100, "{}: only {tracked} tracking steps in 64 episodes", shipped.name);
    }
}
