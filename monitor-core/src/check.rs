//! Runtime checks of the certificate, and the alarms they raise.
//!
//! A certified sink promises two things while the policy steers to it: V,
//! taken with that sink, does not rise, and the robot stays inside the circle
//! that was tested against the hazards. A fault in the loop (stale or noisy
//! sensors, a late or weak actuator, a wrong model) can break either promise
//! without any input being invalid. [`crate::Monitor::step`] therefore checks,
//! before its line search, the certificate that the previous step's action
//! relied on:
//!
//! - **Lyapunov rise** ([`Alarms::LYAPUNOV_RISE`]): with the sink of the
//!   previous step, `V(sink − position, intrinsic)` now exceeds the reference
//!   value by more than the tolerance `v_rise_bounds · b`, where `b` is the
//!   model's V error bound ([`crate::Model::v_error_bound`]). The reference
//!   is the previous step's value while V falls, as it should; otherwise it
//!   is the lowest value since the sink was last certified (a held sink keeps
//!   its certificate; the final waypoint is certified anew each time it wins
//!   the search), so that a slow climb of a few hundredths per step, which
//!   no one-step comparison would see, adds up to an alarm. A V that can no
//!   longer be evaluated (the goal vector to the sink left its quantization
//!   range) counts as a rise. Each int8 value
//!   is within `b` of the `f32` network, so at `v_rise_bounds ≥ 2` an alarm
//!   means the `f32` V rose too. The converse does not hold: a quiet check
//!   lets `V_q` rise by up to the tolerance, past the key that certified the
//!   circle (the table covers `{V_f ≤ C}` of each key `C`), so this check does
//!   not keep the robot inside the circle; the next one does.
//! - **Outside the certified circle** ([`Alarms::OUTSIDE_CIRCLE`]): the robot
//!   is farther from the sink than the circle that the previous step tested
//!   against the hazards, `max(r, d)` with `r` the table radius and `d` the
//!   robot's distance then (see [`crate::geometry`]). The test is
//!   `d_now² > max(r², d²)`, in squared distances, no square root. Outside
//!   that circle the hazard test no longer covers the robot. It is the
//!   geometric guard of the checks: with a learned V, keep it on.
//! - **Frozen position** ([`Alarms::POSITION_FROZEN`]): the position reading
//!   has been bit-identical (both coordinates' `f32` bits) for
//!   `frozen_steps` consecutive steps, each after a step whose action
//!   steered the policy and was not zero. A stuck position sensor, or a driver that re-delivers its
//!   last frame, satisfies both checks above: V and the distance are computed
//!   from a robot that seems not to move, so they stay where they were, while
//!   the real robot drives on. A robot that the policy drives moves, and a
//!   real sensor's noise alone changes the low bits of its reading; a
//!   bit-identical reading under a driving action is therefore a fault of the
//!   sensing, not of the robot. A board whose sensor quantizes its reading
//!   coarsely (a robot at rest, or creeping below one quantum per period,
//!   repeats it) sets `frozen_steps` above the longest such run, or 0 (off).
//!
//! # Fallback
//! A step that raises an alarm returns [`crate::Status::Hold`] with the
//! **zero action**; the sink and its certificate are kept, and no candidate is
//! searched. The reference is kept too, so the fallback lasts until V is back
//! within the tolerance of it and the robot back inside the circle, and the
//! frozen-position alarm until the reading changes; a robot that does not
//! come back, or a sensor that stays frozen, keeps the robot stopped, which
//! is the safe end; a new path ([`crate::Monitor::set_path`]) is the other
//! way out.
//!
//! The zero action is the one action every robot model has that does not
//! drive: the sweeping robot stops at once (it integrates its action); the
//! point and the car coast, and their joint damping slows them (the point's
//! time constant is `m/d ≈ 0.52 s`, about 0.26 m of coasting from 0.5 m/s).
//! A brake (thrust against the velocity) would stop the point sooner, but
//! the monitor knows neither which observation is the velocity nor which
//! actuator pushes, and the faults that trip the checks include a frozen
//! velocity reading, so it does not guess.
//!
//! # When the checks are armed
//! A step whose action steers the policy to its sink ([`crate::Status::Tracking`],
//! or a hold that steers to its held sink) records the reference for the
//! next one. A step with the zero action for another reason (a hold whose
//! circle no longer clears, arrival) disarms the checks, since the zero action
//! claims no decrease; so does a new path. A faulted step changes no state,
//! the reference included: the step after it compares across the faulted
//! periods.
//!
//! # Rounding
//! The tolerance `v_rise_bounds · b` is one `f32` product, rounded to nearest
//! (an infinite `v_rise_bounds` gives an infinite tolerance, also for
//! `b = 0`); the rise is one `f32` difference; the squared distances follow
//! [`crate::geometry::dist2`]. Every comparison is strict: an alarm needs a
//! rise above the tolerance, or a distance beyond the circle.

use core::ops::BitOr;

use crate::error::ModelError;
use crate::geometry::Point;

/// The checks that fired in one step, as a set of flags.
///
/// The empty set means no check fired (also when none was armed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Alarms(u8);

impl Alarms {
    /// No alarm.
    pub const NONE: Self = Self(0);
    /// V, with the previous step's sink, rose by more than the tolerance.
    pub const LYAPUNOV_RISE: Self = Self(1);
    /// The robot left the circle that the previous step tested against the hazards.
    pub const OUTSIDE_CIRCLE: Self = Self(2);
    /// The position reading stayed bit-identical while the policy drove.
    pub const POSITION_FROZEN: Self = Self(4);
    /// Every defined flag.
    pub const ALL: Self = Self(7);

    /// The flags as bits: bit 0 [`Self::LYAPUNOV_RISE`], bit 1
    /// [`Self::OUTSIDE_CIRCLE`], bit 2 [`Self::POSITION_FROZEN`].
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// The set of the defined flags among `bits`; undefined bits are dropped.
    pub const fn from_bits_truncate(bits: u8) -> Self {
        Self(bits & Self::ALL.0)
    }

    /// Whether no flag is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether every flag of `other` is set in `self`.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// The flags of both.
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
}

impl BitOr for Alarms {
    type Output = Self;

    fn bitor(self, other: Self) -> Self {
        self.union(other)
    }
}

/// Which runtime checks run, and the Lyapunov tolerance.
///
/// # Examples
/// ```
/// use monitor_core::Checks;
/// assert!(Checks::DEFAULT.validate().is_ok());
/// assert!(Checks { v_rise_bounds: f32::NAN, ..Checks::DEFAULT }.validate().is_err());
/// // All checks off: the monitor decides as one without them.
/// assert!(Checks::OFF.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Checks {
    /// Tolerance of the Lyapunov check in multiples of the V error bound `b`:
    /// an alarm needs `V_now − V_ref > v_rise_bounds · b`. At least 2 for
    /// the alarm to mean that the `f32` V rose (each int8 value is within `b`
    /// of it); `+∞` turns the check off. Not NaN, not negative.
    pub v_rise_bounds: f32,
    /// Whether the certified-circle check runs.
    pub circle: bool,
    /// Consecutive steered steps with a bit-identical position reading that
    /// raise the frozen-position alarm; 0 turns the check off. It assumes a
    /// fresh reading every step: a loop that runs faster than its position
    /// source sets it above the ratio of the two rates.
    pub frozen_steps: u16,
}

impl Checks {
    /// All three checks on, the Lyapunov tolerance at `2 b`: the smallest at which
    /// an alarm means that the `f32` V rose. On the fault-free runs of the
    /// shipped sweeping model it never fires; the shipped point model's V
    /// falls on 98.9 % of transitions, and it fires in a few episodes in 100
    /// per level, each of which misses with the checks off too
    /// (`results/faults.md`). Noisy sensors need more, by the V change their
    /// noise causes.
    /// The frozen-position check fires on the 5th repeated reading.
    pub const DEFAULT: Self =
        Self { v_rise_bounds: 2.0, circle: true, frozen_steps: FROZEN_STEPS_DEFAULT };

    /// All three checks off.
    pub const OFF: Self = Self { v_rise_bounds: f32::INFINITY, circle: false, frozen_steps: 0 };

    /// Checks the tolerance.
    ///
    /// # Errors
    /// [`ModelError::BadChecks`] for a NaN or negative `v_rise_bounds`.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.v_rise_bounds >= 0.0 { Ok(()) } else { Err(ModelError::BadChecks) }
    }

    /// The Lyapunov tolerance for a model whose V error bound is `error_bound`:
    /// `v_rise_bounds · error_bound` rounded to nearest, `+∞` when
    /// `v_rise_bounds` is infinite.
    pub fn v_tolerance(&self, error_bound: f32) -> f32 {
        if self.v_rise_bounds.is_finite() {
            self.v_rise_bounds * error_bound
        } else {
            f32::INFINITY
        }
    }
}

/// The default of [`Checks::frozen_steps`]: 0.1 s at the 50 Hz control
/// rate of the shipped models. With noise-free readings, the clean runs of
/// `results/faults.md` never repeat a reading under a driving action; a stuck
/// sensor is caught within this many periods.
const FROZEN_STEPS_DEFAULT: u16 = 5;

/// The frozen-position check's state: the last reading, how many steps in a
/// row repeated it after a step whose action drove the robot, and whether
/// the alarm is latched (it lasts, under the zero action of the fallback,
/// until the reading changes).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrozenPosition {
    last: Option<(u32, u32)>,
    run: u16,
    latched: bool,
    drove: bool,
}

impl FrozenPosition {
    /// The state after this step's reading, and whether the alarm stands,
    /// `after` being [`Checks::frozen_steps`]. Nothing is stored: a step that
    /// faults keeps the old state, one that ends stores the new one with
    /// [`Self::drove`].
    pub(crate) fn observe(&self, position: &Point, after: u16) -> (Self, bool) {
        let bits = (position.x.to_bits(), position.y.to_bits());
        let mut next = *self;
        if self.last != Some(bits) {
            next.run = 0;
            next.latched = false;
        } else if self.drove {
            next.run = self.run.saturating_add(1);
        } else if !self.latched {
            // A robot at rest repeats its reading legitimately.
            next.run = 0;
        }
        next.last = Some(bits);
        next.latched |= after > 0 && next.run >= after;
        (next, next.latched && after > 0)
    }

    /// This state, with whether the step's action drove the robot: it steered
    /// the policy and is not zero.
    pub(crate) fn drove(self, drove: bool) -> Self {
        Self { drove, ..self }
    }

    /// Forgets the reading, as for a new path.
    pub(crate) fn reset(&mut self) {
        *self = Self::default();
    }
}

impl Default for Checks {
    fn default() -> Self {
        Self::DEFAULT
    }
}
