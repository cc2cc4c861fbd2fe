//! Owned, heap-backed model arrays behind monitor-core's borrowed model types,
//! and the versioned bundle file that carries them.
//!
//! monitor-core never allocates, so its [`monitor_core::Model`] borrows every
//! array. Host code (the trainer, the simulator, codegen) builds and keeps the
//! arrays here and hands out a [`monitor_core::Model`] view of them.
//!
//! An [`OwnedBundle`] is one trained model in one file: the robot, the
//! observation layout, the network shapes, the training provenance and a
//! CRC-32, in the format of [`monitor_core::bundle`] (`docs/BUNDLE.md`).
//!
//! # Examples
//! ```
//! use model_bundle::{LayerArrays, ModelArrays, NetArrays, OwnedBundle, OwnedProvenance};
//! use monitor_core::{Geometry, RobotId};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // V(g) = |g.x| + |g.y| and a = g, on a goal vector quantized in 1 cm steps.
//! let hidden = LayerArrays::new((2, 4), &[1, 0, -1, 0, 0, 1, 0, -1], &[0; 4], &[1.0], 1.0, Some(1.0))?;
//! let sum = LayerArrays::new((4, 1), &[1; 4], &[0], &[0.01], 1.0, None)?;
//! let policy = LayerArrays::new((2, 2), &[1, 0, 0, 1], &[0; 2], &[0.01], 1.0, None)?;
//! let mut arrays = ModelArrays {
//!     lyapunov: NetArrays(vec![hidden, sum]),
//!     policy: NetArrays(vec![policy]),
//!     inv_step: Vec::new(), keys: Vec::new(), radii: Vec::new(),
//!     geometry: Geometry { robot_radius: 0.1, hazard_radius: 0.15, safety_margin: 0.0,
//!                          goal_tolerance: 0.1, workspace_bound: 2.0 },
//!     v_error_bound: 0.01,
//!     lyapunov_form: Default::default(),
//! };
//! arrays.set_inv_step(&[100.0, 100.0]);
//! arrays.set_table(&[0.1, 0.5], &[0.1, 0.5]);
//! let bundle = OwnedBundle::new(RobotId::Sweeping, &["goal.x", "goal.y"],
//!                               OwnedProvenance::default(), arrays);
//! let bytes = bundle.encode()?;
//! assert_eq!(&bytes[..4], b"MFNL");
//! assert_eq!(OwnedBundle::decode(&bytes)?, bundle);
//! # Ok(())
//! # }
//! ```

mod arrays;
mod file;

pub use arrays::{LayerArrays, ModelArrays, NetArrays, QuantizeError};
pub use file::{DecodeError, EncodeError, FileError, OwnedBundle, OwnedProvenance};
