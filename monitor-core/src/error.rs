//! The crate's error types: small, `Copy`, and free of payload that could allocate.

use core::fmt;

/// Why a model was rejected at construction.
///
/// A model is validated once, by [`crate::Model::validate`] (which
/// [`crate::Monitor::new`] calls); a model that passed
/// cannot fail later in [`crate::Monitor::step`] for a reason listed here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ModelError {
    /// The radius table has no entries.
    EmptyTable,
    /// The table's key and radius arrays differ in length.
    TableLengthMismatch,
    /// Key `index` is not strictly greater than the key before it, or is not finite.
    KeysNotIncreasing {
        /// Index of the offending key.
        index: usize,
    },
    /// Radius `index` is smaller than the radius before it, negative, or not finite.
    RadiiNotMonotone {
        /// Index of the offending radius.
        index: usize,
    },
    /// A network has no layers.
    EmptyNetwork,
    /// Layer `layer`'s array lengths disagree with its declared shape, or its
    /// input width differs from the previous layer's output width.
    LayerShape {
        /// Index of the offending layer.
        layer: usize,
    },
    /// A layer is wider than the monitor's scratch capacity `W`.
    LayerTooWide {
        /// Index of the offending layer.
        layer: usize,
    },
    /// A requantization shift is outside `1..=62`.
    BadShift {
        /// Index of the offending layer.
        layer: usize,
    },
    /// A scale, bound or geometry value is NaN, infinite, or not positive where
    /// it must be.
    BadScale,
    /// The network input width is not `2 + intrinsic` dimensions of the scaling,
    /// or the policy and the Lyapunov network disagree on it.
    InputWidth,
    /// The policy output width is zero or exceeds [`crate::MAX_ACTION_DIM`].
    ActionWidth,
    /// The Lyapunov network does not have exactly one output.
    LyapunovOutputWidth,
    /// The line-search step is not finite and positive, or no candidate is allowed.
    BadSearchStep,
    /// The search asks for more candidates per step than the monitor's capacity `K`.
    TooManyCandidates {
        /// `SearchConfig::candidates`.
        requested: u16,
        /// The capacity `K`.
        capacity: usize,
    },
    /// The runtime checks' Lyapunov tolerance is NaN or negative
    /// ([`crate::Checks::validate`]).
    BadChecks,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EmptyTable => f.write_str("radius table is empty"),
            Self::TableLengthMismatch => {
                f.write_str("radius table keys and radii differ in length")
            }
            Self::KeysNotIncreasing { index } => {
                write!(f, "table key {index} is not finite or not strictly increasing")
            }
            Self::RadiiNotMonotone { index } => {
                write!(f, "table radius {index} is negative, not finite or decreasing")
            }
            Self::EmptyNetwork => f.write_str("network has no layers"),
            Self::LayerShape { layer } => write!(f, "layer {layer} has inconsistent shapes"),
            Self::LayerTooWide { layer } => {
                write!(f, "layer {layer} is wider than the scratch capacity")
            }
            Self::BadShift { layer } => write!(f, "layer {layer} has a shift outside 1..=62"),
            Self::BadScale => {
                f.write_str("a scale, bound or geometry value is not finite and positive")
            }
            Self::InputWidth => f.write_str("network input width does not match the observation"),
            Self::ActionWidth => f.write_str("policy output width is zero or too large"),
            Self::LyapunovOutputWidth => f.write_str("Lyapunov network must have one output"),
            Self::BadSearchStep => {
                f.write_str("line-search step is not positive, or zero candidates")
            }
            Self::TooManyCandidates { requested, capacity } => {
                write!(f, "{requested} candidates requested, the monitor holds {capacity}")
            }
            Self::BadChecks => f.write_str("check tolerance is NaN or negative"),
        }
    }
}

impl core::error::Error for ModelError {}

/// Why a step returned [`crate::Status::Fault`] with the zero action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum FaultReason {
    /// The position or a hazard centre is NaN or infinite.
    NonFinitePosition,
    /// An intrinsic observation is NaN or infinite.
    NonFiniteObservation,
    /// A coordinate lies outside the model's workspace bound.
    PositionOutOfRange,
    /// An intrinsic observation lies outside its quantization range.
    ObservationOutOfRange,
    /// The intrinsic observation has the wrong number of dimensions.
    ObservationWidth,
    /// No path is loaded.
    NoPath,
    /// The held sink is too far from the robot for its goal vector to quantize.
    SinkOutOfRange,
}

impl fmt::Display for FaultReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinitePosition => "position or hazard is not finite",
            Self::NonFiniteObservation => "observation is not finite",
            Self::PositionOutOfRange => "coordinate outside the workspace bound",
            Self::ObservationOutOfRange => "observation outside its quantization range",
            Self::ObservationWidth => "observation has the wrong width",
            Self::NoPath => "no path loaded",
            Self::SinkOutOfRange => "held sink too far for the goal vector range",
        })
    }
}

impl core::error::Error for FaultReason {}
