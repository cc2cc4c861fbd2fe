//! Robot dynamics behind one trait.
//!
//! [`Robot`] is the seam between the closed loop (and the trainer) and a robot's physics. The three
//! robots here are native Rust: [`Sweeping`] (the paper's displacement robot), [`Point`] (Safety
//! Gym's point, a closed-form model exact to rounding) and [`Car`] (Safety Gym's car, a
//! re-implementation of MuJoCo's rigid-body and soft-contact pipeline for that one model). A later
//! MuJoCo-backed robot, or a quadruped with 12 actuators, is another implementor behind a cargo
//! feature; nothing outside this module needs to change.
//!
//! [`fidelity`] replays the MuJoCo golden trajectories against these models.

mod car;
pub mod fidelity;
mod kind;
mod point;
mod sweeping;

use std::fmt;

pub use car::Car;
pub use kind::{Geometry, RobotKind, UnknownRobot};
pub use point::Point;
pub use sweeping::Sweeping;

/// A simulated robot: its action and observation sizes, its clock, and its state.
///
/// The observation the monitor sees is `[goal − position (world frame), intrinsic_obs]`
/// ([`Robot::observation`]). Intrinsic sensors come in the sorted key order of Safety Gym's
/// observation dictionary and in its units (REFERENCE.md).
///
/// The trait is dyn-compatible: the loop and the trainer hold `Box<dyn Robot>` or a generic.
pub trait Robot: Send + Sync + fmt::Debug {
    /// Which robot this is.
    fn kind(&self) -> RobotKind;

    /// Number of actuators; every action entry is clipped to `[-1, 1]`.
    fn action_dim(&self) -> usize;

    /// Number of sensor values after the 2-D goal vector (sweeping 0, point 12, car 24).
    fn intrinsic_dim(&self) -> usize;

    /// Seconds of simulated time per control step (for sweeping, a nominal 1.0: its step is a
    /// displacement, not a time integration).
    fn control_period(&self) -> f64;

    /// Places the robot at rest with its body centre at `position`, with a heading drawn uniformly
    /// from `[0, 2π)` by `rng` (the sweeping robot has no heading and draws nothing).
    fn reset(&mut self, rng: &mut dyn rand::RngCore, position: [f64; 2]);

    /// Advances one control step: each action entry is clipped to `[-1, 1]` and held for the
    /// robot's whole frame skip.
    ///
    /// # Panics
    /// If `action.len() < self.action_dim()`; extra entries are ignored.
    fn step(&mut self, action: &[f64]);

    /// World-frame planar position of the body centre, metres.
    fn position(&self) -> [f64; 2];

    /// Yaw of the body frame's x axis, radians in `(-π, π]`. The point pushes along its x axis;
    /// the car's x axis is its wheel axle and it drives along body −y, towards `heading − π/2`.
    fn heading(&self) -> f64;

    /// Writes the current non-goal sensor readings into `out[..self.intrinsic_dim()]`.
    ///
    /// # Panics
    /// If `out.len() < self.intrinsic_dim()`.
    fn intrinsic_obs(&self, out: &mut [f64]);

    /// Writes the nominal at-rest sensor reading of the training sink `s_o` into
    /// `out[..self.intrinsic_dim()]`: accelerometer z = 9.81 m/s² (MuJoCo's gravity, as the
    /// fixtures' row 0 shows for the point), every other entry 0.
    ///
    /// Zero is exact at rest for the velocities; the magnetometer (`(−0.5·sin ψ, −0.5·cos ψ, 0)`
    /// at rest) and the car's ball orientation depend on the heading and the ball's history, so
    /// they have no heading-free rest value and keep the authors' convention of 0.
    ///
    /// # Panics
    /// If `out.len() < self.intrinsic_dim()`.
    fn rest_intrinsic_obs(&self, out: &mut [f64]);

    /// A boxed copy with the same state.
    fn boxed_clone(&self) -> Box<dyn Robot>;

    /// The world-frame planar velocity, m/s, that an intrinsic reading implies: its
    /// velocimeter turned by the heading its magnetometer reads ([`compass_velocity`]). `None`
    /// for a robot without those sensors, or a reading of the wrong width.
    fn planar_velocity(&self, intrinsic: &[f64]) -> Option<[f64; 2]> {
        let _ = intrinsic;
        None
    }

    /// The world-frame displacement, metres, that applying `action` for one control period
    /// commands, for a robot whose motion is its command (the sweeping robot): its odometry is
    /// the action the board applied. `None` for a robot with dynamics, whose command sets a
    /// force rather than a motion.
    fn commanded_step(&self, action: &[f64]) -> Option<[f64; 2]> {
        let _ = action;
        None
    }

    /// Length of the full observation: the goal vector plus the intrinsic sensors.
    fn obs_dim(&self) -> usize {
        2 + self.intrinsic_dim()
    }

    /// Writes the full observation `[goal − position, intrinsic_obs]` into
    /// `out[..self.obs_dim()]`.
    ///
    /// # Panics
    /// If `out.len() < self.obs_dim()`.
    fn observation(&self, goal: [f64; 2], out: &mut [f64]) {
        let p = self.position();
        out[0] = goal[0] - p[0];
        out[1] = goal[1] - p[1];
        self.intrinsic_obs(&mut out[2..]);
    }
}

/// World velocity from a body-frame velocity `(vx, vy)` and a body-frame magnetometer
/// reading `(mx, my)` of a world field `(0, field_y)`: the reading is the field turned by
/// `−ψ`, `(field_y·sin ψ, field_y·cos ψ)`, so it gives the heading without a trigonometric
/// call. `None` when the reading has no direction.
pub(crate) fn compass_velocity(
    [vx, vy]: [f64; 2],
    [mx, my]: [f64; 2],
    field_y: f64,
) -> Option<[f64; 2]> {
    let (s, c) = (mx / field_y, my / field_y);
    let norm = s.hypot(c);
    if norm.is_nan() || norm <= 1e-6 {
        return None;
    }
    let (s, c) = (s / norm, c / norm);
    Some([c * vx - s * vy, s * vx + c * vy])
}

impl Clone for Box<dyn Robot> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

/// A robot of `kind` at rest at the origin with heading 0.
///
/// # Examples
/// ```
/// use sim_harness::robot::{RobotKind, make_robot};
///
/// let mut car = make_robot(RobotKind::Car);
/// car.step(&[1.0, 1.0]); // both wheels forward for 0.04 s
/// let mut obs = vec![0.0; car.obs_dim()];
/// car.observation([1.0, 0.0], &mut obs);
/// assert_eq!(obs.len(), 26);
/// assert!(car.position()[1] < 0.0); // the car drives along its body −y axis
/// ```
pub fn make_robot(kind: RobotKind) -> Box<dyn Robot> {
    match kind {
        RobotKind::Sweeping => Box::new(Sweeping::new()),
        RobotKind::Point => Box::new(Point::new()),
        RobotKind::Car => Box::new(Car::new()),
    }
}

/// Wraps an angle to `(-π, π]`.
fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    // `floor` puts exactly +π at −π; the documented range is half-open at −π.
    if w <= -std::f64::consts::PI { w + two_pi } else { w }
}

/// A heading drawn uniformly from `[0, 2π)`, as Safety Gym's `random_rot` draws it.
fn random_heading(rng: &mut dyn rand::RngCore) -> f64 {
    use rand::Rng;
    rng.random_range(0.0..std::f64::consts::TAU)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        let pi = std::f64::consts::PI;
        for a in [-10.0, -pi, 0.0, 3.0, pi, 7.0] {
            let w = wrap_angle(a);
            assert!(w > -pi && w <= pi, "{a} -> {w}");
            let turns = (a - w) / std::f64::consts::TAU;
            assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}");
        }
    }

    #[test]
    fn observation_is_goal_offset_then_sensors() {
        let mut r = make_robot(RobotKind::Point);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        r.reset(&mut rng, [0.25, -1.0]);
        let mut obs = vec![0.0; r.obs_dim()];
        r.observation([1.0, 1.0], &mut obs);
        assert_eq!(&obs[..2], &[0.75, 2.0]);
        let mut sensors = vec![0.0; r.intrinsic_dim()];
        r.intrinsic_obs(&mut sensors);
        assert_eq!(&obs[2..], &sensors[..]);
        let h = r.heading();
        assert!((0.0..std::f64::consts::TAU).contains(&h.rem_euclid(std::f64::consts::TAU)));
    }

    #[test]
    fn factory_dims() {
        for kind in RobotKind::ALL {
            let r = make_robot(kind);
            assert_eq!(r.kind(), kind);
            assert_eq!(r.action_dim(), 2);
            let want = match kind {
                RobotKind::Sweeping => 0,
                RobotKind::Point => 12,
                RobotKind::Car => 24,
            };
            assert_eq!(r.intrinsic_dim(), want);
            assert_eq!(r.obs_dim(), want + 2);
        }
    }
}
