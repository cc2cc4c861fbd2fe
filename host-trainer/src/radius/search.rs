//! Batched projected gradient ascent over the state box, with input
//! gradients of the float V.
//!
//! Every row of the batch is one independent search. Steps are taken in box
//! units (each dimension divided by its half-width) and normalised, so one
//! step size fits dimensions of any physical scale; the size decays
//! geometrically from [`AscentConfig::step_start`] to
//! [`AscentConfig::step_end`]. After every step the state is clamped into
//! the box. The rows are split across rayon's threads, each with its own tape.

use rayon::prelude::*;

use crate::nn::{Grads, Matrix, Tape};
use crate::quantize::state_box::StateBox;
use crate::v_function::VFunction;

/// Step schedule of the ascent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AscentConfig {
    /// Steps per search.
    pub iterations: usize,
    /// First step, in box half-widths.
    pub step_start: f32,
    /// Last step, in box half-widths.
    pub step_end: f32,
}

impl Default for AscentConfig {
    fn default() -> Self {
        Self { iterations: 200, step_start: 0.2, step_end: 1e-3 }
    }
}

/// What a row maximises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective<'a> {
    /// `‖d_g(s)‖ + β·min(level_r − V(s), 0)`, Eq. 8–9, with one level per row.
    Radius {
        /// The level `C` of each row.
        levels: &'a [f32],
        /// Penalty weight β.
        beta: f32,
    },
    /// `V(s)`.
    MaxValue,
    /// `−V(s)`.
    MinValue,
}

/// Where the searches ended.
#[derive(Debug, Clone, PartialEq)]
pub struct AscentResult {
    /// The last iterate of each row.
    pub last: Matrix,
    /// For [`Objective::Radius`], each row's iterate of largest `‖d_g‖` among
    /// those with `V ≤ level` (the last iterate if none was); otherwise the
    /// last iterate.
    pub best: Matrix,
}

/// Runs the ascent from the rows of `start`.
///
/// # Panics
/// If `start` is not as wide as the box and `v`, or a radius objective has
/// fewer levels than rows.
pub fn ascend(
    v: &VFunction,
    bx: &StateBox,
    start: Matrix,
    objective: Objective<'_>,
    config: AscentConfig,
) -> AscentResult {
    assert_eq!(start.cols, bx.dims(), "start states are not as wide as the box");
    if let Objective::Radius { levels, .. } = objective {
        assert!(levels.len() >= start.rows, "{} levels for {} rows", levels.len(), start.rows);
    }
    let cols = start.cols;
    let threads = rayon::current_num_threads().max(1);
    let chunk_rows = start.rows.div_ceil(threads).max(1);
    let chunks: Vec<(usize, Matrix)> = start
        .data
        .chunks(chunk_rows * cols)
        .enumerate()
        .map(|(i, c)| (i * chunk_rows, Matrix::from_rows(c.len() / cols, cols, c.to_vec())))
        .collect();
    let parts: Vec<AscentResult> = chunks
        .into_par_iter()
        .map(|(first, x)| {
            let objective = match objective {
                Objective::Radius { levels, beta } => {
                    Objective::Radius { levels: &levels[first..], beta }
                }
                other => other,
            };
            ascend_chunk(v, bx, x, objective, config)
        })
        .collect();
    let mut last = Matrix::zeros(0, cols);
    let mut best = Matrix::zeros(0, cols);
    for part in parts {
        last.rows += part.last.rows;
        last.data.extend(part.last.data);
        best.rows += part.best.rows;
        best.data.extend(part.best.data);
    }
    AscentResult { last, best }
}

fn ascend_chunk(
    v: &VFunction,
    bx: &StateBox,
    mut x: Matrix,
    objective: Objective<'_>,
    config: AscentConfig,
) -> AscentResult {
    let (rows, cols) = (x.rows, x.cols);
    let half: Vec<f32> = bx.lo.iter().zip(&bx.hi).map(|(l, h)| 0.5 * (h - l)).collect();
    let (mut tape, mut grads) = (Tape::default(), Grads::zeros_like(&v.net));
    let mut grad_out = Matrix::zeros(rows, 1);
    let mut grad_x = Matrix::zeros(rows, cols);
    let mut best = x.clone();
    let mut best_norm = vec![f32::NEG_INFINITY; rows];
    let ratio =
        (config.step_end / config.step_start).powf(1.0 / (config.iterations.max(2) - 1) as f32);
    let mut step = config.step_start;
    for t in 0..=config.iterations {
        let net = v.net.forward_train(&x, &mut tape).data.clone();
        let mut values = net.clone();
        v.form_in_place(&x, &mut values);
        let feasible = track_best(&x, &values, objective, &mut best, &mut best_norm);
        if t == config.iterations {
            break;
        }
        // dObjective/dV per row.
        let weights: Vec<f32> = (0..rows)
            .map(|r| match objective {
                Objective::Radius { beta, .. } => {
                    if feasible[r] {
                        0.0
                    } else {
                        -beta
                    }
                }
                Objective::MaxValue => 1.0,
                Objective::MinValue => -1.0,
            })
            .collect();
        for ((g, w), n) in grad_out.data.iter_mut().zip(&weights).zip(&net) {
            *g = w * v.net_slope(*n);
        }
        grads.zero();
        v.net.backward(&tape, &grad_out, &mut grads, Some(&mut grad_x));
        let with_goal = matches!(objective, Objective::Radius { .. });
        let rows_and_grads = x.data.chunks_exact_mut(cols).zip(grad_x.data.chunks_exact_mut(cols));
        for ((row, g), w) in rows_and_grads.zip(&weights) {
            let cone = v.goal_gradient([row[0], row[1]]);
            g[0] += w * cone[0];
            g[1] += w * cone[1];
            take_step(row, g, &half, step, with_goal);
            bx.project(row);
        }
        step *= ratio;
    }
    AscentResult { last: x, best }
}

/// Records rows that satisfy their level with a larger goal norm; returns
/// which rows are feasible now (all rows for the value objectives).
fn track_best(
    x: &Matrix,
    values: &[f32],
    objective: Objective<'_>,
    best: &mut Matrix,
    best_norm: &mut [f32],
) -> Vec<bool> {
    let Objective::Radius { levels, .. } = objective else {
        best.data.copy_from_slice(&x.data);
        return vec![true; x.rows];
    };
    let mut feasible = vec![false; x.rows];
    for r in 0..x.rows {
        feasible[r] = values[r] <= levels[r];
        let row = x.row(r);
        let norm = row[0].hypot(row[1]);
        if feasible[r] && norm > best_norm[r] {
            best_norm[r] = norm;
            best.row_mut(r).copy_from_slice(row);
        }
    }
    feasible
}

/// One normalised step in box units along `grad` (the penalty part), plus the
/// goal-norm gradient on the first two dimensions when `with_goal`.
fn take_step(x: &mut [f32], grad: &mut [f32], half: &[f32], step: f32, with_goal: bool) {
    if with_goal {
        let norm = x[0].hypot(x[1]);
        if norm > 0.0 {
            grad[0] += x[0] / norm;
            grad[1] += x[1] / norm;
        } else {
            // At the sink the norm has no gradient; push along +x.
            grad[0] += 1.0;
        }
    }
    let scaled: f32 = grad.iter().zip(half).map(|(g, h)| (g * h) * (g * h)).sum::<f32>().sqrt();
    if scaled > 0.0 {
        for ((xi, g), h) in x.iter_mut().zip(grad.iter()).zip(half) {
            *xi += step * h * (g * h) / scaled;
        }
    }
}
