//! A fixed-seed random sweep of the step contract: monitor steps on the
//! shipped point and sweeping models (their generated `models/*.rs`) and on
//! the exact L1 integrator, with valid and invalid inputs mixed, each output
//! checked by `support::invariants::Expect`.
//!
//! 10^6 steps in an optimised build, 10^4 in a debug one;
//! `RANDOM_SWEEP_STEPS=N` sets the count. The release run is in `.ci/run`:
//! `cargo test --release -p monitor-core --test random_sweep -- --nocapture`.

mod support;

use std::collections::BTreeMap;

use monitor_core::{Model, Monitor, Point, SearchConfig, Status, StepInput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use support::invariants::Expect;
use support::{Fixtures, ModelArrays, sweeping_geometry};

// Only `MODEL` is used of each.
#[allow(dead_code)]
mod point {
    include!("../../models/point.rs");
}
#[allow(dead_code)]
mod sweeping {
    include!("../../models/sweeping.rs");
}

/// Waypoints, candidates and layer width of the firmware's monitor.
const P: usize = 64;
const K: usize = 49;
const W: usize = 64;

const SEED: u64 = 0x5EED_0001;
/// Steps per path before a new one is loaded.
const EPISODE: usize = 40;

fn steps() -> usize {
    let default = if cfg!(debug_assertions) { 10_000 } else { 1_000_000 };
    std::env::var("RANDOM_SWEEP_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// A value that no valid input holds: non-finite, huge, or just past a limit.
fn invalid(rng: &mut ChaCha8Rng, limit: f32) -> f32 {
    match rng.random_range(0..6) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => f32::from_bits(rng.random()),
        4 => limit * 1.0001 + 1e-3,
        _ => -f32::MAX,
    }
}

/// Draws the inputs of one model's sweep.
struct Inputs<'m> {
    model: &'m Model<'m>,
    rng: ChaCha8Rng,
}

impl Inputs<'_> {
    fn bound(&self) -> f32 {
        self.model.geometry.workspace_bound
    }

    /// Mostly a valid path of 2 to 8 waypoints, 0.1 to 2 m apart; sometimes
    /// one the monitor must refuse.
    fn path(&mut self) -> Vec<Point> {
        let b = self.bound();
        let r = &mut self.rng;
        let mut p = Point::new(r.random_range(-0.8..0.8), r.random_range(-0.8..0.8)) * b;
        let mut path = vec![p];
        for _ in 0..r.random_range(1..8) {
            let heading: f32 = r.random_range(0.0..std::f32::consts::TAU);
            let step = r.random_range(0.1f32..2.0).min(b / 2.0);
            p = (p + Point::new(heading.cos(), heading.sin()) * step).map(|v| v.clamp(-b, b));
            path.push(p);
        }
        match r.random_range(0..20) {
            0 => path.clear(),
            1 => path.resize(P + 1, p),
            2 => {
                let at = r.random_range(0..path.len());
                path[at].x = invalid(r, b);
            }
            _ => {}
        }
        path
    }

    /// Hazards near the sink and the robot, a few beyond the workspace bound,
    /// rarely a non-finite one.
    fn hazards(&mut self, sink: Point, position: Point) -> Vec<Point> {
        let b = self.bound();
        let r = &mut self.rng;
        let n = if r.random_bool(0.1) { r.random_range(0..=64) } else { r.random_range(0..=8) };
        (0..n)
            .map(|_| {
                let near = if r.random_bool(0.5) { sink } else { position };
                let offset = Point::new(r.random_range(-1.5..1.5), r.random_range(-1.5..1.5));
                match r.random_range(0..50) {
                    0 => Point::new(invalid(r, b), 0.0),
                    1..=3 => Point::new(r.random_range(1.0..3.0) * b, r.random_range(-b..b)),
                    _ => near + offset,
                }
            })
            .collect()
    }

    /// The robot behind the sink, with noise; sometimes an invalid coordinate.
    fn position(&mut self, robot: Point, sink: Point) -> Point {
        let b = self.bound();
        let r = &mut self.rng;
        let noise = Point::new(r.random_range(-0.05..0.05), r.random_range(-0.05..0.05));
        let mut p =
            (robot + (sink - robot) * r.random_range(0.0..1.0) + noise).map(|v| v.clamp(-b, b));
        if r.random_bool(0.03) {
            p.y = invalid(r, b);
        }
        p
    }

    /// Observations in range; sometimes one out of range or non-finite, or
    /// the wrong width.
    fn intrinsic(&mut self) -> Vec<f32> {
        let scaling = &self.model.scaling;
        let r = &mut self.rng;
        let dims = self.model.intrinsic_dims();
        let mut obs: Vec<f32> = (0..dims)
            .map(|i| {
                let limit = 127.0 / scaling.inv_step.get(2 + i).unwrap_or(1.0);
                r.random_range(-1.0..=1.0) * limit
            })
            .collect();
        match r.random_range(0..50) {
            0 => obs.push(0.0),
            1 => _ = obs.pop(),
            2 if dims > 0 => {
                let i = r.random_range(0..dims);
                obs[i] = invalid(r, 127.0 / scaling.inv_step.get(2 + i).unwrap_or(1.0));
            }
            _ => {}
        }
        obs
    }
}

/// Runs `steps` steps on `model` and returns the count of each status.
fn sweep(
    model: &Model<'_>,
    search: SearchConfig,
    seed: u64,
    steps: usize,
) -> BTreeMap<String, usize> {
    let mut monitor = Monitor::<'_, P, K, W>::new(model, search).unwrap();
    let mut expect = Expect::new(model, P);
    let mut inputs = Inputs { model, rng: ChaCha8Rng::seed_from_u64(seed) };
    let mut counts = BTreeMap::new();
    let mut robot = Point::zeros();
    for i in 0..steps {
        if i % EPISODE == 0 {
            let path = inputs.path();
            let result = monitor.set_path(&path);
            expect
                .set_path(&path, result, monitor.sink())
                .unwrap_or_else(|e| panic!("step {i}: {e}"));
            robot = path.first().copied().unwrap_or(robot);
        }
        let sink = monitor.sink();
        let position = inputs.position(robot, sink);
        let hazards = inputs.hazards(sink, position);
        let intrinsic = inputs.intrinsic();
        let input = StepInput { position, intrinsic: &intrinsic, hazards: &hazards };
        let out = monitor.step(&input);
        if let Err(e) = expect.step(&input, &out) {
            panic!("seed {seed:#x}, step {i}: {e}\ninput: {input:?}\noutput: {out:?}");
        }
        if expect.input_fault(&input).is_none() {
            robot = position;
        }
        let status = match out.decision.status {
            Status::Fault(reason) => format!("Fault({reason:?})"),
            other => format!("{other:?}"),
        };
        *counts.entry(status).or_default() += 1;
    }
    counts
}

#[test]
fn a_million_random_steps_keep_the_contract() {
    let l1 = ModelArrays::l1_integrator(0.01, &[0.02, 0.05, 0.1, 0.2, 0.4], sweeping_geometry());
    let l1 = l1.view();
    let models: [(&str, &Model<'_>, SearchConfig); 3] = [
        ("point", &point::MODEL, SearchConfig { step: 0.01, candidates: 49 }),
        ("sweeping", &sweeping::MODEL, SearchConfig { step: 0.005, candidates: 20 }),
        ("l1-integrator", &l1, SearchConfig { step: 0.01, candidates: 10 }),
    ];
    let per_model = steps().div_ceil(models.len());
    let start = std::time::Instant::now();
    for (i, (name, model, search)) in models.into_iter().enumerate() {
        let counts = sweep(model, search, SEED + i as u64, per_model);
        println!("{name}: {counts:?}");
        for status in ["Tracking", "Hold", "Fault(NonFinitePosition)"] {
            assert!(counts.contains_key(status), "{name}: no {status} in {counts:?}");
        }
    }
    let total = per_model * models.len();
    println!("{total} steps in {:.1} s", start.elapsed().as_secs_f64());
}
