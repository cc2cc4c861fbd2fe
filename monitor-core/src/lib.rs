//! The runtime safety monitor of model-free neural Lyapunov control
//! (Xiong et al.), for microcontrollers.
//!
//! Each control period, [`Monitor::step`] line-searches sinks (sub-goals)
//! along the planned path, evaluates the quantized Lyapunov function V at
//! each, looks up the radius of the region of attraction that certifies it
//! ([`RadiusTable::lookup`], the paper's Theorem 1), rejects circles that come
//! too close to a hazard, and steers the quantized policy to the safe sink with
//! the largest radius. When no candidate is safe it holds the last certified
//! sink and says so.
//!
//! Before the search it checks the certificate it relied on the step before
//! ([`check`]): V, with the same sink, must not rise by more than a tolerance
//! tied to the V error bound, and the robot must stay inside the circle that
//! was tested against the hazards; and a position reading must not stay
//! bit-identical while the policy drives. A broken promise raises a flag in
//! [`Telemetry::alarms`] and the step falls back to [`Status::Hold`] with the
//! zero action and the sink kept, instead of steering on.
//!
//! # Guarantees
//! - `no_std`, no allocation: every buffer is sized by const generics
//!   (`P` waypoints, `K` candidates, `W` layer width), so memory is fixed at
//!   compile time. There is no `alloc` feature.
//! - No panic: `unwrap`, `expect`, `panic!` and indexing are denied by clippy
//!   outside tests, and a release test links [`Monitor::step`] under
//!   `no-panic`.
//! - Bounded time: a step's work is bounded by `K`, the hazard count and the
//!   layer shapes (see [`Monitor`]).
//! - Determinism: integer arithmetic and IEEE `f32` basic operations, in a
//!   fixed order, so host and target decide bit for bit the same. Every
//!   rounding, saturation and tie rule is written where it happens:
//!   [`requant`], [`qmlp`], [`form`], [`ObservationScaling`],
//!   [`RadiusTable::lookup`], [`geometry`], [`check`] and [`monitor`].
//! - No `unsafe` code, except in the optional `simd` kernel
//!   ([`kernel`], x86-64 AVX2), whose results equal the portable kernel's bit
//!   for bit.
//!   The optional `arm-dsp` kernel (Cortex-M `smlad`) is the only other
//!   `unsafe`, bit-exact with the portable kernel by the QEMU replay.
//!
//! # Examples
//! ```
//! use monitor_core::*;
//! // V(g) = |g.x| + |g.y| and the policy a = tanh(g / 0.1), in int8.
//! let v_w: [u8; 8] = [1, 0, 0xFF, 0, 0, 1, 0, 0xFF].map(|b: u8| b);
//! let v_hidden = QLayer {
//!     inputs: 2, outputs: 4,
//!     weights: LeSlice::new(&v_w), bias: LeSlice::new(&[0; 16]),
//!     weight_scale: LeSlice::new(&[0, 0, 128, 63]), // 1.0f32, broadcast
//!     input_scale: 1.0,
//!     output: LayerOutput::Requantize {
//!         output_scale: 1.0,
//!         multiplier: LeSlice::new(&[0, 0, 0, 64]), // 2^30
//!         shift: LeSlice::new(&[30]),              // × 2^-30 = 1.0
//!     },
//! };
//! let v_out = QLayer {
//!     inputs: 4, outputs: 1,
//!     weights: LeSlice::new(&[1, 1, 1, 1]), bias: LeSlice::new(&[0; 4]),
//!     weight_scale: LeSlice::new(&[0x0A, 0xD7, 0x23, 0x3C]), // 0.01: one input step
//!     input_scale: 1.0, output: LayerOutput::Linear,
//! };
//! let pi = QLayer {
//!     inputs: 2, outputs: 2,
//!     weights: LeSlice::new(&[1, 0, 0, 1]), bias: LeSlice::new(&[0; 8]),
//!     weight_scale: LeSlice::new(&[0x0A, 0xD7, 0x23, 0x3D]), // 0.04
//!     input_scale: 1.0, output: LayerOutput::Linear,
//! };
//! let [k0, k1] = [0.5f32.to_le_bytes(), 2.0f32.to_le_bytes()];
//! let keys = [k0, k1].concat();
//! let radii = keys.clone(); // radius(C) = C for this V
//! let model = Model::new(
//!     QMlp::new([v_hidden, v_out]),
//!     QMlp::new([pi]),
//!     ObservationScaling::new(LeSlice::new(&[0, 0, 200, 66, 0, 0, 200, 66])), // 100 steps per metre
//!     RadiusTable::new(LeSlice::new(&keys), LeSlice::new(&radii)),
//!     Geometry { robot_radius: 0.1, hazard_radius: 0.15, safety_margin: 0.0,
//!                goal_tolerance: 0.1, workspace_bound: 2.0 },
//!     0.01,
//! );
//! let config = SearchConfig { step: 0.01, candidates: 10 };
//! let mut monitor: Monitor<'_, 8, 10, 8> = Monitor::new(&model, config)?;
//! monitor.set_path(&[Point::new(0.0, 0.0), Point::new(1.0, 0.0)])?;
//! let hazards = [Point::new(0.5, 1.0)];
//! let out = monitor.step(&StepInput { position: Point::new(0.0, 0.0), intrinsic: &[], hazards: &hazards });
//! assert_eq!(out.decision.status, Status::Tracking);
//! assert!(out.decision.sink.x > 0.0);
//! assert!(out.decision.action.as_slice()[0] > 0.0);
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]
#![deny(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable,
        clippy::todo
    )
)]

pub mod bundle;
pub mod check;
pub mod decision;
pub mod error;
pub mod form;
pub mod geometry;
pub mod kernel;
pub mod le;
pub mod model;
pub mod monitor;
pub mod path;
pub mod qmlp;
pub mod reference;
pub mod requant;
pub mod scaling;
pub mod table;

pub use bundle::{Bundle, BundleError, RobotId};
pub use check::{Alarms, Checks};
pub use decision::{Action, Decision, Status, StepOutput, Telemetry};
pub use error::{FaultReason, ModelError};
pub use form::LyapunovForm;
pub use geometry::{Geometry, Point};
pub use le::{LeScalar, LeSlice};
pub use model::{MAX_ACTION_DIM, Model};
pub use monitor::{Monitor, SearchConfig, StepInput};
pub use path::{Cursor, Path, PathError};
pub use qmlp::{LayerOutput, Partial, QLayer, QMlp, Scratch};
pub use scaling::ObservationScaling;
pub use table::{Level, RadiusTable};

/// Hazard centres with a fixed capacity `H`; `push` hands a rejected hazard back.
pub type Hazards<const H: usize> = heapless::Vec<Point, H>;
