//! The paper's sweeping robot: a point that moves by `0.01·a` per step.

use super::{Robot, RobotKind};

/// Displacement per unit action and step, metres (REFERENCE.md).
const STEP_GAIN: f64 = 0.01;

/// The sweeping robot: `p ← p + 0.01·clip(a, −1, 1)`, then optionally clipped to a box.
///
/// Without bounds (the default) the step is the bare displacement and keeping the robot on the
/// floor is the loop's business; [`Sweeping::with_bounds`] clips to an axis-aligned box instead,
/// as the authors' environment clips to its map.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweeping {
    position: [f64; 2],
    bounds: Option<([f64; 2], [f64; 2])>,
}

impl Sweeping {
    /// An unbounded sweeping robot at the origin.
    pub fn new() -> Sweeping {
        Sweeping { position: [0.0; 2], bounds: None }
    }

    /// A sweeping robot whose every step is clipped to the box `[lower, upper]` (per axis).
    pub fn with_bounds(lower: [f64; 2], upper: [f64; 2]) -> Sweeping {
        Sweeping { position: [0.0; 2], bounds: Some((lower, upper)) }
    }
}

impl Default for Sweeping {
    fn default() -> Self {
        Sweeping::new()
    }
}

impl Robot for Sweeping {
    fn kind(&self) -> RobotKind {
        RobotKind::Sweeping
    }

    fn action_dim(&self) -> usize {
        2
    }

    fn intrinsic_dim(&self) -> usize {
        0
    }

    fn control_period(&self) -> f64 {
        1.0
    }

    fn reset(&mut self, _rng: &mut dyn rand::RngCore, position: [f64; 2]) {
        self.position = position;
    }

    fn step(&mut self, action: &[f64]) {
        for (k, p) in self.position.iter_mut().enumerate() {
            *p += STEP_GAIN * action[k].clamp(-1.0, 1.0);
            if let Some((lo, hi)) = self.bounds {
                *p = p.clamp(lo[k], hi[k]);
            }
        }
    }

    fn position(&self) -> [f64; 2] {
        self.position
    }

    /// `0.01·clip(a, −1, 1)`; a step the box clips is shorter than this.
    fn commanded_step(&self, action: &[f64]) -> Option<[f64; 2]> {
        let [x, y] = *action else { return None };
        Some([x, y].map(|a| STEP_GAIN * a.clamp(-1.0, 1.0)))
    }

    fn heading(&self) -> f64 {
        0.0
    }

    fn intrinsic_obs(&self, _out: &mut [f64]) {}

    fn rest_intrinsic_obs(&self, _out: &mut [f64]) {}

    fn boxed_clone(&self) -> Box<dyn Robot> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_clips_action_and_bounds() {
        let mut r = Sweeping::with_bounds([-1.0, -1.0], [1.0, 1.0]);
        r.reset(
            &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
            [0.995, 0.0],
        );
        r.step(&[5.0, -0.5]);
        let p = r.position();
        assert!((p[0] - 1.0).abs() < 1e-15 && (p[1] + 0.005).abs() < 1e-15, "{p:?}");
        let mut free = Sweeping::new();
        free.step(&[2.0, 0.0]);
        free.step(&[2.0, 0.0]);
        assert!((free.position()[0] - 0.02).abs() < 1e-15);
    }
}
