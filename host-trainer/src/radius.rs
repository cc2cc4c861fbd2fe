//! The certified C_RoA → radius table (Sec. III-C, Eq. 8–9).
//!
//! # Which side is conservative
//! The monitor computes `v = V_q(s)` and looks up the first key `C^i ≥ v + b`,
//! with `b` the stored bound on `|V_q − V_f|` over the box. Theorem 1
//! certifies the level set of the trained function, `L_f(C) = {V_f ≤ C}`:
//! once inside, the state stays inside. So the radius of `C^i` must cover the
//! goal vector of every state in `L_f(C^i)`, not only of the states the
//! monitor assigns to it. For `s ∈ L_f(C)`, `V_q(s) ≤ V_f(s) + b ≤ C + b`,
//! hence `L_f(C) ⊆ L_q(C + b) = {V_q ≤ C + b}`. This module therefore takes
//! the radius of `C` as the largest `‖d_g‖` over `L_q(C + b)`, evaluated by
//! monitor-core at the quantized point. It also covers the states the monitor
//! assigns to `C` (`V_q ≤ C − b`), and it needs `b` only as a bound, never as
//! an estimate.
//!
//! # How
//! 1. The extremes of `V_q` over the box: gradient ascent and descent on
//!    `V_f` from random starts, then `V_q` at the end points.
//! 2. Keys `C^1 < … < C^N`, geometric in `C − V_min` from `C^1 = V_min + 2b`
//!    (the sink itself, `V_q ≈ V_min`, gets key 1 after the monitor adds `b`)
//!    to `C^N = V_max + b` (every box state gets a key).
//! 3. For each key, [`TableConfig::starts`] searches of Eq. 8–9 on `V_f`, all
//!    keys in one batch. Row targets spread over `C ± b` so that end points
//!    land on both sides of the `V_q` boundary.
//! 4. Every start, end point and best feasible iterate is evaluated with
//!    `V_q`; a point counts for every key with `V_q ≤ C + b`. The raw radius
//!    of a key is the largest goal norm among its points, which is the running
//!    maximum over smaller keys: monotone by construction.
//! 5. The table radius is `safety_factor · raw + goal_step`: 5 % for the
//!    optimiser stopping short of the true maximum, and one goal-vector step
//!    because `V_q` is constant on each quantization cell, so the boundary of
//!    `L_q` is only resolved to a step.

pub mod check;
pub mod search;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::export::error::CertifyError;
use crate::nn::{Matrix, Mlp};
use crate::quantize::eval::QuantEval;
use crate::quantize::state_box::StateBox;
use crate::radius::search::{AscentConfig, Objective, ascend};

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
    /// Radii, `safety_factor · raw + goal_step`.
    pub radii: Vec<f32>,
    /// Largest goal norm found in `L_q(C + b)`, per key.
    pub raw: Vec<f32>,
    /// The V error bound `b` the table assumes.
    pub bound: f32,
    /// Smallest and largest `V_q` found over the box.
    pub v_range: (f32, f32),
    /// Points evaluated with `V_q`.
    pub points: usize,
}

/// Builds the table of `v` (float) and `q` (its int8 form) over `bx`, for a
/// V error bound `bound`.
///
/// # Errors
/// [`CertifyError::Input`] if a box state does not quantize,
/// [`CertifyError::Table`] for fewer than two keys or a degenerate V.
pub fn build_table(
    v: &Mlp,
    q: &QuantEval<'_>,
    bx: &StateBox,
    bound: f32,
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
    let keys = make_keys(v_min, v_max, bound, config.keys)?;
    let beta = config.beta * bx.max_goal_norm() / (v_max - v_min);
    let rows = config.keys * config.starts;
    let levels: Vec<f32> = (0..rows)
        .map(|r| keys[r / config.starts] + bound * (1.0 - 2.0 * (r % 4) as f32 / 3.0))
        .collect();
    let start = bx.sample_matrix(&mut rng, rows);
    pool.add(q, &start)?;
    let result = ascend(v, bx, start, Objective::Radius { levels: &levels, beta }, config.ascent);
    pool.add(q, &result.best)?;
    pool.add(q, &result.last)?;
    let raw = pool.raw_radii(&keys, bound);
    let step = bx.goal_step();
    let radii = raw.iter().map(|r| config.safety_factor * r + step).collect();
    Ok(Table { keys, radii, raw, bound, v_range: (v_min, v_max), points: pool.values.len() })
}

/// `(V_min, V_max)` of `V_q` over the box, from ascents on `V_f`.
fn extremes(
    v: &Mlp,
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
        for value in pool.add(q, &result.last)? {
            range = (range.0.min(value), range.1.max(value));
        }
    }
    if range.1.is_nan() || range.1 <= range.0 {
        return Err(CertifyError::Table(format!("V is flat over the box: {range:?}")));
    }
    Ok(range)
}

/// Keys geometric in `C − v_min` from `v_min + 2·bound` to `v_max + bound`.
///
/// # Errors
/// [`CertifyError::Table`] when the bound leaves no room for keys.
pub fn make_keys(v_min: f32, v_max: f32, bound: f32, n: usize) -> Result<Vec<f32>, CertifyError> {
    let (first, last) = (2.0 * bound.max(1e-6 * (v_max - v_min)), v_max + bound - v_min);
    if last.is_nan() || last <= first || n < 2 {
        return Err(CertifyError::Table(format!(
            "no key above 2 × bound {bound} below V_max {v_max}"
        )));
    }
    let ratio = (f64::from(last) / f64::from(first)).powf(1.0 / (n - 1) as f64);
    let keys = (0..n)
        .map(|i| v_min + (f64::from(first) * ratio.powi(i as i32)) as f32)
        .collect::<Vec<_>>();
    if keys.windows(2).any(|w| w[1] <= w[0]) {
        return Err(CertifyError::Table(format!(
            "{n} keys do not fit between {first} and {last} in f32"
        )));
    }
    Ok(keys)
}

/// Evaluated points: `V_q` and goal norm.
#[derive(Debug, Default)]
struct Pool {
    values: Vec<f32>,
    norms: Vec<f32>,
}

impl Pool {
    /// Adds the rows of `x`; returns their `V_q`.
    fn add(&mut self, q: &QuantEval<'_>, x: &Matrix) -> Result<Vec<f32>, CertifyError> {
        let values = q.values(x)?;
        self.values.extend(&values);
        self.norms.extend(x.data.chunks_exact(x.cols).map(|r| r[0].hypot(r[1])));
        Ok(values)
    }

    /// Largest norm among points with `V_q ≤ C + bound`, per key.
    fn raw_radii(&self, keys: &[f32], bound: f32) -> Vec<f32> {
        let mut per_key = vec![0.0f32; keys.len()];
        for (&value, &norm) in self.values.iter().zip(&self.norms) {
            // First key whose enlarged level contains the point.
            let k = keys.partition_point(|&c| c + bound < value);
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
