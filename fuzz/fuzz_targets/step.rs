//! `Monitor::step` on the shipped models with arbitrary paths and inputs.
//!
//! Every output is checked against the step contract of
//! `monitor-core/tests/support/invariants.rs` (the random sweep's checker):
//! the fault a bad input must give, the tracked circle's clearance, a hold
//! keeping its sink, a fault's zero action and unchanged state. A broken rule
//! panics, which libFuzzer reports as a crash.
#![no_main]

#[path = "../../monitor-core/tests/support/invariants.rs"]
mod invariants;

use std::sync::OnceLock;

use arbitrary::Arbitrary;
use invariants::Expect;
use libfuzzer_sys::fuzz_target;
use monitor_core::{Model, Monitor, Point, SearchConfig, StepInput, bundle};

/// Waypoints, candidates and layer width of the firmware's monitor.
const P: usize = 64;
const K: usize = 49;
const W: usize = 64;

/// Longer inputs add time per run, not new behaviour.
const MAX_OPS: usize = 8;
const MAX_HAZARDS: usize = 64;

/// A model with the search it ships with (`sim_harness::analytic::search_config`).
struct Shipped {
    model: Model<'static>,
    search: SearchConfig,
}

fn shipped() -> &'static [Shipped; 2] {
    static MODELS: OnceLock<[Shipped; 2]> = OnceLock::new();
    MODELS.get_or_init(|| {
        let decode = |bytes: &'static [u8]| match bundle::decode(bytes) {
            Ok(b) => b.model,
            Err(e) => panic!("a shipped bundle does not decode: {e}"),
        };
        [
            Shipped {
                model: decode(include_bytes!("../../models/point.mfnl")),
                search: SearchConfig { step: 0.01, candidates: 49 },
            },
            Shipped {
                model: decode(include_bytes!("../../models/sweeping.mfnl")),
                search: SearchConfig { step: 0.005, candidates: 20 },
            },
        ]
    })
}

/// One coordinate: raw bits reach NaN, infinities and huge values; a scaled
/// value lands in the workspace or just beyond it, where decisions happen.
#[derive(Debug, Clone, Copy, Arbitrary)]
enum Coord {
    Bits(u32),
    /// `v / 32767 · 1.25 · workspace_bound`.
    Scaled(i16),
}

/// A point in the world, or within a metre of the current sink.
#[derive(Debug, Clone, Copy, Arbitrary)]
enum Place {
    World(Coord, Coord),
    /// `sink + (dx, dy) / 127` metres.
    NearSink(i8, i8),
}

/// One intrinsic observation: raw bits, or `q` int8 steps of its dimension.
#[derive(Debug, Clone, Copy, Arbitrary)]
enum Obs {
    Bits(u32),
    Steps(i8),
}

#[derive(Debug, Arbitrary)]
enum Op {
    SetPath(Vec<(Coord, Coord)>),
    Step {
        position: Place,
        intrinsic: Vec<Obs>,
        /// Pad or cut `intrinsic` to the model's width, so that most steps get
        /// past the width check.
        fit_width: bool,
        hazards: Vec<Place>,
    },
}

#[derive(Debug, Arbitrary)]
struct Case {
    sweeping: bool,
    path: Vec<(Coord, Coord)>,
    ops: Vec<Op>,
}

struct Run<'m> {
    model: &'m Model<'m>,
    monitor: Monitor<'m, P, K, W>,
    expect: Expect<'m>,
}

impl Run<'_> {
    fn coord(&self, c: Coord) -> f32 {
        match c {
            Coord::Bits(b) => f32::from_bits(b),
            Coord::Scaled(v) => f32::from(v) / 32767.0 * 1.25 * self.model.geometry.workspace_bound,
        }
    }

    fn place(&self, p: Place) -> Point {
        match p {
            Place::World(x, y) => Point::new(self.coord(x), self.coord(y)),
            Place::NearSink(dx, dy) => {
                self.monitor.sink() + Point::new(f32::from(dx), f32::from(dy)) / 127.0
            }
        }
    }

    fn obs(&self, dim: usize, o: Obs) -> f32 {
        match o {
            Obs::Bits(b) => f32::from_bits(b),
            Obs::Steps(q) => {
                let inv_step = self.model.scaling.inv_step.get(2 + dim).unwrap_or(1.0);
                f32::from(q) / inv_step
            }
        }
    }

    fn set_path(&mut self, waypoints: &[(Coord, Coord)]) {
        let points: Vec<Point> =
            waypoints.iter().map(|&(x, y)| Point::new(self.coord(x), self.coord(y))).collect();
        let result = self.monitor.set_path(&points);
        if let Err(e) = self.expect.set_path(&points, result, self.monitor.sink()) {
            panic!("{e}");
        }
    }

    fn step(&mut self, position: Place, intrinsic: &[Obs], fit_width: bool, hazards: &[Place]) {
        let mut intrinsic = intrinsic.to_vec();
        if fit_width {
            intrinsic.resize(self.model.intrinsic_dims(), Obs::Steps(0));
        }
        let intrinsic: Vec<f32> =
            intrinsic.iter().enumerate().map(|(i, &o)| self.obs(i, o)).collect();
        let hazards: Vec<Point> =
            hazards.iter().take(MAX_HAZARDS).map(|&h| self.place(h)).collect();
        let position = self.place(position);
        let input = StepInput { position, intrinsic: &intrinsic, hazards: &hazards };
        let out = self.monitor.step(&input);
        if let Err(e) = self.expect.step(&input, &out) {
            panic!("{e}\ninput: {input:?}\noutput: {out:?}");
        }
    }
}

fuzz_target!(|case: Case| {
    let Shipped { model, search } = &shipped()[usize::from(case.sweeping)];
    let monitor = match Monitor::new(model, *search) {
        Ok(m) => m,
        Err(e) => panic!("the shipped model does not build a monitor: {e}"),
    };
    let mut run = Run { model, monitor, expect: Expect::new(model, P) };
    run.set_path(&case.path);
    for op in case.ops.iter().take(MAX_OPS) {
        match op {
            Op::SetPath(waypoints) => run.set_path(waypoints),
            Op::Step { position, intrinsic, fit_width, hazards } => {
                run.step(*position, intrinsic, *fit_width, hazards);
            }
        }
    }
});
