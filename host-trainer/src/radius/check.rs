//! The independent check of a table: rejection sampling inside each level
//! set `L_f(C^k) = {V_f ≤ C^k}`, the set the table covers (module
//! [`crate::radius`]), counting the states whose goal vector lies beyond the
//! radius.
//!
//! It shares nothing with the search but the networks: states are drawn at
//! random, not optimised. It also tests the premise of the lookup, that the
//! int8 V is within the stored bound `b` of the float V: a drawn state with
//! `V_f − V_q > b` is a bound miss (the monitor could give it a key below its
//! own `V_f`). `V_q` is computed for draws with `V_f ≤ C^k + 4b`: a miss among
//! the others would need an error above `3b`.
//!
//! # Proposal
//! A third of the draws are uniform over the box. The second third shrink the
//! goal dimensions to `±min(G, 2·r^k)` (G the goal half-width). The last third
//! also draw the intrinsic dimensions from a box around the training sink
//! `s_o` whose size adapts per key (halved when under 2 % of its draws land
//! in the level set, grown when over 30 %): in 12 or 24 dimensions the small
//! level sets fill a tiny fraction of the box, and uniform draws would almost
//! never land in them. Counting violations needs states inside the level set,
//! not uniformly spread ones, and every part can reach `‖d_g‖ > r^k`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::export::error::CertifyError;
use crate::nn::Matrix;
use crate::quantize::eval::QuantEval;
use crate::quantize::state_box::StateBox;
use crate::radius::Table;
use crate::v_function::VFunction;

/// Draws per batch, a multiple of the three proposal parts.
const BATCH: usize = 4095;
/// Share of the adaptive draws in the level set below which their box shrinks.
const SHRINK_BELOW: f32 = 0.02;
/// Share above which it grows.
const GROW_ABOVE: f32 = 0.3;

/// Settings of the check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckConfig {
    /// Accepted states (in `L_f(C)`) wanted per key.
    pub accepted_per_key: usize,
    /// Largest number of draws per key.
    pub max_draws_per_key: usize,
    /// Seed; key `k` uses `seed + k`.
    pub seed: u64,
}

impl CheckConfig {
    /// At least `total` accepted states over `keys` keys, at most `draw_factor`
    /// draws per wanted state.
    pub fn for_total(total: usize, keys: usize, draw_factor: usize, seed: u64) -> Self {
        let accepted_per_key = total.div_ceil(keys.max(1));
        Self { accepted_per_key, max_draws_per_key: accepted_per_key * draw_factor, seed }
    }
}

/// The check of one key.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KeyCheck {
    /// States drawn.
    pub draws: usize,
    /// Draws inside `L_f(C)`.
    pub accepted: usize,
    /// Of those, states with `‖d_g‖` above the radius.
    pub violations: usize,
    /// Largest `‖d_g‖ / r` over the accepted states.
    pub worst_ratio: f32,
    /// States whose `V_q` was computed.
    pub evaluated_q: usize,
    /// Of those, states with `V_f − V_q` above the bound `b`.
    pub bound_misses: usize,
}

/// Checks every key of `table` in parallel; `sink` is the training sink
/// `s_o`, the centre of the adaptive draws.
///
/// # Errors
/// [`CertifyError::Input`] if a drawn state does not quantize.
pub fn check_table(
    v: &VFunction,
    q: &QuantEval<'_>,
    bx: &StateBox,
    sink: &[f32],
    table: &Table,
    config: CheckConfig,
) -> Result<Vec<KeyCheck>, CertifyError> {
    let key = |k| KeySet { key: table.keys[k], radius: table.radii[k], bound: table.bound };
    (0..table.keys.len())
        .into_par_iter()
        .map(|k| check_key(v, q, bx, sink, key(k), config, config.seed.wrapping_add(k as u64)))
        .collect()
}

/// One key's level and radius, and the V error bound.
#[derive(Debug, Clone, Copy)]
struct KeySet {
    key: f32,
    radius: f32,
    bound: f32,
}

fn check_key(
    v: &VFunction,
    q: &QuantEval<'_>,
    bx: &StateBox,
    sink: &[f32],
    set: KeySet,
    config: CheckConfig,
    seed: u64,
) -> Result<KeyCheck, CertifyError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut shrunk = bx.clone();
    for i in 0..2 {
        let w = bx.hi[i].min(2.0 * set.radius);
        (shrunk.lo[i], shrunk.hi[i]) = (bx.lo[i].max(-w), w);
    }
    let mut out = KeyCheck::default();
    let mut alpha = 1.0f32;
    while out.accepted < config.accepted_per_key && out.draws < config.max_draws_per_key {
        let near_sink = around(bx, &shrunk, sink, alpha);
        let mut x = bx.sample_matrix(&mut rng, BATCH);
        for (r, row) in x.data.chunks_exact_mut(x.cols).enumerate() {
            match r % 3 {
                1 => shrunk.sample(&mut rng, row),
                2 => near_sink.sample(&mut rng, row),
                _ => {}
            }
        }
        let adaptive = count_batch(v, q, &x, set, &mut out)?;
        let share = adaptive as f32 / (BATCH / 3) as f32;
        if share < SHRINK_BELOW {
            alpha *= 0.5;
        } else if share > GROW_ABOVE {
            alpha = (alpha * 1.5).min(1.0);
        }
    }
    Ok(out)
}

/// Adds one batch to `out`; returns how many adaptive draws landed in `L_f`.
fn count_batch(
    v: &VFunction,
    q: &QuantEval<'_>,
    x: &Matrix,
    set: KeySet,
    out: &mut KeyCheck,
) -> Result<usize, CertifyError> {
    let v_f = v.forward(x);
    let near: Vec<usize> =
        (0..x.rows).filter(|&r| v_f.data[r] <= set.key + 4.0 * set.bound).collect();
    let mut subset = Matrix::zeros(near.len(), x.cols);
    for (i, &r) in near.iter().enumerate() {
        subset.row_mut(i).copy_from_slice(x.row(r));
    }
    let v_q = q.values(&subset)?;
    out.evaluated_q += near.len();
    let mut adaptive = 0;
    for (&r, &vq) in near.iter().zip(&v_q) {
        out.bound_misses += usize::from(v_f.data[r] - vq > set.bound);
        if v_f.data[r] > set.key {
            continue;
        }
        let row = x.row(r);
        let norm = row[0].hypot(row[1]);
        out.accepted += 1;
        out.violations += usize::from(norm > set.radius);
        out.worst_ratio = out.worst_ratio.max(norm / set.radius);
        adaptive += usize::from(r % 3 == 2);
    }
    out.draws += x.rows;
    Ok(adaptive)
}

/// The box of half-size `alpha` (in box half-widths) around `sink`, clamped
/// to `bx`, with the goal dimensions of `goal`.
fn around(bx: &StateBox, goal: &StateBox, sink: &[f32], alpha: f32) -> StateBox {
    let mut out = goal.clone();
    for i in 2..bx.dims() {
        let (l, h) = (bx.lo[i], bx.hi[i]);
        let c = sink.get(i).copied().unwrap_or(0.5 * (l + h)).clamp(l, h);
        let w = alpha * 0.5 * (h - l);
        (out.lo[i], out.hi[i]) = ((c - w).max(l), (c + w).min(h));
    }
    out
}
