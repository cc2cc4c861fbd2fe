//! Proximal policy optimisation with the clipped surrogate (Schulman et al. 2017), the
//! on-policy baseline of the training-curve figure.
//!
//! The policy is a diagonal Gaussian: its mean is the same policy MLP that TD3 trains (tanh
//! outputs, so the exported deterministic policy has the same shape and file), its log-std a
//! learned vector that does not depend on the state. A separate value MLP gives GAE(λ)
//! advantages, normalised over each rollout. Each rollout is used for several epochs of
//! minibatch Adam steps and then dropped.

mod agent;
mod config;
mod gaussian;
mod rollout;
mod trainer;

pub use agent::{PpoAgent, PpoStats};
pub use config::PpoConfig;
pub use gaussian::{
    PolicyBatch, PolicyLoss, add_log_prob_grad, clipped_surrogate, entropy, log_prob, policy_loss,
};
pub use rollout::{GaeInputs, Rollout, gae};
pub use trainer::PpoTrainer;
