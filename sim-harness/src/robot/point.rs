//! Safety Gym's point robot: a closed-form 3-dof model of `point.xml` that reproduces MuJoCo
//! 2.3.3 to rounding.
//!
//! The model has slide joints along world x and y and a hinge about z, all at the body origin
//! (the centre of the sphere). The body's centre of mass sits `c` ahead of the origin along the
//! body x axis (the `pointarrow` box), so in the joint coordinates `q = (x, y, θ)` the mass
//! matrix is
//!
//! ```text
//!     ⎡ m       0       −m·c·sin θ ⎤
//! M = ⎢ 0       m        m·c·cos θ ⎥ ,   bias = −m·θ̇²·c·(cos θ, sin θ, 0)
//!     ⎣ −m·c·sin θ   m·c·cos θ   I₀ ⎦
//! ```
//!
//! with `I₀` the inertia about the hinge axis. Its Schur complement `I₀ − m·c²` does not depend
//! on θ, so every solve is closed form. MuJoCo's default Euler integrator treats joint damping
//! implicitly: it solves `(M + h·D)·a = f` and then steps `v += h·a`, `q += h·v`.
//!
//! The floor contact carries no force: the sphere touches the plane at distance 0 exactly, which
//! MuJoCo excludes, and no dof moves the body vertically. Verified against the fixtures
//! (docs/FIDELITY.md).

use super::{Robot, RobotKind, random_heading, wrap_angle};

/// Mass properties and actuator constants read from `point.xml`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params {
    /// Body mass: sphere r = 0.1 plus the 0.1 m `pointarrow` cube, density 1.
    mass: f64,
    /// Centre of mass ahead of the origin along body x.
    com_offset: f64,
    /// Inertia about the hinge axis through the body origin.
    inertia_z: f64,
    /// Damping of the two slide joints.
    damping_xy: f64,
    /// Damping of the hinge.
    damping_yaw: f64,
}

/// `<option timestep="0.002"/>`.
const TIMESTEP: f64 = 0.002;
/// Safety Gym holds each control for 10 physics steps.
const FRAME_SKIP: usize = 10;
/// Gear of both actuators (`gear="0.3"`).
const GEAR: f64 = 0.3;
/// Actuator force limit (`forcerange="-.05 .05"`).
const FORCE_LIMIT: f64 = 0.05;
/// Velocity-servo gain (MuJoCo's default `kv = 1`).
const KV: f64 = 1.0;
/// MuJoCo's default gravity, m/s² (the accelerometer reads it at rest).
const GRAVITY: f64 = 9.81;
/// MuJoCo's default magnetic field along world −y, tesla-like units.
const MAGNETIC_Y: f64 = -0.5;

const fn params() -> Params {
    let sphere = 4.0 / 3.0 * std::f64::consts::PI * 0.1 * 0.1 * 0.1;
    let cube = 0.1 * 0.1 * 0.1;
    let mass = sphere + cube;
    Params {
        mass,
        com_offset: cube * 0.1 / mass,
        // sphere 2/5·m·r², cube m·(a² + b²)/3 about its centre (half sizes) plus m·0.1².
        inertia_z: 0.4 * sphere * 0.01 + cube * (0.0025 + 0.0025) / 3.0 + cube * 0.01,
        damping_xy: 0.01,
        damping_yaw: 0.005,
    }
}

const P: Params = params();

/// Pivots of `M + h·D`: `1/(m + h·d_xy)` for the slides and `1/(I₀ + h·d_z − m²c²/(m + h·d_xy))`
/// for the yaw Schur complement, which is the same for every heading.
#[derive(Debug, Clone, Copy, PartialEq)]
struct System {
    inv_linear: f64,
    inv_schur: f64,
}

const fn system(h: f64) -> System {
    let linear = P.mass + h * P.damping_xy;
    let coupling = P.mass * P.com_offset;
    System {
        inv_linear: 1.0 / linear,
        inv_schur: 1.0 / (P.inertia_z + h * P.damping_yaw - coupling * coupling / linear),
    }
}

/// MuJoCo's Euler update: joint damping implicit over one timestep.
const EULER: System = system(TIMESTEP);
/// MuJoCo's forward dynamics (`qacc` of `mj_forward`, which the accelerometer reads).
const FORWARD: System = system(0.0);

/// Safety Gym's point robot.
///
/// State `q = (x, y, θ)`, `v = (ẋ, ẏ, θ̇)`, plus the held control (the accelerometer depends on
/// the force being applied).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    q: [f64; 3],
    v: [f64; 3],
    ctrl: [f64; 2],
}

impl Point {
    /// The point at rest at the origin, heading 0 (MuJoCo's default state).
    pub fn new() -> Point {
        Point { q: [0.0; 3], v: [0.0; 3], ctrl: [0.0; 2] }
    }

    /// Generalised positions `(x, y, θ)` (MuJoCo's `qpos`).
    pub fn qpos(&self) -> [f64; 3] {
        self.q
    }

    /// Generalised velocities (MuJoCo's `qvel`).
    pub fn qvel(&self) -> [f64; 3] {
        self.v
    }

    /// Sets the full state; the held control becomes zero.
    pub fn set_state(&mut self, qpos: [f64; 3], qvel: [f64; 3]) {
        self.q = qpos;
        self.v = qvel;
        self.ctrl = [0.0; 2];
    }

    /// Joint accelerations for the current state and control, solving `(M + h·D)·a = f` with the
    /// precomputed pivots of `sys` (see [`System`]).
    fn accelerations(&self, sys: &System, cos: f64, sin: f64) -> [f64; 3] {
        let [vx, vy, w] = self.v;
        let push = GEAR * self.ctrl[0].clamp(-FORCE_LIMIT, FORCE_LIMIT);
        // Velocity servo on the hinge: force = kv·(ctrl − gear·θ̇), clamped, times the gear.
        let servo = (KV * (self.ctrl[1] - GEAR * w)).clamp(-FORCE_LIMIT, FORCE_LIMIT);
        let (cx, cy) = (P.com_offset * cos, P.com_offset * sin);
        let centripetal = P.mass * w * w;
        let f = [
            push * cos - P.damping_xy * vx + centripetal * cx,
            push * sin - P.damping_xy * vy + centripetal * cy,
            GEAR * servo - P.damping_yaw * w,
        ];
        // Eliminate x and y (rows 1-2 are diagonal), solve the yaw row, back-substitute.
        let (p, r) = (-P.mass * cy, P.mass * cx);
        let yaw = (f[2] - (p * f[0] + r * f[1]) * sys.inv_linear) * sys.inv_schur;
        [(f[0] - p * yaw) * sys.inv_linear, (f[1] - r * yaw) * sys.inv_linear, yaw]
    }

    /// One MuJoCo physics step (semi-implicit Euler with implicit joint damping).
    ///
    /// `heading` holds `(cos θ, sin θ)` on entry and is advanced to the new θ on exit: rotating
    /// it by the step's small angle is exact to rounding and saves a `sin_cos` per step.
    fn substep(&mut self, heading: &mut (f64, f64)) {
        let (cos, sin) = *heading;
        let acc = self.accelerations(&EULER, cos, sin);
        for ((q, v), a) in self.q.iter_mut().zip(&mut self.v).zip(acc) {
            *v += TIMESTEP * a;
            *q += TIMESTEP * *v;
        }
        let (sd, cd) = small_sin_cos(TIMESTEP * self.v[2]);
        *heading = (cos * cd - sin * sd, sin * cd + cos * sd);
    }
}

/// `(sin x, cos x)` for a per-step rotation `|x| ≤ 0.1` (a point spinning at 50 rad/s), by
/// Taylor series to x⁹ and x⁸ in Horner form: the first omitted terms, `x¹¹/11!` and `x¹⁰/10!`,
/// stay below 3e-17 (a quarter ulp of `cos x ≈ 1`). Larger angles, which the dynamics never
/// reach, use `sin_cos`.
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > 0.1 {
        return x.sin_cos();
    }
    const S: [f64; 4] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
    const C: [f64; 4] = [-1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0];
    let x2 = x * x;
    let sin = x + x * x2 * (S[0] + x2 * (S[1] + x2 * (S[2] + x2 * S[3])));
    let cos = 1.0 + x2 * (C[0] + x2 * (C[1] + x2 * (C[2] + x2 * C[3])));
    (sin, cos)
}

impl Default for Point {
    fn default() -> Self {
        Point::new()
    }
}

impl Robot for Point {
    fn kind(&self) -> RobotKind {
        RobotKind::Point
    }

    fn action_dim(&self) -> usize {
        2
    }

    fn intrinsic_dim(&self) -> usize {
        12
    }

    fn control_period(&self) -> f64 {
        TIMESTEP * FRAME_SKIP as f64
    }

    fn reset(&mut self, rng: &mut dyn rand::RngCore, position: [f64; 2]) {
        let yaw = random_heading(rng);
        self.set_state([position[0], position[1], yaw], [0.0; 3]);
    }

    fn step(&mut self, action: &[f64]) {
        self.ctrl = [action[0].clamp(-1.0, 1.0), action[1].clamp(-1.0, 1.0)];
        // Exact trigonometry once per control step bounds the drift of the incremental
        // rotation to FRAME_SKIP roundings.
        let (sin, cos) = self.q[2].sin_cos();
        let mut heading = (cos, sin);
        for _ in 0..FRAME_SKIP {
            self.substep(&mut heading);
        }
    }

    fn position(&self) -> [f64; 2] {
        [self.q[0], self.q[1]]
    }

    fn heading(&self) -> f64 {
        wrap_angle(self.q[2])
    }

    /// Accelerometer, gyro, magnetometer, velocimeter (3 each), in the body frame, as MuJoCo
    /// computes them after `mj_forward`: the accelerometer reads the forward-dynamics acceleration
    /// of the body origin plus gravity.
    fn intrinsic_obs(&self, out: &mut [f64]) {
        let (sin, cos) = self.q[2].sin_cos();
        let acc = self.accelerations(&FORWARD, cos, sin);
        let local = |x: f64, y: f64| (cos * x + sin * y, -sin * x + cos * y);
        let (ax, ay) = local(acc[0], acc[1]);
        let (vx, vy) = local(self.v[0], self.v[1]);
        let (mx, my) = local(0.0, MAGNETIC_Y);
        out[..12]
            .copy_from_slice(&[ax, ay, GRAVITY, 0.0, 0.0, self.v[2], mx, my, 0.0, vx, vy, 0.0]);
    }

    fn rest_intrinsic_obs(&self, out: &mut [f64]) {
        out[..12].fill(0.0);
        out[2] = GRAVITY;
    }

    fn boxed_clone(&self) -> Box<dyn Robot> {
        Box::new(self.clone())
    }

    fn planar_velocity(&self, intrinsic: &[f64]) -> Option<[f64; 2]> {
        let [.., mx, my, _, vx, vy, _] = *intrinsic else { return None };
        (intrinsic.len() == 12).then(|| super::compass_velocity([vx, vy], [mx, my], MAGNETIC_Y))?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rest_is_an_equilibrium_reading_gravity() {
        let mut p = Point::new();
        for _ in 0..10 {
            p.step(&[0.0, 0.0]);
        }
        assert_eq!(p.qpos(), [0.0; 3]);
        let mut obs = [0.0; 12];
        p.intrinsic_obs(&mut obs);
        // Fixture row 0: accelerometer (0, 0, 9.81), magnetometer (0, −0.5, 0) at heading 0.
        assert_eq!(obs, [0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0]);
        let mut rest = [1.0; 12];
        p.rest_intrinsic_obs(&mut rest);
        assert_eq!(rest, [0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn a_pure_push_drives_along_the_heading() {
        let mut p = Point::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        p.reset(&mut rng, [0.5, -0.5]);
        let psi = p.heading();
        for _ in 0..50 {
            p.step(&[1.0, 0.0]);
        }
        let [x, y] = p.position();
        let (dx, dy) = (x - 0.5, y + 0.5);
        // The push acts through the centre of mass, so the point runs straight ahead. The yaw
        // servo is unstable at this timestep: rounding noise grows into a ±0.48 rad/s chatter
        // that flips every physics step (MuJoCo shows the same, e.g. the constant −0.4762 yaw
        // rate of the small-controls fixture) and wobbles the heading by ~2 mrad.
        assert!(wrap_angle(p.heading() - psi).abs() < 5e-3);
        assert!(dx.hypot(dy) > 0.5);
        assert!(wrap_angle(dy.atan2(dx) - psi).abs() < 5e-3);
        let mut obs = [0.0; 12];
        p.intrinsic_obs(&mut obs);
        // Body-frame velocity: forward, plus the chatter swinging the origin about the centre of
        // mass sideways (ω·c ≈ 0.48 · 0.019 m/s).
        assert!(obs[9] > 0.5 && obs[10].abs() < 0.02, "{obs:?}");
    }

    #[test]
    fn small_angle_trigonometry_is_exact_to_rounding() {
        for i in -100..=100 {
            let x = i as f64 * 1e-3;
            let (s, c) = small_sin_cos(x);
            assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs().max(f64::MIN_POSITIVE));
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON);
        }
    }
}
