//! How the Lyapunov value is formed from V's network output.
//!
//! A network alone cannot make `V ≥ 0` or a steep rise away from the goal
//! structural: its linear output, quantized, can dip below zero in corners
//! of the state box that no trajectory visited, and every such dip widens the
//! projection of a level set, hence every radius. The cone form puts both
//! outside the network:
//!
//! ```text
//! V(s) = |n(s)| + k·‖g‖        (n: the network, g: the goal vector, k: the slope)
//! ```
//!
//! so `V ≥ k·‖g‖` holds on every state, and `{V ≤ C}` lies within
//! `‖g‖ ≤ C / k` whatever the network does. `‖g‖` is [`libm::sqrtf`]
//! (correctly rounded) of the squared goal distance `gx·gx + gy·gy` in
//! `f32` ([`crate::geometry::dist2`], which the search already holds), the
//! same operations in the same order on host and target, so both agree bit
//! for bit; the certification forms its float V the same way on the unrounded
//! goal vector, so the cone term is identical in both, and
//! `| |n_q| − |n| | ≤ |n_q − n|` keeps the network's quantization error bound
//! valid for V.

use crate::error::ModelError;

/// The form of V.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LyapunovForm {
    /// `V(s) = n(s)`: the network's output as it is.
    #[default]
    Network,
    /// `V(s) = |n(s)| + slope·‖g‖` (module docs).
    Cone {
        /// `k`, V per metre of goal distance.
        slope: f32,
    },
}

impl LyapunovForm {
    /// V from the network output `net` and the squared goal distance `goal2`.
    /// Rounding: `|net|`, `sqrtf(goal2)`, the product and the sum each round
    /// to nearest `f32`, in that order.
    pub fn value(self, net: f32, goal2: f32) -> f32 {
        match self {
            Self::Network => net,
            Self::Cone { slope } => libm::fabsf(net) + slope * libm::sqrtf(goal2),
        }
    }

    /// Checks the slope.
    ///
    /// # Errors
    /// [`ModelError::BadScale`] for a slope that is not finite and positive.
    pub fn validate(self) -> Result<(), ModelError> {
        match self {
            Self::Network => Ok(()),
            Self::Cone { slope } if slope.is_finite() && slope > 0.0 => Ok(()),
            Self::Cone { .. } => Err(ModelError::BadScale),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cone_bounds_v_below_by_the_goal_distance() {
        let cone = LyapunovForm::Cone { slope: 6.0 };
        assert_eq!(cone.value(-0.25, 0.0), 0.25);
        assert_eq!(cone.value(0.5, 0.25), 3.5);
        for net in [-3.0f32, -0.1, 0.0, 0.7] {
            assert!(cone.value(net, 0.04) >= 6.0 * 0.2);
        }
        assert_eq!(LyapunovForm::Network.value(-0.25, 1.0), -0.25);
    }

    #[test]
    fn a_slope_must_be_finite_and_positive() {
        assert!(LyapunovForm::Network.validate().is_ok());
        assert!(LyapunovForm::Cone { slope: 6.0 }.validate().is_ok());
        for slope in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(LyapunovForm::Cone { slope }.validate(), Err(ModelError::BadScale));
        }
    }
}
