//! Errors of quantization, table building and bundle export.

use std::path::PathBuf;

use monitor_core::ModelError;
use monitor_core::scaling::InputError;

/// What can go wrong while turning float networks into a certified bundle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CertifyError {
    /// The state box is malformed.
    #[error("state box: {0}")]
    BadBox(String),
    /// A network does not have the form monitor-core runs.
    #[error("{net}: {why}")]
    Unsupported {
        /// Which network (`lyapunov` or `policy`).
        net: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// A network's width differs from the state box.
    #[error("{net}: expected {expected} inputs (state box), got {got}")]
    Width {
        /// Which network.
        net: &'static str,
        /// The box's dimensions.
        expected: usize,
        /// The network's inputs.
        got: usize,
    },
    /// A requantization multiplier or bias does not fit the int8 format.
    #[error("{net}, layer {layer}: {why}")]
    Format {
        /// Which network.
        net: &'static str,
        /// Index of the layer.
        layer: usize,
        /// What did not fit.
        why: String,
    },
    /// monitor-core rejected an input of a state inside the box.
    #[error("dimension {dim}: value {value} does not quantize: {source}")]
    Input {
        /// The observation dimension.
        dim: usize,
        /// The value.
        value: f32,
        /// monitor-core's reason.
        source: InputError,
    },
    /// monitor-core rejected the assembled model.
    #[error("assembled model is invalid: {0}")]
    Model(#[from] ModelError),
    /// The table search found no state inside some level set.
    #[error("table: {0}")]
    Table(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A JSON file did not parse.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The serde error.
        source: serde_json::Error,
    },
}
