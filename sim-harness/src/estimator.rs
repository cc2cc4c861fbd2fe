//! The board's position estimate, for a position sensor too noisy to feed the
//! monitor raw.
//!
//! Each period the previous estimate is carried forward by the odometry, and
//! then pulled towards the position reading by a constant gain `k`: a
//! complementary filter, the steady state of a Kalman filter for a position
//! that the odometry moves and a sensor reads in white noise. The odometry of
//! a robot with dynamics (point, car) is the mean of the last two velocity
//! readings ([`Robot::planar_velocity`]) over one control period; that of a
//! robot whose motion is its command (sweeping) is the displacement that the
//! applied action commands ([`Robot::commanded_step`]), summed over the periods
//! since the last estimate, since the board knows every action it applied.
//! Every robot model here has one of the two; a robot with neither would read
//! its position raw. With
//! reading noise σ and exact odometry the estimate's error has the standard
//! deviation `σ·√(k/(2 − k))` (0.23σ at `k = 0.1`); the velocity noise adds a
//! drift that the gain pulls back, so the error stays bounded.
//!
//! The estimate no longer repeats a frozen position reading bit for bit (the
//! odometry still moves it), so with the filter on, the monitor's
//! frozen-position check does not see a stuck position sensor; the gain
//! then pulls the estimate to the frozen reading instead.
//!
//! A frame with a non-finite position or velocity passes through unchanged,
//! so the monitor faults on it. The estimate then waits: the next good frame
//! carries it forward over every period since the last one, so a lost frame
//! does not leave it behind a moving robot.

use crate::robot::Robot;

/// Why a board cannot estimate the position.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The gain is outside `(0, 1]`.
    #[error("position filter gain {0} is not in (0, 1]")]
    Gain(f64),
}

/// A constant-gain position estimate (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionEstimator {
    gain: f64,
    estimate: Option<[f64; 2]>,
    velocity: [f64; 2],
    /// Periods since the frame of `estimate` and `velocity`.
    periods: u32,
    /// The commanded displacement over those periods.
    commanded: [f64; 2],
}

impl PositionEstimator {
    /// An estimator that weighs each reading by `gain`, in `(0, 1]` (1: the raw reading).
    ///
    /// # Errors
    /// [`FilterError::Gain`] outside `(0, 1]`.
    pub fn new(gain: f64) -> Result<Self, FilterError> {
        if gain > 0.0 && gain <= 1.0 {
            Ok(Self { gain, estimate: None, velocity: [0.0; 2], periods: 0, commanded: [0.0; 2] })
        } else {
            Err(FilterError::Gain(gain))
        }
    }

    /// The estimate after the position reading `z` and the intrinsic reading
    /// `intrinsic` of `robot`, `applied` being the action applied over the
    /// period that led to them; the first good frame starts it.
    pub fn update(
        &mut self,
        robot: &dyn Robot,
        z: [f64; 2],
        intrinsic: &[f64],
        applied: &[f64],
    ) -> [f64; 2] {
        self.periods = self.periods.saturating_add(1);
        let finite = |v: &[f64; 2]| v.iter().all(|c| c.is_finite());
        let step = robot.commanded_step(applied);
        if let Some(s) = step.filter(finite) {
            self.commanded = std::array::from_fn(|i| self.commanded[i] + s[i]);
        }
        // A kinematic robot reads no velocity: its command is all its motion.
        let velocity = step.map_or_else(|| robot.planar_velocity(intrinsic), |_| Some([0.0; 2]));
        let (Some(velocity), true) = (velocity.filter(finite), finite(&z)) else {
            return z;
        };
        let dt = robot.control_period() * f64::from(self.periods);
        let next = match self.estimate {
            None => z,
            Some(e) => std::array::from_fn(|i| {
                let moved = 0.5 * (self.velocity[i] + velocity[i]) * dt + self.commanded[i];
                let predicted = e[i] + moved;
                predicted + self.gain * (z[i] - predicted)
            }),
        };
        (self.estimate, self.velocity, self.periods) = (Some(next), velocity, 0);
        self.commanded = [0.0; 2];
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotKind, make_robot};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn intrinsic(robot: &dyn Robot) -> Vec<f64> {
        let mut raw = vec![0.0; robot.intrinsic_dim()];
        robot.intrinsic_obs(&mut raw);
        raw
    }

    /// RMS error of the raw readings and of the estimate over a random drive, the position
    /// read with noise `sigma`, every other sensor with `sigma / 2.5`, and every `lose`-th
    /// frame lost (read as NaN).
    fn errors(kind: RobotKind, gain: f64, sigma: f64, lose: usize) -> (f64, f64) {
        let mut robot = make_robot(kind);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        robot.reset(&mut rng, [0.0, 0.0]);
        let mut est = PositionEstimator::new(gain).unwrap();
        let noise = Normal::new(0.0, sigma).unwrap();
        let (mut raw2, mut est2) = (0.0, 0.0);
        let mut action = vec![0.0; robot.action_dim()];
        for step in 0..2000 {
            if step % 50 == 0 {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..1.0));
            }
            robot.step(&action);
            let p = robot.position();
            let mut z = [p[0] + noise.sample(&mut rng), p[1] + noise.sample(&mut rng)];
            let mut obs = intrinsic(robot.as_ref());
            obs.iter_mut().for_each(|x| *x += noise.sample(&mut rng) / 2.5);
            if step % lose == lose - 1 {
                z = [f64::NAN; 2];
                obs.fill(f64::NAN);
            }
            let e = est.update(robot.as_ref(), z, &obs, &action);
            if step >= 100 && e[0].is_finite() {
                raw2 += (z[0] - p[0]).powi(2) + (z[1] - p[1]).powi(2);
                est2 += (e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2);
            }
        }
        let n = 2.0 * (1900 - 1900 / lose) as f64;
        ((raw2 / n).sqrt(), (est2 / n).sqrt())
    }

    #[test]
    fn odometry_follows_the_robot() {
        // 2000 periods nearly on the odometry alone: a wrong sign or axis would be off by
        // metres; the car's tilt and wheel slip leave about a centimetre. The sweeping robot's
        // commands are its motion, so a command paired with the wrong period shows at once.
        for (kind, drift) in
            [(RobotKind::Sweeping, 1e-9), (RobotKind::Point, 0.03), (RobotKind::Car, 0.03)]
        {
            let (_, clean) = errors(kind, 0.001, 0.0, usize::MAX);
            assert!(clean < drift, "{kind:?}: dead reckoning drifted {clean} m");
        }
    }

    #[test]
    fn the_estimate_is_closer_than_the_reading() {
        for kind in [RobotKind::Sweeping, RobotKind::Point, RobotKind::Car] {
            let (raw, est) = errors(kind, 0.1, 0.05, usize::MAX);
            assert!((raw - 0.05).abs() < 0.005, "{kind:?}: raw {raw}");
            assert!(est < 0.3 * raw, "{kind:?}: estimate {est} against raw {raw}");
        }
    }

    #[test]
    fn a_lost_frame_does_not_leave_the_estimate_behind() {
        for kind in [RobotKind::Sweeping, RobotKind::Point, RobotKind::Car] {
            let (_, every_frame) = errors(kind, 0.05, 0.0, usize::MAX);
            let (_, lossy) = errors(kind, 0.05, 0.0, 3);
            assert!(lossy < every_frame + 0.002, "{kind:?}: {lossy} with a third lost");
        }
    }

    #[test]
    fn bad_readings_pass_through_and_change_nothing() {
        let robot = make_robot(RobotKind::Point);
        let mut est = PositionEstimator::new(0.5).unwrap();
        let obs = intrinsic(robot.as_ref());
        assert_eq!(est.update(robot.as_ref(), [1.0, 2.0], &obs, &[0.0; 2]), [1.0, 2.0]);
        let before = est;
        assert!(est.update(robot.as_ref(), [f64::NAN, 0.0], &obs, &[0.0; 2])[0].is_nan());
        assert_eq!(
            (est.estimate, est.velocity, est.periods),
            (before.estimate, before.velocity, 1)
        );
        assert!(PositionEstimator::new(0.0).is_err() && PositionEstimator::new(1.5).is_err());
    }

    #[test]
    fn a_kinematic_robot_is_carried_by_its_commands() {
        let sweeping = make_robot(RobotKind::Sweeping);
        let mut est = PositionEstimator::new(0.5).unwrap();
        assert_eq!(est.update(sweeping.as_ref(), [5.0, 5.0], &[], &[0.0; 2]), [5.0, 5.0]);
        // A lost frame: its period's command is carried to the next good one.
        assert!(est.update(sweeping.as_ref(), [f64::NAN; 2], &[], &[1.0, -1.0])[0].is_nan());
        let e = est.update(sweeping.as_ref(), [5.0, 5.0], &[], &[2.0, f64::NAN]);
        assert!((e[0] - 5.005).abs() < 1e-12 && (e[1] - 4.995).abs() < 1e-12, "{e:?}");
        // A command beyond the actuator's range moves the robot by its clipped step.
        let e = est.update(sweeping.as_ref(), [5.015, 4.985], &[], &[2.0, -3.0]);
        assert!((e[0] - 5.015).abs() < 1e-12 && (e[1] - 4.985).abs() < 1e-12, "{e:?}");
    }
}
