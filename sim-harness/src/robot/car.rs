//! Safety Gym's car robot: a native re-implementation of MuJoCo 2.3.3's pipeline for `car.xml`.
//!
//! The car is a chassis on a free joint, two wheels on hinges driven by torque motors, and a
//! passive rear ball on a ball joint. It moves only through its floor contacts, which MuJoCo
//! resolves with soft constraints. The wheels slip most of the time (0.02 N·m over a 5 cm radius
//! asks for 0.4 N of traction; friction offers about 0.1 N per wheel), so a rolling-without-
//! slipping or fitted differential-drive model is far off. Instead each physics step does what
//! `mj_step` does for this one model:
//!
//! 1. kinematics, mass matrix and bias forces of the tree ([`tree`]);
//! 2. passive damping and motor torques, the unconstrained acceleration `a₀ = M⁻¹·f`;
//! 3. floor contacts ([`collision`]) and their ten pyramid rows each ([`constraint`]);
//! 4. the constrained acceleration, the exact optimum of MuJoCo's convex problem ([`solver`]);
//! 5. MuJoCo's Euler step: `(M + h·D)·a = f + Jᵀλ`, `v += h·a`, then positions (quaternions
//!    rotated in the body frame) with the new velocity.
//!
//! What differs from MuJoCo is summation order (rounding) and the solver's stopping rule (exact
//! here, a relative tolerance of 1e-8 there). The cost is about 10 µs per physics step.
//! docs/FIDELITY.md measures the result: ≤ 5e-9 m from MuJoCo over 500 control steps.

mod collision;
mod constraint;
mod linalg;
mod model;
mod solver;
mod spatial;
mod tree;

use std::sync::{Mutex, PoisonError};

use self::linalg::{Cholesky, VecN};
use self::model::{
    AGENT, CarModel, DOF_BALL, DOF_LEFT, DOF_RIGHT, FRAME_SKIP, MAGNETIC_FIELD, NQ, NV, QPOS_BALL,
    QPOS_LEFT, QPOS_RIGHT, REST_HEIGHT, TIMESTEP, WHEEL_TORQUE_LIMIT,
};
use self::spatial::{
    add, cross, halves, mat_t_vec, quat_integrate, quat_normalize, quat_to_mat, sub,
};
use super::{Robot, RobotKind, random_heading};

/// Number of intrinsic sensor values (see [`Car::intrinsic_obs`]).
const INTRINSIC_DIM: usize = 24;

/// Safety Gym's car.
#[derive(Debug)]
pub struct Car {
    model: CarModel,
    state: State,
    /// Constraint-row scratch (30 kB), reused by every forward pass so that neither stepping nor
    /// observing allocates or clears it. Stepping owns it through `&mut self`; the observation,
    /// read through `&self`, locks it (uncontended: a few nanoseconds).
    rows: Mutex<Box<constraint::Rows>>,
}

impl Clone for Car {
    fn clone(&self) -> Car {
        Car {
            model: self.model.clone(),
            state: self.state,
            rows: Mutex::new(Box::new(constraint::Rows::new())),
        }
    }
}

/// The dynamic state: MuJoCo's `qpos`, `qvel`, `ctrl` and `qacc_warmstart`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    qpos: [f64; NQ],
    qvel: VecN,
    /// Wheel torques being held (N·m), after clipping.
    torque: [f64; 2],
    /// Last constrained acceleration: the solver's warm start.
    warm: VecN,
}

/// Everything one forward pass produces that the step and the sensors need.
struct Forward {
    frames: tree::Frames,
    mass: linalg::MatN,
    /// Smooth forces: passive + actuator − bias.
    smooth: VecN,
    solution: solver::Solution,
}

impl Car {
    /// The car at rest at the origin, heading 0 (MuJoCo's default state: chassis at 0.1 m, all
    /// contacts at distance 0).
    pub fn new() -> Car {
        let mut car = Car {
            model: CarModel::new(),
            state: State { qpos: [0.0; NQ], qvel: [0.0; NV], torque: [0.0; 2], warm: [0.0; NV] },
            rows: Mutex::new(Box::new(constraint::Rows::new())),
        };
        car.place([0.0, 0.0], 0.0);
        car
    }

    /// MuJoCo's `qpos`: chassis position and quaternion, left and right wheel angles, ball
    /// quaternion.
    pub fn qpos(&self) -> &[f64; NQ] {
        &self.state.qpos
    }

    /// MuJoCo's `qvel`: chassis linear (world) and angular (body) velocity, wheel rates, ball
    /// angular velocity (ball frame).
    pub fn qvel(&self) -> &[f64; NV] {
        &self.state.qvel
    }

    /// Sets the full state; the held torques and the warm start become zero.
    pub fn set_state(&mut self, qpos: &[f64; NQ], qvel: &[f64; NV]) {
        self.state = State { qpos: *qpos, qvel: *qvel, torque: [0.0; 2], warm: [0.0; NV] };
    }

    /// At rest at `position` with yaw `heading`, chassis at its nominal height.
    fn place(&mut self, position: [f64; 2], heading: f64) {
        let (s, c) = (heading * 0.5).sin_cos();
        let mut qpos = [0.0; NQ];
        qpos[..7].copy_from_slice(&[position[0], position[1], REST_HEIGHT, c, 0.0, 0.0, s]);
        qpos[QPOS_BALL] = 1.0;
        self.set_state(&qpos, &[0.0; NV]);
    }

    /// One physics step (`mj_step` with the Euler integrator).
    fn substep(&mut self) {
        // A poisoned lock only means a panic elsewhere mid-pass; the rows are rebuilt anyway.
        let rows = self.rows.get_mut().unwrap_or_else(PoisonError::into_inner);
        let fwd = forward(&self.model, &self.state, rows);
        let state = &mut self.state;
        // Euler: joint damping implicit, everything else explicit.
        let mut h = fwd.mass;
        for (i, row) in h.iter_mut().enumerate() {
            row[i] += TIMESTEP * self.model.damping[i];
        }
        let total: VecN = std::array::from_fn(|i| fwd.smooth[i] + fwd.solution.qfrc[i]);
        let qacc = Cholesky::factor(&h).solve(&total);
        for (v, a) in state.qvel.iter_mut().zip(&qacc) {
            *v += TIMESTEP * a;
        }
        state.warm = fwd.solution.qacc;
        integrate_positions(&mut state.qpos, &state.qvel);
    }

    /// The chassis-site readings as MuJoCo's sensors compute them after `mj_forward`:
    /// accelerometer, velocimeter, gyro, magnetometer, all in the chassis frame.
    fn site_sensors(&self) -> [[f64; 3]; 4] {
        let fwd = {
            let mut rows = self.rows.lock().unwrap_or_else(PoisonError::into_inner);
            forward(&self.model, &self.state, &mut rows)
        };
        let f = &fwd.frames;
        let qvel = &self.state.qvel;
        let cacc = tree::accelerations(f, qvel, &fwd.solution.qacc);
        let (cvel, _) = tree::velocities(f, qvel);
        let rot = &f.xmat[AGENT];
        let arm = sub(f.xpos[AGENT], f.com);
        let (w, v_com) = halves(&cvel[AGENT]);
        let (alpha, a_com) = halves(&cacc[AGENT]);
        let v_site = add(v_com, cross(w, arm));
        // Spatial to classical acceleration at the site: a + α × r + ω × v.
        let a_site = add(add(a_com, cross(alpha, arm)), cross(w, v_site));
        [
            mat_t_vec(rot, a_site),
            mat_t_vec(rot, v_site),
            mat_t_vec(rot, w),
            mat_t_vec(rot, MAGNETIC_FIELD),
        ]
    }
}

/// MuJoCo's `mj_forward` up to the constraint solve, for `state`; `rows` is scratch.
fn forward(model: &CarModel, state: &State, rows: &mut constraint::Rows) -> Forward {
    let frames = tree::frames(model, &state.qpos);
    let mass = tree::mass_matrix(&frames);
    let bias = tree::bias_forces(&frames, &state.qvel);
    let mut smooth: VecN = std::array::from_fn(|i| -model.damping[i] * state.qvel[i] - bias[i]);
    smooth[DOF_LEFT] += state.torque[0];
    smooth[DOF_RIGHT] += state.torque[1];
    let a0 = Cholesky::factor(&mass).solve(&smooth);
    let contacts = collision::collide(model, &frames);
    constraint::constraint_rows(model, &frames, &contacts, &state.qvel, rows);
    let solution = solver::solve(&mass, &a0, rows, &state.warm);
    Forward { frames, mass, smooth, solution }
}

/// `mj_integratePos`: positions advance with the updated velocity; quaternions rotate in the
/// body frame and are renormalised.
fn integrate_positions(q: &mut [f64; NQ], v: &VecN) {
    for k in 0..3 {
        q[k] += TIMESTEP * v[k];
    }
    let chassis = quat_integrate([q[3], q[4], q[5], q[6]], [v[3], v[4], v[5]], TIMESTEP);
    q[3..7].copy_from_slice(&chassis);
    q[QPOS_LEFT] += TIMESTEP * v[DOF_LEFT];
    q[QPOS_RIGHT] += TIMESTEP * v[DOF_RIGHT];
    let b = QPOS_BALL;
    let ball = quat_integrate(
        [q[b], q[b + 1], q[b + 2], q[b + 3]],
        [v[DOF_BALL], v[DOF_BALL + 1], v[DOF_BALL + 2]],
        TIMESTEP,
    );
    q[b..b + 4].copy_from_slice(&ball);
}

impl Default for Car {
    fn default() -> Self {
        Car::new()
    }
}

impl Robot for Car {
    fn kind(&self) -> RobotKind {
        RobotKind::Car
    }

    fn action_dim(&self) -> usize {
        2
    }

    fn intrinsic_dim(&self) -> usize {
        INTRINSIC_DIM
    }

    fn control_period(&self) -> f64 {
        TIMESTEP * FRAME_SKIP as f64
    }

    fn reset(&mut self, rng: &mut dyn rand::RngCore, position: [f64; 2]) {
        let heading = random_heading(rng);
        self.place(position, heading);
    }

    fn step(&mut self, action: &[f64]) {
        // ctrlrange clip, then the motor's forcerange (gear 1).
        self.state.torque = [action[0], action[1]]
            .map(|a| a.clamp(-1.0, 1.0).clamp(-WHEEL_TORQUE_LIMIT, WHEEL_TORQUE_LIMIT));
        for _ in 0..FRAME_SKIP {
            self.substep();
        }
    }

    fn position(&self) -> [f64; 2] {
        [self.state.qpos[0], self.state.qpos[1]]
    }

    fn heading(&self) -> f64 {
        let q = &self.state.qpos;
        let q = quat_normalize([q[3], q[4], q[5], q[6]]);
        let m = quat_to_mat(q);
        m[1][0].atan2(m[0][0])
    }

    /// Accelerometer (3), ball angular velocity (3, `ballangvel_rear`), ball orientation as a
    /// row-major 3×3 rotation matrix (9, from `ballquat_rear`), gyro (3), magnetometer (3),
    /// velocimeter (3): Safety Gym's sorted keys, MuJoCo's units and frames.
    fn intrinsic_obs(&self, out: &mut [f64]) {
        let [acc, vel, gyro, mag] = self.site_sensors();
        let (q, b) = (&self.state.qpos, QPOS_BALL);
        let ball = quat_to_mat(quat_normalize([q[b], q[b + 1], q[b + 2], q[b + 3]]));
        let out = &mut out[..INTRINSIC_DIM];
        out[0..3].copy_from_slice(&acc);
        out[3..6].copy_from_slice(&self.state.qvel[DOF_BALL..DOF_BALL + 3]);
        for (r, row) in ball.iter().enumerate() {
            out[6 + 3 * r..9 + 3 * r].copy_from_slice(row);
        }
        out[15..18].copy_from_slice(&gyro);
        out[18..21].copy_from_slice(&mag);
        out[21..24].copy_from_slice(&vel);
    }

    fn rest_intrinsic_obs(&self, out: &mut [f64]) {
        out[..INTRINSIC_DIM].fill(0.0);
        out[2] = model::GRAVITY;
    }

    fn boxed_clone(&self) -> Box<dyn Robot> {
        Box::new(self.clone())
    }

    fn planar_velocity(&self, intrinsic: &[f64]) -> Option<[f64; 2]> {
        let [.., mx, my, _, vx, vy, _] = *intrinsic else { return None };
        let field_y = model::MAGNETIC_FIELD[1];
        (intrinsic.len() == INTRINSIC_DIM)
            .then(|| super::compass_velocity([vx, vy], [mx, my], field_y))?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn settles_at_rest_reading_gravity() {
        let mut car = Car::new();
        for _ in 0..100 {
            car.step(&[0.0, 0.0]);
        }
        let mut obs = [0.0; INTRINSIC_DIM];
        car.intrinsic_obs(&mut obs);
        let mut rest = [0.0; INTRINSIC_DIM];
        car.rest_intrinsic_obs(&mut rest);
        // Accelerometer ≈ (0, 0, 9.81) once the soft contacts have settled (the chassis rests
        // pitched by 4e-4 rad: wheels and ball sink by different amounts); velocities ≈ 0.
        assert!((obs[2] - GRAVITY_Z).abs() < 1e-3, "{obs:?}");
        assert!(obs[0].abs() < 1e-2 && obs[1].abs() < 1e-2, "{obs:?}");
        for i in (3..6).chain(15..18).chain(21..24) {
            assert!(obs[i].abs() < 1e-3, "entry {i}: {}", obs[i]);
        }
        assert_eq!(rest[2], GRAVITY_Z);
        // The ball has barely turned while settling: its orientation is nearly the identity.
        for (k, x) in obs[6..15].iter().enumerate() {
            let want = if k % 4 == 0 { 1.0 } else { 0.0 };
            assert!((x - want).abs() < 1e-2, "ball matrix {k}: {x}");
        }
        assert!(car.position()[0].abs() < 1e-4 && car.position()[1].abs() < 1e-4);
    }

    #[test]
    fn reset_places_and_orients_the_car() {
        let mut car = Car::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        car.reset(&mut rng, [1.5, -2.0]);
        assert_eq!(car.position(), [1.5, -2.0]);
        let psi = car.heading();
        let mut obs = [0.0; INTRINSIC_DIM];
        car.intrinsic_obs(&mut obs);
        // The magnetometer reads the world field (0, −0.5, 0) in the chassis frame.
        assert!(
            (obs[18] + 0.5 * psi.sin()).abs() < 1e-12 && (obs[19] + 0.5 * psi.cos()).abs() < 1e-12
        );
    }

    #[test]
    fn equal_wheel_torques_drive_along_minus_body_y() {
        let mut car = Car::new();
        for _ in 0..50 {
            car.step(&[1.0, 1.0]);
        }
        let p = car.position();
        // Positive wheel rotation about +x rolls the car towards −y, the front bumper's side,
        // at about 0.75 m/s; MuJoCo's car drifts slowly in yaw (world-aligned friction pyramids).
        assert!(p[1] < -1.0 && p[0].abs() < 0.1, "{p:?}");
        assert!(car.heading().abs() < 0.1, "{}", car.heading());
    }

    #[test]
    fn clones_evolve_identically() {
        let mut a = make_driven();
        let mut b = a.boxed_clone();
        for k in 0..20 {
            let u = [(k as f64 * 0.7).sin(), (k as f64 * 0.3).cos()];
            a.step(&u);
            b.step(&u);
        }
        assert_eq!(a.position(), b.position());
    }

    fn make_driven() -> Car {
        let mut car = Car::new();
        car.step(&[0.5, -0.2]);
        car
    }

    const GRAVITY_Z: f64 = model::GRAVITY;
}
