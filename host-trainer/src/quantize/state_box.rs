//! The state box over which a model is quantized and certified, and the
//! observation scaling it implies.
//!
//! The box is `[lo, hi]` per observation dimension. The first two dimensions
//! are the goal vector `sink − position`, chosen per robot to cover every goal
//! vector the monitor can feed (see [`StateBox::from_states`]); the others come
//! from visited states with a margin. monitor-core quantizes input `i` as
//! `round(x · inv_step[i])` with no zero point and faults beyond ±127 steps,
//! so `inv_step[i] = 127 / max(|lo_i|, |hi_i|)`: every in-box value is
//! representable.

use rand::Rng;

use crate::export::error::CertifyError;
use crate::nn::Matrix;

/// Largest int8 magnitude of a scaled input.
const STEPS: f32 = 127.0;

/// Absolute widening of every intrinsic dimension, in its own units: a sensor
/// that never moved in training (the point's accelerometer z, exactly 9.81 in
/// simulation) still gets an interval that sensor noise of σ ≈ 0.03 stays
/// inside, instead of a width-0 box on which any reading would fault.
pub const MIN_PAD: f32 = 0.1;

/// Per-dimension bounds of the certified states.
#[derive(Debug, Clone, PartialEq)]
pub struct StateBox {
    /// Lower bounds, one per observation dimension.
    pub lo: Vec<f32>,
    /// Upper bounds, one per observation dimension.
    pub hi: Vec<f32>,
}

impl StateBox {
    /// A box from explicit bounds.
    ///
    /// # Errors
    /// [`CertifyError::BadBox`] when the lengths differ, fewer than two
    /// dimensions are given, a bound is not finite, or `lo > hi`.
    pub fn new(lo: Vec<f32>, hi: Vec<f32>) -> Result<Self, CertifyError> {
        let bad = |why: String| Err(CertifyError::BadBox(why));
        if lo.len() != hi.len() || lo.len() < 2 {
            return bad(format!("{} lower and {} upper bounds", lo.len(), hi.len()));
        }
        for (i, (&l, &h)) in lo.iter().zip(&hi).enumerate() {
            if !(l.is_finite() && h.is_finite() && l <= h && (l != 0.0 || h != 0.0)) {
                return bad(format!("dimension {i}: [{l}, {h}]"));
            }
        }
        Ok(Self { lo, hi })
    }

    /// The box of a robot from visited `states`: see [`StateBox::from_ranges`].
    ///
    /// # Errors
    /// [`CertifyError::BadBox`] for an empty state set or a non-positive half-width.
    pub fn from_states(
        states: &Matrix,
        goal_half_width: f32,
        margin: f32,
    ) -> Result<Self, CertifyError> {
        if states.rows == 0 {
            return Err(CertifyError::BadBox("no visited states".into()));
        }
        let mut lo = vec![f32::INFINITY; states.cols];
        let mut hi = vec![f32::NEG_INFINITY; states.cols];
        for row in states.data.chunks_exact(states.cols.max(1)) {
            for ((l, h), &x) in lo.iter_mut().zip(hi.iter_mut()).zip(row) {
                *l = l.min(x);
                *h = h.max(x);
            }
        }
        Self::from_ranges(&lo, &hi, goal_half_width, margin)
    }

    /// The box of a robot: the goal vector in `[-goal_half_width,
    /// goal_half_width]²`, and every other dimension spanning the visited
    /// range `[min, max]` widened by `margin` times its width plus [`MIN_PAD`]
    /// on each side.
    ///
    /// # Errors
    /// [`CertifyError::BadBox`] for mismatched or non-finite ranges or a
    /// non-positive half-width.
    pub fn from_ranges(
        min: &[f32],
        max: &[f32],
        goal_half_width: f32,
        margin: f32,
    ) -> Result<Self, CertifyError> {
        if min.len() != max.len()
            || min.len() < 2
            || goal_half_width.is_nan()
            || goal_half_width <= 0.0
        {
            let why =
                format!("{} minima, {} maxima, goal ±{goal_half_width}", min.len(), max.len());
            return Err(CertifyError::BadBox(why));
        }
        let (mut lo, mut hi) = (min.to_vec(), max.to_vec());
        for (l, h) in lo.iter_mut().zip(hi.iter_mut()).skip(2) {
            let pad = margin * (*h - *l) + MIN_PAD;
            (*l, *h) = (*l - pad, *h + pad);
        }
        lo[..2].fill(-goal_half_width);
        hi[..2].fill(goal_half_width);
        Self::new(lo, hi)
    }

    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.lo.len()
    }

    /// `127 / max(|lo|, |hi|)` per dimension: the reciprocal step that puts
    /// the box's farthest face on the last int8 step.
    ///
    /// Rounded down until the face itself scales to at most 127 in `f32`
    /// (monitor-core's test), so no in-box value faults.
    pub fn inv_step(&self) -> Vec<f32> {
        let step = |face: f32| {
            let mut s = STEPS / face;
            while face * s > STEPS {
                s = s.next_down();
            }
            s
        };
        self.lo.iter().zip(&self.hi).map(|(l, h)| step(l.abs().max(h.abs()))).collect()
    }

    /// The largest goal-vector norm inside the box (its corner).
    pub fn max_goal_norm(&self) -> f32 {
        let axis = |i: usize| self.lo[i].abs().max(self.hi[i].abs());
        axis(0).hypot(axis(1))
    }

    /// Clamps `x` into the box, dimension by dimension.
    pub fn project(&self, x: &mut [f32]) {
        for ((v, &l), &h) in x.iter_mut().zip(&self.lo).zip(&self.hi) {
            *v = v.clamp(l, h);
        }
    }

    /// Writes one state drawn uniformly from the box into `x`.
    pub fn sample(&self, rng: &mut impl Rng, x: &mut [f32]) {
        for ((v, &l), &h) in x.iter_mut().zip(&self.lo).zip(&self.hi) {
            *v = if l < h { rng.random_range(l..=h) } else { l };
        }
    }

    /// `rows` states with each coordinate on a face of the box (`lo` or `hi`,
    /// one chance in four each) or uniform between: in 14 or 26 dimensions
    /// uniform draws almost never come near the corners, where the int8 error
    /// of V can peak.
    pub fn sample_faces(&self, rng: &mut impl Rng, rows: usize) -> Matrix {
        let mut m = self.sample_matrix(rng, rows);
        for row in m.data.chunks_exact_mut(self.dims()) {
            for ((v, &l), &h) in row.iter_mut().zip(&self.lo).zip(&self.hi) {
                match rng.random_range(0..4u8) {
                    0 => *v = l,
                    1 => *v = h,
                    _ => {}
                }
            }
        }
        m
    }

    /// `rows` states drawn uniformly from the box.
    pub fn sample_matrix(&self, rng: &mut impl Rng, rows: usize) -> Matrix {
        let mut m = Matrix::zeros(rows, self.dims());
        for row in m.data.chunks_exact_mut(self.dims()) {
            self.sample(rng, row);
        }
        m
    }
}
