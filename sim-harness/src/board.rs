//! The hardware layer: what a robot controller board does once per control
//! period, with the imperfections of real sensors and actuators.
//!
//! Each period the board samples the sensors (with optional noise,
//! quantization and dropped frames), optionally fuses the position reading
//! with the odometry ([`crate::estimator`]), calls the monitor exactly as
//! firmware would, saturates the action, and holds it on the actuators for
//! one period.
//!
//! Faults to inject, one at a time or together, all seeded by the board's
//! seed: Gaussian noise on the position and on the other sensors, dropped
//! frames (read as the previous frame, or as NaN), a stuck sensor (the
//! intrinsic observation, or the position, frozen from one period on), a
//! control delay of whole periods, actuator saturation and a constant
//! position offset. Only the noise and the dropped frames draw random numbers,
//! so turning the other faults on does not change which frames drop.

use std::collections::VecDeque;

use monitor_core::{Monitor, Point, StepInput, StepOutput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::estimator::{FilterError, PositionEstimator};
use crate::robot::Robot;

/// The monitor as the simulated board instantiates it: up to 512 waypoints,
/// 49 candidates and layers 256 wide.
pub type BoardMonitor<'m> = Monitor<'m, 512, 49, 256>;

/// How the board's sensors and actuators differ from ideal ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hardware {
    /// Standard deviation of the position reading, in metres.
    pub position_noise: f64,
    /// Standard deviation of every other sensor reading, in its own unit.
    pub sensor_noise: f64,
    /// Quantization step of every reading (0 for none).
    pub resolution: f64,
    /// Probability that a frame is lost (never the first); [`Self::dropout_mode`]
    /// says what the monitor reads instead.
    pub dropout: f64,
    /// What a lost frame reads as.
    #[serde(default)]
    pub dropout_mode: DropoutMode,
    /// Actuator limit as a fraction of the full range `[-1, 1]`.
    pub saturation: f64,
    /// A sensor that freezes from a given period on.
    #[serde(default)]
    pub stuck: Option<Stuck>,
    /// Control delay in periods: the actuators apply the action decided this
    /// many periods earlier (the zero action before the first one).
    #[serde(default)]
    pub delay: usize,
    /// Constant error added to the position reading, metres, world x and y.
    #[serde(default)]
    pub position_offset: [f64; 2],
    /// Gain of the board's position estimate ([`crate::estimator`]), which the
    /// monitor reads in place of the position reading; `None` feeds it raw.
    #[serde(default)]
    pub position_filter: Option<f64>,
}

impl Default for Hardware {
    fn default() -> Self {
        Self {
            position_noise: 0.0,
            sensor_noise: 0.0,
            resolution: 0.0,
            dropout: 0.0,
            dropout_mode: DropoutMode::Stale,
            saturation: 1.0,
            stuck: None,
            delay: 0,
            position_offset: [0.0; 2],
            position_filter: None,
        }
    }
}

/// What the monitor reads when a frame is lost.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DropoutMode {
    /// The previous frame again, bit for bit: a driver that does not notice.
    #[default]
    Stale,
    /// A frame of NaN (position and every other reading): a driver that marks
    /// the loss, which the monitor rejects as a fault with the zero action.
    Nan,
}

/// Which reading a stuck sensor freezes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StuckSensor {
    /// The whole intrinsic observation (every sensor after the goal vector).
    Intrinsic,
    /// The position reading.
    Position,
}

/// A sensor that keeps returning the value it read at period `from`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stuck {
    /// The frozen reading.
    pub sensor: StuckSensor,
    /// First period (from 0) whose reading is kept for the rest of the episode.
    pub from: usize,
}

/// One sensor frame as the monitor reads it.
#[derive(Debug, Clone, PartialEq)]
struct Frame {
    position: Point,
    intrinsic: Vec<f32>,
}

/// A robot, its monitor and the board between them.
pub struct Board<'m> {
    robot: Box<dyn Robot>,
    monitor: BoardMonitor<'m>,
    hazards: Vec<Point>,
    hardware: Hardware,
    rng: ChaCha8Rng,
    frame: Option<Frame>,
    action: Vec<f64>,
    /// Decided actions not yet applied, oldest first (`delay` of them).
    pending: VecDeque<Vec<f64>>,
    /// The frozen reading of a stuck sensor, once it has frozen.
    frozen: Option<Frame>,
    estimator: Option<PositionEstimator>,
    period: usize,
}

impl std::fmt::Debug for Board<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Board")
            .field("robot", &self.robot.kind())
            .field("hardware", &self.hardware)
            .finish()
    }
}

impl<'m> Board<'m> {
    /// A board around `robot` and `monitor`, with hazards in world coordinates
    /// and a seed for the sensor and actuator imperfections.
    ///
    /// # Errors
    /// A position filter whose gain is outside `(0, 1]`.
    pub fn new(
        robot: Box<dyn Robot>,
        monitor: BoardMonitor<'m>,
        hazards: &[[f64; 2]],
        hardware: Hardware,
        seed: u64,
    ) -> Result<Self, FilterError> {
        let action = vec![0.0; robot.action_dim()];
        let pending = std::iter::repeat_n(action.clone(), hardware.delay).collect();
        let estimator = hardware.position_filter.map(PositionEstimator::new).transpose()?;
        Ok(Self {
            robot,
            monitor,
            hazards: hazards.iter().map(|h| Point::new(h[0] as f32, h[1] as f32)).collect(),
            hardware,
            rng: ChaCha8Rng::seed_from_u64(seed),
            frame: None,
            action,
            pending,
            frozen: None,
            estimator,
            period: 0,
        })
    }

    /// The simulated robot.
    pub fn robot(&self) -> &dyn Robot {
        self.robot.as_ref()
    }

    /// The monitor.
    pub fn monitor(&self) -> &BoardMonitor<'m> {
        &self.monitor
    }

    /// The monitor's mutable state, to change its runtime checks say.
    pub fn monitor_mut(&mut self) -> &mut BoardMonitor<'m> {
        &mut self.monitor
    }

    /// One control period: sample, decide, actuate (after the control delay,
    /// saturated), and advance the robot.
    pub fn period(&mut self) -> StepOutput {
        let mut frame = self.sample();
        if let Some(estimator) = &mut self.estimator {
            let z = [f64::from(frame.position.x), f64::from(frame.position.y)];
            let intrinsic: Vec<f64> = frame.intrinsic.iter().map(|&v| f64::from(v)).collect();
            let [x, y] = estimator.update(self.robot.as_ref(), z, &intrinsic, &self.action);
            frame.position = Point::new(x as f32, y as f32);
        }
        let input = StepInput {
            position: frame.position,
            intrinsic: &frame.intrinsic,
            hazards: &self.hazards,
        };
        let out = self.monitor.step(&input);
        let limit = self.hardware.saturation.clamp(0.0, 1.0);
        let mut decided = vec![0.0; self.action.len()];
        for (a, &u) in decided.iter_mut().zip(out.decision.action.as_slice()) {
            *a = f64::from(u).clamp(-limit, limit);
        }
        self.pending.push_back(decided);
        if let Some(applied) = self.pending.pop_front() {
            self.action = applied;
        }
        self.robot.step(&self.action);
        self.period += 1;
        out
    }

    /// The frame the monitor reads this period: a fresh one, or on a dropped
    /// frame (never the first) the previous one or a NaN frame
    /// ([`DropoutMode`]). A fresh frame carries the position offset, and from
    /// the stuck period on the stuck sensor's frozen reading.
    fn sample(&mut self) -> Frame {
        let dropout = self.hardware.dropout;
        if let Some(previous) = &self.frame
            && dropout > 0.0
            && self.rng.random_bool(dropout.min(1.0))
        {
            return match self.hardware.dropout_mode {
                DropoutMode::Stale => previous.clone(),
                DropoutMode::Nan => Frame {
                    position: Point::new(f32::NAN, f32::NAN),
                    intrinsic: vec![f32::NAN; previous.intrinsic.len()],
                },
            };
        }
        let [x, y] = self.robot.position();
        let [dx, dy] = self.hardware.position_offset;
        let position = Point::new(
            self.read(x, self.hardware.position_noise, dx),
            self.read(y, self.hardware.position_noise, dy),
        );
        let mut raw = vec![0.0; self.robot.intrinsic_dim()];
        self.robot.intrinsic_obs(&mut raw);
        let intrinsic =
            raw.iter().map(|&v| self.read(v, self.hardware.sensor_noise, 0.0)).collect();
        let mut frame = Frame { position, intrinsic };
        if let Some(stuck) = self.hardware.stuck
            && self.period >= stuck.from
        {
            let frozen = self.frozen.get_or_insert_with(|| frame.clone());
            match stuck.sensor {
                StuckSensor::Intrinsic => frame.intrinsic.clone_from(&frozen.intrinsic),
                StuckSensor::Position => frame.position = frozen.position,
            }
        }
        self.frame = Some(frame.clone());
        frame
    }

    /// One reading of a true value: a constant offset, noise, then
    /// quantization to the resolution.
    fn read(&mut self, value: f64, sigma: f64, offset: f64) -> f32 {
        let value = if offset == 0.0 { value } else { value + offset };
        let noisy = match Normal::new(0.0, sigma) {
            Ok(normal) if sigma > 0.0 => value + normal.sample(&mut self.rng),
            _ => value,
        };
        let r = self.hardware.resolution;
        let quantized = if r > 0.0 { (noisy / r).round() * r } else { noisy };
        quantized as f32
    }
}
