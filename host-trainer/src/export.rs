//! Float networks → certified model: quantize, bound the V error, build and
//! check the radius table, assemble monitor-core's arrays.
//!
//! # The V error bound
//! `b` is [`ExportConfig::bound_factor`] times the worst `|V_q − V_f|`
//! measured over [`ExportConfig::error_samples`] uniform box states and the
//! calibration states. It is a measured bound with a margin, not a proof:
//! monitor-core's analytic rounding bound (`reference::error_bound`, reported
//! beside it) covers activation rounding only, not weight rounding.
//! [`ExportConfig::what_if_bound`] replaces it for experiments; the report
//! then calls the bundle uncertified.

pub mod error;
pub mod report;
pub mod robot;
pub mod split;

use std::time::Instant;

use model_bundle::{ModelArrays, NetArrays};
use monitor_core::Geometry;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::export::error::CertifyError;
use crate::export::split::{ErrorSplit, measure_split};
use crate::nn::{Matrix, Mlp};
use crate::quantize::eval::{MAX_WIDTH, QuantError, QuantEval, measure};
use crate::quantize::state_box::StateBox;
use crate::quantize::{QuantizeConfig, quantize_model};
use crate::radius::check::{CheckConfig, KeyCheck, check_table};
use crate::radius::{Table, TableConfig, build_table};
use crate::v_function::VFunction;

/// Box states per error-measurement batch.
const ERROR_BATCH: usize = 16_384;
/// Most uniform box states of the error split ([`split`]).
const SPLIT_SAMPLES: usize = 262_144;

/// Settings of one export.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportConfig {
    /// Quantization settings.
    pub quantize: QuantizeConfig,
    /// Table settings.
    pub table: TableConfig,
    /// Uniform box states for the error measurement.
    pub error_samples: usize,
    /// Uniform box states added to the calibration states.
    pub calibration_box_samples: usize,
    /// Stored bound over measured worst V error.
    pub bound_factor: f32,
    /// A bound to store instead of the measured one: an experiment on what a
    /// finer V would buy, whose bundle the independent check may refute.
    pub what_if_bound: Option<f32>,
    /// Accepted states of the independent check, over all keys.
    pub check_samples: usize,
    /// Most draws per wanted check state.
    pub check_draw_factor: usize,
    /// Seed of every random draw.
    pub seed: u64,
}

impl Default for ExportConfig {
    fn default() -> Self {
        Self {
            quantize: QuantizeConfig::default(),
            table: TableConfig::default(),
            error_samples: 1_000_000,
            calibration_box_samples: 65_536,
            bound_factor: 1.25,
            what_if_bound: None,
            check_samples: 1_000_000,
            check_draw_factor: 256,
            seed: 0,
        }
    }
}

/// A certified model and the evidence for it.
#[derive(Debug, Clone)]
pub struct Certified {
    /// The arrays monitor-core runs, table and bound included.
    pub arrays: ModelArrays,
    /// The state box.
    pub state_box: StateBox,
    /// Errors over uniform box states.
    pub box_error: QuantError,
    /// Errors over the calibration states.
    pub calib_error: QuantError,
    /// Errors over states on the box's faces ([`StateBox::sample_faces`]).
    pub face_error: QuantError,
    /// monitor-core's analytic activation-rounding bound of V.
    pub rounding_bound: f32,
    /// Which rounding the V error comes from, over uniform box states.
    pub split: ErrorSplit,
    /// Whether b is [`ExportConfig::what_if_bound`], not measured.
    pub what_if: bool,
    /// The table.
    pub table: Table,
    /// The independent check, per key.
    pub checks: Vec<KeyCheck>,
    /// Seconds spent building the table.
    pub table_seconds: f64,
    /// Seconds spent on the independent check.
    pub check_seconds: f64,
}

/// Quantizes `v` and `policy` over `state_box`, bounds the V error, builds and
/// checks the table, and returns the assembled model.
///
/// `sink` is the training sink `s_o` (the centre of the check's adaptive
/// draws); `calib` holds visited states (replay), one per row.
///
/// # Errors
/// Any [`CertifyError`] of quantization, evaluation or the table, and
/// [`CertifyError::Model`] if monitor-core rejects the result.
pub fn export_bundle(
    v: &VFunction,
    policy: &Mlp,
    sink: &[f32],
    calib: &Matrix,
    state_box: StateBox,
    geometry: Geometry,
    config: &ExportConfig,
) -> Result<Certified, CertifyError> {
    if let Some(b) = config.what_if_bound.filter(|b| !(b.is_finite() && *b >= 0.0)) {
        return Err(CertifyError::Table(format!("what-if bound {b}: not finite and non-negative")));
    }
    for (net, mlp) in [("lyapunov", &v.net), ("policy", policy)] {
        if mlp.inputs() != state_box.dims() {
            return Err(CertifyError::Width { net, expected: state_box.dims(), got: mlp.inputs() });
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut calibration = state_box.sample_matrix(&mut rng, config.calibration_box_samples);
    calibration.rows += calib.rows;
    calibration.data.extend(&calib.data);
    let mut arrays =
        quantize_model(v, policy, &state_box, &calibration, geometry, config.quantize)?;
    let (box_error, face_error, calib_error, rounding_bound, split) = {
        let q = QuantEval::new(&arrays)?;
        let calib_in_box = clamp_rows(calib, &state_box);
        // Its own stream: the draws above stay those of earlier bundles.
        let mut split_rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x5B11_7000);
        let split_states =
            state_box.sample_matrix(&mut split_rng, config.error_samples.min(SPLIT_SAMPLES));
        let scaling = arrays.view().scaling;
        (
            measure_box(&q, v, policy, &state_box, config, Draw::Uniform)?,
            measure_box(&q, v, policy, &state_box, config, Draw::Faces)?,
            measure(&q, v, policy, &calib_in_box)?,
            rounding_bound(&arrays.lyapunov),
            measure_split(&q, v, &arrays.lyapunov, &scaling, &split_states)?,
        )
    };
    let worst = box_error.v_max.max(face_error.v_max).max(calib_error.v_max);
    let bound = config.what_if_bound.unwrap_or(config.bound_factor * worst);
    let q = QuantEval::new(&arrays)?;
    let started = Instant::now();
    let table = build_table(v, &q, &state_box, bound, sink, config.table)?;
    let table_seconds = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let check = CheckConfig::for_total(
        config.check_samples,
        table.keys.len(),
        config.check_draw_factor,
        config.seed ^ 0xC4EC,
    );
    let checks = check_table(v, &q, &state_box, sink, &table, check)?;
    let check_seconds = started.elapsed().as_secs_f64();
    drop(q);
    arrays.set_table(&table.keys, &table.radii);
    arrays.v_error_bound = bound;
    arrays.validate()?;
    Ok(Certified {
        arrays,
        state_box,
        box_error,
        calib_error,
        face_error,
        rounding_bound,
        split,
        what_if: config.what_if_bound.is_some(),
        table,
        checks,
        table_seconds,
        check_seconds,
    })
}

/// How [`measure_box`] draws its states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Draw {
    Uniform,
    Faces,
}

/// Errors over `config.error_samples` box states drawn as `draw` says, in
/// parallel batches.
fn measure_box(
    q: &QuantEval<'_>,
    v: &VFunction,
    policy: &Mlp,
    bx: &StateBox,
    config: &ExportConfig,
    draw: Draw,
) -> Result<QuantError, CertifyError> {
    let batches = config.error_samples.div_ceil(ERROR_BATCH);
    let stream = if draw == Draw::Uniform { 0xE000 } else { 0xF000_0000 };
    (0..batches)
        .into_par_iter()
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed.wrapping_add(stream + i as u64));
            let rows = ERROR_BATCH.min(config.error_samples - i * ERROR_BATCH);
            let x = match draw {
                Draw::Uniform => bx.sample_matrix(&mut rng, rows),
                Draw::Faces => bx.sample_faces(&mut rng, rows),
            };
            measure(q, v, policy, &x)
        })
        .try_reduce(QuantError::default, |a, b| Ok(a.merge(b)))
}

/// The calibration states clamped into the box (a visited state beyond the
/// margin would not quantize).
fn clamp_rows(x: &Matrix, bx: &StateBox) -> Matrix {
    let mut y = x.clone();
    y.data.chunks_exact_mut(x.cols.max(1)).for_each(|row| bx.project(row));
    y
}

/// monitor-core's bound on V's activation-rounding error.
fn rounding_bound(net: &NetArrays) -> f32 {
    let (mut front, mut back) = ([0.0f32; MAX_WIDTH], [0.0f32; MAX_WIDTH]);
    monitor_core::reference::error_bound(&net.view(), &mut front, &mut back, false)
}
