//! The model a monitor runs: two quantized networks, the input scaling, the
//! radius table and the robot geometry.

use crate::error::ModelError;
use crate::form::LyapunovForm;
use crate::geometry::Geometry;
use crate::qmlp::{GOAL_DIMS, QMlp};
use crate::scaling::ObservationScaling;
use crate::table::RadiusTable;

/// Largest action dimension: the 12 actuators of an articulated quadruped.
pub const MAX_ACTION_DIM: usize = 12;

/// Everything the monitor needs, borrowed so that generated code can place it
/// in a `static` and a bundle can be read in place.
///
/// Build it with [`Model::new`] (a `const fn`, unchecked) and validate it with
/// [`Model::validate`]; [`crate::Monitor::new`] validates it too.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Model<'a> {
    /// The network of the Lyapunov function V: one linear output, formed
    /// into V by [`Model::lyapunov_form`].
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub lyapunov: QMlp<'a>,
    /// The policy: one linear output per action, squashed by `tanh`.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub policy: QMlp<'a>,
    /// Scaling of the observation that both networks take.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub scaling: ObservationScaling<'a>,
    /// The C_RoA → radius table.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub table: RadiusTable<'a>,
    /// The robot's geometry.
    pub geometry: Geometry,
    /// A bound on `|V_q − V|` over the state box, added before every lookup.
    pub v_error_bound: f32,
    /// How V is formed from the network's output.
    pub lyapunov_form: LyapunovForm,
}

impl<'a> Model<'a> {
    /// A model from its parts, with V the network's output
    /// ([`LyapunovForm::Network`]); nothing is checked until
    /// [`Model::validate`].
    pub const fn new(
        lyapunov: QMlp<'a>,
        policy: QMlp<'a>,
        scaling: ObservationScaling<'a>,
        table: RadiusTable<'a>,
        geometry: Geometry,
        v_error_bound: f32,
    ) -> Self {
        let lyapunov_form = LyapunovForm::Network;
        Self { lyapunov, policy, scaling, table, geometry, v_error_bound, lyapunov_form }
    }

    /// The model with V formed by `form`.
    pub const fn with_lyapunov_form(mut self, form: LyapunovForm) -> Self {
        self.lyapunov_form = form;
        self
    }

    /// Observation dimensions after the goal vector.
    pub fn intrinsic_dims(&self) -> usize {
        self.scaling.dims().saturating_sub(GOAL_DIMS)
    }

    /// Action dimensions.
    pub fn action_dims(&self) -> usize {
        self.policy.outputs()
    }

    /// Checks every part and their agreement.
    ///
    /// # Errors
    /// The first [`ModelError`] found.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.scaling.validate()?;
        self.table.validate()?;
        self.geometry.validate()?;
        self.lyapunov.validate()?;
        self.policy.validate()?;
        let dims = self.scaling.dims();
        if self.lyapunov.inputs() != dims || self.policy.inputs() != dims {
            return Err(ModelError::InputWidth);
        }
        if self.lyapunov.outputs() != 1 {
            return Err(ModelError::LyapunovOutputWidth);
        }
        if !(1..=MAX_ACTION_DIM).contains(&self.action_dims()) {
            return Err(ModelError::ActionWidth);
        }
        if !(self.v_error_bound.is_finite() && self.v_error_bound >= 0.0) {
            return Err(ModelError::BadScale);
        }
        self.lyapunov_form.validate()
    }
}
