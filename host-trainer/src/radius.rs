//! The certified C_RoA → radius table (Sec. III-C, Eq. 8–9).
//!
//! # Which set the radius covers
//! The monitor computes `v = V_q(s)` and looks up the first key `C^i ≥ v + b`,
//! with `b` the stored bound on `|V_q − V_f|` over the box, measured on the
//! int8 V that ships. Theorem 1 certifies the level set of the trained
//! function, `L_f(C) = {V_f ≤ C}`: once inside, the state stays inside. Since
//! `V_f(s) ≤ V_q(s) + b ≤ C^i`, the state is in `L_f(C^i)`, so the radius of
//! `C^i` must cover the goal vector of every state in `L_f(C^i)`, and that is
//! the set this module measures, with `V_f`.
//!
//! `b` enters once, in the lookup. An earlier table measured
//! `L_q(C + b) ⊇ L_f(C)` with `V_q` instead, which adds `b` a second time: on
//! the point it doubled the smallest radius (0.165 m against 0.075 m) for no
//! gain in soundness. `V_q` itself is no Lyapunov function to certify
//! directly: on the shipped point model it decreases over only 80.5 % of the
//! transitions inside the input box, where `V_f` decreases over 93.6 %
//! (`host-trainer eval --bundle`), because its rounding is as large as one
//! step's decrease.
//!
//! # How
//! 1. The extremes of `V_q` over the box (the values the monitor can look
//!    up): gradient ascent and descent on `V_f` from random starts, then
//!    `V_q` at the end points.
//! 2. Keys `C^1 < … < C^N`, geometric in `C − V_q(s_o)` from
//!    `C^1 = V_q(s_o) + b` (the sink itself gets key 1 after the monitor adds
//!    `b`, and so does every state with `V_q` below the sink's) to
//!    `C^N = V_max + b` (every box state gets a key).
//! 3. For each key, [`TableConfig::starts`] searches of Eq. 8–9 on `V_f`, all
//!    keys in one batch. Row targets spread over `C ± b` so that end points
//!    land on both sides of the boundary of `L_f(C)`.
//! 4. Every start, end point and best feasible iterate is evaluated with
//!    `V_f`; a point counts for every key with `V_f ≤ C`. The raw radius of a
//!    key is the largest goal norm among its points, which is the running
//!    maximum over smaller keys: monotone by construction.
//! 5. The table radius is `safety_factor · raw`: 5 % for the optimiser
//!    stopping short of the true maximum. [`check::check_table`] then samples
//!    each `L_f(C)` independently.

pub mod check;
pub mod search;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::export::error::CertifyError;
use crate::nn::Matrix;
use crate::quantize::eval::QuantEval;
use crate::quantize::state_box::StateBox;
use crate::radius::search::{AscentConfig, Objective, ascend};
use crate::v_function::VFunction;

/// Settings of the table build.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableConfig {
    /// Number of keys `N`.
    pub keys: usize,
    /// Random starts per key.
    pub starts: usize,
    /// Random starts of the search for the extremes of V.
    pub extreme_starts: usize,
    /// Penalty weight, relative: β = `beta · max goal norm / (V_max − V_min)`,
    /// so that the penalty outweighs the norm's gain at V's average slope.
    pub beta: f32,
    /// Multiplier on the raw radius.
    pub safety_factor: f32,
    /// The ascent's step schedule.
    pub ascent: AscentConfig,
    /// Seed of the random starts.
    pub seed: u64,
}

impl Default for TableConfig {
    fn default() -> Self {
        Self {
            keys: 64,
            starts: 1024,
            extreme_starts: 4096,
            beta: 20.0,
            safety_factor: 1.05,
            ascent: AscentConfig::default(),
            seed: 0,
        }
    }
}

/// A certified table and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Keys `C^1 < … < C^N`.
    pub keys: Vec<f32>,
    /// Radii, `safety_factor · raw`.
    pub radii: Vec<f32>,
    /// Largest goal norm found in `L_f(C)`, per key.
    pub raw: Vec<f32>,
    /// The V error bound `b` the table assumes.
    pub bound: f32,
    /// Smallest and largest `V_q` found over the box.
    pub v_range: (f32, f32),
    /// Points evaluated with `V_f`.
    pub points: usize,
}

/// Builds the table of `v` (float) and `q` (its int8 form) over `bx`, for a
/// V error bound `bound`; `sink` is the training sink `s_o` (empty: none),
/// whose `V_q` the keys start from.
///
/// # Errors
/// [`CertifyError::Input`] if a box state or the sink does not quantize,
/// [`CertifyError::Table`] for fewer than two keys or a degenerate V.
pub fn build_table(
    v: &VFunction,
    q: &QuantEval<'_>,
    bx: &StateBox,
    bound: f32,
    sink: &[f32],
    config: TableConfig,
) -> Result<Table, CertifyError> {
    if config.keys < 2 || config.starts == 0 {
        return Err(CertifyError::Table(format!(
            "{} keys × {} starts",
            config.keys, config.starts
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut pool = Pool::default();
    let (v_min, v_max) = extremes(v, q, bx, &mut rng, config, &mut pool)?;
    let floor = if sink.is_empty() { v_min } else { q.value(sink)?.max(v_min) };
    let keys = make_keys(floor, v_max, bound, config.keys)?;
    let beta = config.beta * bx.max_goal_norm() / (v_max - v_min);
    let rows = config.keys * config.starts;
    let levels: Vec<f32> = (0..rows)
        .map(|r| keys[r / config.starts] + bound * (1.0 - 2.0 * (r % 4) as f32 / 3.0))
        .collect();
    let start = bx.sample_matrix(&mut rng, rows);
    pool.add(v, &start);
    let result = ascend(v, bx, start, Objective::Radius { levels: &levels, beta }, config.ascent);
    pool.add(v, &result.best);
    pool.add(v, &result.last);
    let raw = pool.raw_radii(&keys);
    let radii = raw.iter().map(|r| config.safety_factor * r).collect();
    Ok(Table { keys, radii, raw, bound, v_range: (v_min, v_max), points: pool.values.len() })
}

/// `(V_min, V_max)` of `V_q` over the box, from ascents on `V_f`.
fn extremes(
    v: &VFunction,
    q: &QuantEval<'_>,
    bx: &StateBox,
    rng: &mut ChaCha8Rng,
    config: TableConfig,
    pool: &mut Pool,
) -> Result<(f32, f32), CertifyError> {
    let mut range = (f32::INFINITY, f32::NEG_INFINITY);
    for objective in [Objective::MaxValue, Objective::MinValue] {
        let start = bx.sample_matrix(rng, config.extreme_starts);
        let result = ascend(v, bx, start, objective, config.ascent);
        pool.add(v, &result.last);
        for value in q.values(&result.last)? {
            range = (range.0.min(value), range.1.max(value));
        }
    }
    if range.1.is_nan() || range.1 <= range.0 {
        return Err(CertifyError::Table(format!("V is flat over the box: {range:?}")));
    }
    Ok(range)
}

/// Keys geometric in `C − floor` from `floor + bound` to `v_max + bound`.
///
/// # Errors
/// [`CertifyError::Table`] for an empty or non-finite range of V.
pub fn make_keys(floor: f32, v_max: f32, bound: f32, n: usize) -> Result<Vec<f32>, CertifyError> {
    let (first, last) = (bound.max(1e-6 * (v_max - floor)), v_max + bound - floor);
    if last.is_nan() || last <= first || n < 2 {
        return Err(CertifyError::Table(format!(
            "no keys between {floor} + bound {bound} and V_max {v_max} + bound"
        )));
    }
    let ratio = (f64::from(last) / f64::from(first)).powf(1.0 / (n - 1) as f64);
    let keys = (0..n)
        .map(|i| floor + (f64::from(first) * ratio.powi(i as i32)) as f32)
        .collect::<Vec<_>>();
    if keys.windows(2).any(|w| w[1] <= w[0]) {
        return Err(CertifyError::Table(format!(
            "{n} keys do not fit between {first} and {last} in f32"
        )));
    }
    Ok(keys)
}

/// Evaluated points: `V_f` and goal norm.
#[derive(Debug, Default)]
struct Pool {
    values: Vec<f32>,
    norms: Vec<f32>,
}

impl Pool {
    /// Adds the rows of `x` with their `V_f`.
    fn add(&mut self, v: &VFunction, x: &Matrix) {
        self.values.extend(&v.forward(x).data);
        self.norms.extend(x.data.chunks_exact(x.cols).map(|r| r[0].hypot(r[1])));
    }

    /// Largest norm among points with `V_f ≤ C`, per key.
    fn raw_radii(&self, keys: &[f32]) -> Vec<f32> {
        let mut per_key = vec![0.0f32; keys.len()];
        for (&value, &norm) in self.values.iter().zip(&self.norms) {
            // First key whose level set contains the point.
            let k = keys.partition_point(|&c| c < value);
            if let Some(slot) = per_key.get_mut(k) {
                *slot = slot.max(norm);
            }
        }
        let mut running = 0.0f32;
        per_key.iter_mut().for_each(|r| {
            running = running.max(*r);
            *r = running;
        });
        per_key
    }
}
