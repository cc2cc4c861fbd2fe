//! Errors of the training library.

use std::path::PathBuf;

/// What can go wrong while configuring, training, saving or loading.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A TOML configuration did not parse.
    #[error("{path}: invalid training configuration: {source}")]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// The parse error.
        source: Box<toml::de::Error>,
    },
    /// A JSON artifact did not parse or serialise.
    #[error("{path}: {source}")]
    Json {
        /// The artifact file.
        path: PathBuf,
        /// The serde error.
        source: serde_json::Error,
    },
    /// A binary checkpoint did not parse or serialise.
    #[error("{path}: checkpoint: {source}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// The postcard error.
        source: postcard::Error,
    },
    /// A loaded artifact does not fit the robot or the configuration.
    #[error("{what}: expected {expected}, got {got}")]
    Mismatch {
        /// Which quantity disagrees.
        what: String,
        /// The value the robot or configuration requires.
        expected: String,
        /// The value found.
        got: String,
    },
    /// A configuration value is out of its range.
    #[error("invalid setting {name} = {value}: {why}")]
    Invalid {
        /// The setting.
        name: &'static str,
        /// Its value, as written.
        value: String,
        /// The accepted range.
        why: &'static str,
    },
    /// A plot could not be drawn.
    #[error("{path}: plot: {message}")]
    Plot {
        /// The picture file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
    /// A training log row did not parse.
    #[error("{path}:{line}: {message}")]
    Log {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong with it.
        message: String,
    },
}

impl TrainError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        TrainError::Io { path: path.into(), source }
    }

    /// A JSON error on `path`.
    pub fn json(path: impl Into<PathBuf>, source: serde_json::Error) -> Self {
        TrainError::Json { path: path.into(), source }
    }
}

/// Result of the training library.
pub type Result<T> = std::result::Result<T, TrainError>;
