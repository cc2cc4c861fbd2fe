//! The independent check of a table: rejection sampling inside each level
//! set, counting the states whose goal vector lies beyond the radius.
//!
//! It shares nothing with the search but the networks: states are drawn at
//! random, not optimised. For key `C^k` two sets are tested:
//! - `L_q(C^k + b) = {V_q ≤ C^k + b}`, the set the table claims to cover
//!   (module [`crate::radius`]), with `V_q` from monitor-core;
//! - `L_f(C^k) = {V_f ≤ C^k}`, the set Theorem 1 keeps the state in.
//!
//! # Proposal
//! A third of the draws are uniform over the box. The second third shrink the
//! goal dimensions to `±min(G, 2·r^k)` (G the goal half-width). The last third
//! also draw the intrinsic dimensions from a box around the training sink
//! `s_o` whose size adapts per key (halved when under 2 % of its draws land
//! in the level set, grown when over 30 %): in 12 or 24 dimensions the small
//! level sets fill a tiny fraction of the box, and uniform draws would almost
//! never land in them. Counting violations needs states inside the level set,
//! not uniformly spread ones, and every part can reach `‖d_g‖ > r^k`. `V_q` is computed only for draws with `V_f ≤ C^k + 4b`: a state
//! outside would need `|V_q − V_f| > 3b`, three times the stored bound.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::export::error::CertifyError;
use crate::nn::{Matrix, Mlp};
use crate::quantize::eval::QuantEval;
use crate::quantize::state_box::StateBox;
use crate::radius::Table;

/// Draws per batch, a multiple of the three proposal parts.
const BATCH: usize = 4095;
/// Share of the adaptive draws in the level set below which their box shrinks.
const SHRINK_BELOW: f32 = 0.02;
/// Share above which it grows.
const GROW_ABOVE: f32 = 0.3;

/// Settings of the check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckConfig {
    /// Accepted states (in `L_q(C + b)`) wanted per key.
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
    /// Draws inside `L_q(C + b)`.
    pub accepted_q: usize,
    /// Of those, states with `‖d_g‖` above the radius.
    pub violations_q: usize,
    /// Draws inside `L_f(C)`.
    pub accepted_f: usize,
    /// Of those, states with `‖d_g‖` above the radius.
    pub violations_f: usize,
    /// Largest `‖d_g‖ / r` over both accepted sets.
    pub worst_ratio: f32,
}

/// Checks every key of `table` in parallel; `sink` is the training sink
/// `s_o`, the centre of the adaptive draws.
///
/// # Errors
/// [`CertifyError::Input`] if a drawn state does not quantize.
pub fn check_table(
    v: &Mlp,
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

/// One key's level and radius.
#[derive(Debug, Clone, Copy)]
struct KeySet {
    key: f32,
    radius: f32,
    bound: f32,
}

fn check_key(
    v: &Mlp,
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
    while out.accepted_q < config.accepted_per_key && out.draws < config.max_draws_per_key {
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

/// Adds one batch to `out`; returns how many adaptive draws landed in `L_q`.
fn count_batch(
    v: &Mlp,
    q: &QuantEval<'_>,
    x: &Matrix,
    set: KeySet,
    out: &mut KeyCheck,
) -> Result<usize, CertifyError> {
    let KeySet { key, radius, bound: b } = set;
    let v_f = v.forward(x);
    let near: Vec<usize> = (0..x.rows).filter(|&r| v_f.data[r] <= key + 4.0 * b).collect();
    let mut subset = Matrix::zeros(near.len(), x.cols);
    for (i, &r) in near.iter().enumerate() {
        subset.row_mut(i).copy_from_slice(x.row(r));
    }
    let v_q = q.values(&subset)?;
    let mut adaptive = 0;
    for (&r, &vq) in near.iter().zip(&v_q) {
        let row = x.row(r);
        let norm = row[0].hypot(row[1]);
        let beyond = norm > radius;
        if vq <= key + b {
            out.accepted_q += 1;
            out.violations_q += usize::from(beyond);
            out.worst_ratio = out.worst_ratio.max(norm / radius);
            adaptive += usize::from(r % 3 == 2);
        }
        if v_f.data[r] <= key {
            out.accepted_f += 1;
            out.violations_f += usize::from(beyond);
            out.worst_ratio = out.worst_ratio.max(norm / radius);
        }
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
