//! The bundle file on the host: owned fields, encoding, decoding, files.
//!
//! The format is monitor-core's ([`monitor_core::bundle`], `docs/BUNDLE.md`);
//! this side owns the bytes and adds context to errors.

use std::path::{Path, PathBuf};

use monitor_core::RobotId;
use monitor_core::bundle::{self, Bundle, BundleError, NetShape, ObservationLayout, Provenance};

use crate::arrays::ModelArrays;

/// Where a model came from: the owned form of [`Provenance`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct OwnedProvenance {
    /// Seed of the training run.
    pub seed: u64,
    /// Source revision of the trainer (a git commit), or empty when unknown.
    pub commit: String,
    /// Environment steps of training (0 for an analytic model).
    pub steps: u64,
    /// The program that wrote the bundle, with its version.
    pub created_by: String,
}

/// One model with the header fields of its bundle, owning every array.
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedBundle {
    /// The robot the model drives.
    pub robot: RobotId,
    /// Observation dimension names, comma-separated, goal vector first.
    pub observation: String,
    /// The training run.
    pub provenance: OwnedProvenance,
    /// The model.
    pub arrays: ModelArrays,
}

/// A bundle that cannot be written because it would not read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// The fields disagree, or the model is invalid.
    #[error("{robot} bundle would be rejected on decoding: {source}")]
    Invalid {
        /// The bundle's robot.
        robot: RobotId,
        /// What decoding would report.
        source: BundleError,
    },
    /// Postcard could not serialize a field.
    #[error("{robot} bundle: serialization failed: {source}")]
    Serialize {
        /// The bundle's robot.
        robot: RobotId,
        /// Postcard's error.
        source: postcard::Error,
    },
}

/// A byte string that is not a valid bundle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("bundle of {len} bytes rejected: {source}")]
pub struct DecodeError {
    /// Length of the rejected bytes.
    pub len: usize,
    /// The first failed check.
    pub source: BundleError,
}

/// A bundle file that could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Reading failed.
    #[error("cannot read bundle {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a valid bundle.
    #[error("{}: {source}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// Why it was rejected.
        source: DecodeError,
    },
    /// The bundle would not read back, so nothing was written.
    #[error("not writing {}: {source}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why the bundle is invalid.
        source: EncodeError,
    },
    /// Writing failed.
    #[error("cannot write bundle {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl OwnedBundle {
    /// A bundle from observation names (which must not contain `,`).
    pub fn new(
        robot: RobotId,
        observation: &[&str],
        provenance: OwnedProvenance,
        arrays: ModelArrays,
    ) -> Self {
        Self { robot, observation: observation.join(","), provenance, arrays }
    }

    /// The borrowed bundle; its shapes are the arrays' own, its observation
    /// width the number of names.
    pub fn view(&self) -> Bundle<'_> {
        let model = self.arrays.view();
        let names = self.observation.split(',').count();
        Bundle {
            robot: self.robot,
            observation: ObservationLayout {
                dims: u16::try_from(names).unwrap_or(u16::MAX),
                names: &self.observation,
            },
            lyapunov: NetShape::of(&model.lyapunov),
            policy: NetShape::of(&model.policy),
            provenance: Provenance {
                seed: self.provenance.seed,
                commit: &self.provenance.commit,
                steps: self.provenance.steps,
                created_by: &self.provenance.created_by,
            },
            model,
        }
    }

    /// An owned copy of a decoded bundle.
    pub fn from_view(bundle: &Bundle<'_>) -> Self {
        let p = &bundle.provenance;
        Self {
            robot: bundle.robot,
            observation: bundle.observation.names.to_owned(),
            provenance: OwnedProvenance {
                seed: p.seed,
                commit: p.commit.to_owned(),
                steps: p.steps,
                created_by: p.created_by.to_owned(),
            },
            arrays: ModelArrays::from_view(&bundle.model),
        }
    }

    /// The file's bytes, which decode back to this bundle.
    ///
    /// # Errors
    /// [`EncodeError::Invalid`] with the error a reader would get: the bytes
    /// are decoded and checked before they are returned.
    pub fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let robot = self.robot;
        let view = self.view();
        let bytes = postcard::to_extend(&view, bundle::HEADER.to_vec())
            .map_err(|source| EncodeError::Serialize { robot, source })?;
        let mut bytes = bytes;
        bytes.extend(bundle::checksum(&bytes).to_le_bytes());
        bundle::decode(&bytes).map_err(|source| EncodeError::Invalid { robot, source })?;
        Ok(bytes)
    }

    /// Decodes and checks a bundle, copying its arrays.
    ///
    /// # Errors
    /// [`DecodeError`] with the first check that failed.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        bundle::decode(bytes)
            .map(|b| Self::from_view(&b))
            .map_err(|source| DecodeError { len: bytes.len(), source })
    }

    /// Reads and decodes a bundle file.
    ///
    /// # Errors
    /// [`FileError::Read`] or [`FileError::Decode`], naming the file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, FileError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path)
            .map_err(|source| FileError::Read { path: path.to_owned(), source })?;
        Self::decode(&bytes).map_err(|source| FileError::Decode { path: path.to_owned(), source })
    }

    /// Encodes and writes the bundle: to a sibling temporary file first, then
    /// renamed over `path`, so that a reader never sees half a file.
    ///
    /// # Errors
    /// [`FileError::Encode`] (nothing is written) or [`FileError::Write`].
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), FileError> {
        let path = path.as_ref();
        let bytes =
            self.encode().map_err(|source| FileError::Encode { path: path.to_owned(), source })?;
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        std::fs::write(&partial, &bytes)
            .and_then(|()| std::fs::rename(&partial, path))
            .map_err(|source| FileError::Write { path: path.to_owned(), source })
    }
}
