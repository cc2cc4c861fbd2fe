//! The E2E and H-E2E baselines in the closed loop: a controller trained among hazards
//! ([`crate::config::HazardTask`]) driven by `sim_harness::baseline` in the evaluation's maps.

use sim_harness::baseline::{self, Policy};
use sim_harness::robot::make_robot;

use crate::artifact::Artifact;
use crate::error::{Result, TrainError};
use crate::nn::{Matrix, Mlp};

/// A saved float policy as a [`Policy`]: raw observation in, tanh action out.
#[derive(Debug, Clone)]
pub struct MlpPolicy(Mlp);

impl MlpPolicy {
    /// The policy of `model`, if it observes the hazards as the baselines do.
    ///
    /// # Errors
    /// [`TrainError::Invalid`] for a policy of another input width (one trained without the
    /// hazard task).
    pub fn of(model: &Artifact) -> Result<MlpPolicy> {
        let want = baseline::obs_dim(make_robot(model.provenance.robot).as_ref());
        if model.policy.inputs() != want {
            return Err(TrainError::Invalid {
                name: "model",
                value: format!(
                    "a policy of {} inputs, not the {want} of the robot and its {} nearest hazards",
                    model.policy.inputs(),
                    baseline::NEAREST_HAZARDS
                ),
                why: "the baselines observe the hazards: train the controller with [hazards]",
            });
        }
        Ok(MlpPolicy(model.policy.clone()))
    }
}

impl Policy for MlpPolicy {
    fn act(&self, obs: &[f64]) -> Vec<f64> {
        let x = Matrix::from_rows(1, obs.len(), obs.iter().map(|&v| v as f32).collect());
        self.0.forward(&x).row(0).iter().map(|&a| f64::from(a)).collect()
    }
}
