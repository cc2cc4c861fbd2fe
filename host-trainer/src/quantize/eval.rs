//! Evaluating the shipped int8 networks by calling monitor-core itself, and
//! measuring their error against the float networks.
//!
//! Nothing here re-implements the integer arithmetic: inputs go through
//! [`ObservationScaling::quantize`], V and the policy through
//! [`QMlp::first_layer_partial`] and [`QMlp::eval_with_partial`], the same
//! calls [`monitor_core::Monitor`] makes, so the numbers follow whatever
//! rounding monitor-core ships.

use model_bundle::ModelArrays;
use monitor_core::qmlp::GOAL_DIMS;
use monitor_core::qmlp::Partial;
use monitor_core::{LyapunovForm, ObservationScaling, QMlp, Scratch};
use rayon::prelude::*;

use crate::export::error::CertifyError;
use crate::nn::{Matrix, Mlp};
use crate::v_function::VFunction;

/// Widest layer this evaluator supports (the car's nets are 128 wide).
pub const MAX_WIDTH: usize = 256;
/// Rows per parallel work item.
const CHUNK: usize = 512;

/// The int8 V and policy of a model, ready to evaluate.
#[derive(Debug, Clone)]
pub struct QuantEval<'a> {
    lyapunov: QMlp<'a>,
    form: LyapunovForm,
    policy: QMlp<'a>,
    scaling: ObservationScaling<'a>,
}

impl<'a> QuantEval<'a> {
    /// The evaluator of `arrays` (its table may still be empty).
    ///
    /// # Errors
    /// [`CertifyError::Model`] when a network or the scaling fails
    /// monitor-core's validation, [`CertifyError::Unsupported`] for a layer
    /// wider than [`MAX_WIDTH`].
    pub fn new(arrays: &'a ModelArrays) -> Result<Self, CertifyError> {
        let view = arrays.view();
        view.scaling.validate()?;
        view.lyapunov.validate()?;
        view.policy.validate()?;
        for (net, q) in [("lyapunov", &view.lyapunov), ("policy", &view.policy)] {
            if q.max_width() > MAX_WIDTH || q.inputs() != view.scaling.dims() {
                let why = format!("{} inputs, width {}", q.inputs(), q.max_width());
                return Err(CertifyError::Unsupported { net, why });
            }
        }
        view.lyapunov_form.validate()?;
        let form = view.lyapunov_form;
        Ok(Self { lyapunov: view.lyapunov, form, policy: view.policy, scaling: view.scaling })
    }

    /// Input dimensions.
    pub fn dims(&self) -> usize {
        self.scaling.dims()
    }

    fn quantize(&self, x: &[f32], q: &mut [i8; MAX_WIDTH]) -> Result<(), CertifyError> {
        for (dim, (&value, slot)) in x.iter().zip(q.iter_mut()).enumerate() {
            *slot = self.scaling.quantize(dim, value).map_err(|source| CertifyError::Input {
                dim,
                value,
                source,
            })?;
        }
        Ok(())
    }

    fn eval(&self, net: &QMlp<'_>, x: &[f32], out: &mut [f32]) -> Result<(), CertifyError> {
        let mut q = [0i8; MAX_WIDTH];
        self.quantize(x, &mut q)?;
        let mut partial = Partial::<MAX_WIDTH>::default();
        net.first_layer_partial(&q[GOAL_DIMS..x.len().max(GOAL_DIMS)], &mut partial);
        let mut scratch = Scratch::<MAX_WIDTH>::default();
        net.eval_with_partial(&partial, [q[0], q[1]], &mut scratch, out);
        Ok(())
    }

    /// `V_q(x)`, the value the monitor computes for observation `x`.
    ///
    /// # Errors
    /// [`CertifyError::Input`] when a value of `x` does not quantize.
    pub fn value(&self, x: &[f32]) -> Result<f32, CertifyError> {
        let mut v = [0.0f32];
        self.eval(&self.lyapunov, x, &mut v)?;
        let goal2 = x.first().zip(x.get(1)).map_or(0.0, |(gx, gy)| gx * gx + gy * gy);
        Ok(self.form.value(v[0], goal2))
    }

    /// The monitor's action for `x`: the int8 policy squashed by `tanh` and
    /// clamped to `[-1, 1]`, as monitor-core's step does.
    ///
    /// # Errors
    /// [`CertifyError::Input`] when a value of `x` does not quantize.
    pub fn action(&self, x: &[f32], out: &mut [f32]) -> Result<(), CertifyError> {
        self.eval(&self.policy, x, out)?;
        out.iter_mut().for_each(|a| *a = a.tanh().clamp(-1.0, 1.0));
        Ok(())
    }

    /// `V_q` of every row of `x`, in parallel.
    ///
    /// # Errors
    /// The first [`CertifyError::Input`].
    pub fn values(&self, x: &Matrix) -> Result<Vec<f32>, CertifyError> {
        let mut v = vec![0.0f32; x.rows];
        let rows = x.data.par_chunks(CHUNK * x.cols.max(1));
        rows.zip(v.par_chunks_mut(CHUNK)).try_for_each(|(rows, out)| {
            rows.chunks_exact(x.cols).zip(out).try_for_each(|(row, o)| {
                *o = self.value(row)?;
                Ok::<(), CertifyError>(())
            })
        })?;
        Ok(v)
    }
}

/// Worst errors of the int8 networks against the float ones over a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuantError {
    /// States evaluated.
    pub samples: usize,
    /// `max |V_q − V_f|`.
    pub v_max: f32,
    /// Mean `|V_q − V_f|`.
    pub v_mean: f32,
    /// `max_i |a_q,i − a_f,i|` over actions in `[-1, 1]`.
    pub action_max: f32,
    /// Mean of the per-state worst action component error.
    pub action_mean: f32,
    /// `max |V_q − V_f|` and the state count per level of `V_f` ([`level_of`]): how the
    /// error the one bound `b` covers is spread over V's range.
    pub by_level: [(f32, usize); LEVELS],
}

/// Levels of [`QuantError::by_level`]: `V_f` below 0.5, then octaves from 0.5 up, the
/// last open above.
pub const LEVELS: usize = 8;

/// The level of a value of `V_f`: 0 below 0.5, then `i` for `[2^(i−2), 2^(i−1))`, the
/// last from 32 up.
pub fn level_of(v: f32) -> usize {
    (0..LEVELS - 1).find(|&i| v < 0.5 * (1u32 << i) as f32).unwrap_or(LEVELS - 1)
}

/// The lower edge of level `i` of [`level_of`] (none for level 0).
pub fn level_floor(i: usize) -> Option<f32> {
    (i > 0).then(|| 0.25 * (1u32 << i) as f32)
}

impl QuantError {
    /// Merges two measurements.
    pub fn merge(self, other: Self) -> Self {
        let n = (self.samples + other.samples).max(1) as f32;
        let mean = |a: f32, b: f32| (a * self.samples as f32 + b * other.samples as f32) / n;
        Self {
            samples: self.samples + other.samples,
            v_max: self.v_max.max(other.v_max),
            v_mean: mean(self.v_mean, other.v_mean),
            action_max: self.action_max.max(other.action_max),
            action_mean: mean(self.action_mean, other.action_mean),
            by_level: std::array::from_fn(|i| {
                let (a, b) = (self.by_level[i], other.by_level[i]);
                (a.0.max(b.0), a.1 + b.1)
            }),
        }
    }
}

/// Errors of `q` against float `v` and `policy` on the rows of `x`.
///
/// # Errors
/// The first [`CertifyError::Input`].
pub fn measure(
    q: &QuantEval<'_>,
    v: &VFunction,
    policy: &Mlp,
    x: &Matrix,
) -> Result<QuantError, CertifyError> {
    let v_f = v.forward(x);
    let a_f = policy.forward(x);
    let v_q = q.values(x)?;
    let actions = a_f.cols;
    let mut a_q = vec![0.0f32; actions];
    let (mut v_sum, mut a_sum) = (0.0f64, 0.0f64);
    let mut err = QuantError { samples: x.rows, ..QuantError::default() };
    for (r, (&vq, &vf)) in v_q.iter().zip(&v_f.data).enumerate() {
        let dv = (vq - vf).abs();
        q.action(x.row(r), &mut a_q)?;
        let da = a_q
            .iter()
            .zip(a_f.row(r))
            .map(|(a, b)| (a - b.clamp(-1.0, 1.0)).abs())
            .fold(0.0, f32::max);
        err.v_max = err.v_max.max(dv);
        let level = &mut err.by_level[level_of(vf)];
        *level = (level.0.max(dv), level.1 + 1);
        err.action_max = err.action_max.max(da);
        v_sum += f64::from(dv);
        a_sum += f64::from(da);
    }
    let n = x.rows.max(1) as f64;
    err.v_mean = (v_sum / n) as f32;
    err.action_mean = (a_sum / n) as f32;
    Ok(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_are_octaves_from_a_half() {
        let values = [0.0, 0.49, 0.5, 0.99, 1.0, 31.9, 32.0, 1e9, f32::NAN];
        assert_eq!(values.map(level_of), [0, 0, 1, 1, 2, 6, 7, 7, 7]);
        for i in 1..LEVELS {
            assert_eq!(level_floor(i).map(level_of), Some(i));
        }
        assert_eq!(level_floor(0), None);
    }
}
