//! The model bundle: one trained model in one file, with the robot it drives,
//! its observation layout, its network shapes and its training provenance,
//! checked end to end before anything runs it.
//!
//! # Format, version 2
//! `magic "MFNL" | version: u16 LE | body | crc32: u32 LE`, where the body is
//! the postcard encoding of [`Bundle`] and the CRC-32/ISO-HDLC covers every
//! byte before it. `docs/BUNDLE.md` gives the layout byte by byte. Every array
//! is a postcard byte string read through [`crate::LeSlice`], so the file needs
//! no alignment and `decode` (feature `serde`) copies nothing.
//!
//! # Checks, in order
//! 1. length, magic, version and CRC ([`check_frame`], without the `serde`
//!    feature);
//! 2. the body decodes and fills the frame exactly (feature `serde`);
//! 3. the declared observation width and network shapes equal the model's
//!    ([`BundleError::ShapeMismatch`]), so firmware built for one robot rejects
//!    another robot's file before using it;
//! 4. [`crate::Model::validate`] ([`BundleError::Model`]): array lengths, the
//!    monotone radius table, scales, shifts.
//!
//! A bad file gives an error, never a panic, and decoding allocates nothing.

use core::fmt;

use crate::error::ModelError;
use crate::model::Model;
use crate::qmlp::{MAX_LAYERS, QMlp};

/// The first four bytes of every bundle.
pub const MAGIC: [u8; 4] = *b"MFNL";
/// The format version this crate reads and writes.
pub const VERSION: u16 = 2;
/// Magic and version: the bytes before the body.
pub const HEADER: [u8; 6] = {
    let v = VERSION.to_le_bytes();
    [MAGIC[0], MAGIC[1], MAGIC[2], MAGIC[3], v[0], v[1]]
};
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;

/// CRC-32/ISO-HDLC (the zlib and PNG CRC) with a 1 KiB table in flash: a
/// bundle is checked once, at load, so the table's size matters more than speed.
const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// CRC-32/ISO-HDLC of `bytes`: what the last four bytes of a bundle hold,
/// over every byte before them.
pub const fn checksum(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// Which robot a model drives.
///
/// Encoded as postcard's enum index, one byte: the discriminants below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum RobotId {
    /// The single integrator on the plane (2-D observation).
    Sweeping = 0,
    /// Safety Gym's point robot (14-D observation).
    Point = 1,
    /// Safety Gym's car (26-D observation).
    Car = 2,
    /// Safety Gym's quadruped, "doggo" (58-D observation).
    Quadruped = 3,
}

impl RobotId {
    /// Every robot, in discriminant order.
    pub const ALL: [Self; 4] = [Self::Sweeping, Self::Point, Self::Car, Self::Quadruped];

    /// The lower-case name used in file names and on command lines.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Sweeping => "sweeping",
            Self::Point => "point",
            Self::Car => "car",
            Self::Quadruped => "quadruped",
        }
    }

    /// The robot called `name` (as [`RobotId::name`] spells it).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }
}

impl fmt::Display for RobotId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The observation the networks take: its width and one name per dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObservationLayout<'a> {
    /// Number of dimensions, the goal vector's two first.
    pub dims: u16,
    /// The dimension names in order, separated by `,` (for example
    /// `goal.x,goal.y,accelerometer.x`); none is empty.
    pub names: &'a str,
}

impl<'a> ObservationLayout<'a> {
    /// The dimension names, in order.
    pub fn names(&self) -> impl Iterator<Item = &'a str> + 'a {
        self.names.split(',')
    }

    /// Whether there are exactly `dims` names and none is empty.
    pub fn is_consistent(&self) -> bool {
        let mut count = 0usize;
        for name in self.names() {
            if name.is_empty() {
                return false;
            }
            count += 1;
        }
        count == usize::from(self.dims)
    }
}

/// Capacity of a [`NetShape`]: the input width and one output width per layer.
pub const MAX_WIDTHS: usize = MAX_LAYERS + 1;

/// A network's widths, input first: `[inputs, outputs of layer 0, outputs of
/// layer 1, …]`, so `[14, 64, 64, 1]` for the point robot's V.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct NetShape {
    /// The widths.
    pub widths: heapless::Vec<u16, MAX_WIDTHS>,
}

impl NetShape {
    /// The shape that `net`'s layers declare.
    pub fn of(net: &QMlp<'_>) -> Self {
        let mut widths = heapless::Vec::new();
        let first = net.layers.first().map(|l| l.inputs);
        // At most MAX_LAYERS layers plus the input: every push fits.
        for width in first.into_iter().chain(net.layers.iter().map(|l| l.outputs)) {
            if widths.push(width).is_err() {
                break;
            }
        }
        Self { widths }
    }

    /// Whether `net`'s layers declare exactly this shape.
    pub fn matches(&self, net: &QMlp<'_>) -> bool {
        *self == Self::of(net)
    }
}

/// Where a model came from, so that a bundle in flash names its training run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Provenance<'a> {
    /// Seed of the training run.
    pub seed: u64,
    /// Source revision of the trainer (a git commit), or empty when unknown.
    pub commit: &'a str,
    /// Environment steps of training (0 for an analytic model).
    pub steps: u64,
    /// The program that wrote the bundle, with its version.
    pub created_by: &'a str,
}

/// A decoded bundle: the header fields and the model, borrowing the file.
///
/// The field order is the body's wire order.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Bundle<'a> {
    /// The robot the model drives.
    pub robot: RobotId,
    /// The observation both networks take.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub observation: ObservationLayout<'a>,
    /// The declared shape of the Lyapunov network.
    pub lyapunov: NetShape,
    /// The declared shape of the policy.
    pub policy: NetShape,
    /// The training run.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub provenance: Provenance<'a>,
    /// The model.
    #[cfg_attr(feature = "serde", serde(borrow))]
    pub model: Model<'a>,
}

/// A header field that disagrees with the model it describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ShapeField {
    /// The observation width differs from the model's input scaling.
    ObservationDims,
    /// The number of observation names differs from the width, or one is empty.
    ObservationNames,
    /// The declared Lyapunov shape differs from its layers.
    Lyapunov,
    /// The declared policy shape differs from its layers.
    Policy,
}

impl fmt::Display for ShapeField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::ObservationDims => "observation width",
            Self::ObservationNames => "observation names",
            Self::Lyapunov => "Lyapunov network shape",
            Self::Policy => "policy shape",
        })
    }
}

/// Why a bundle was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum BundleError {
    /// Fewer bytes than a header and a CRC.
    TooShort {
        /// Bytes given.
        len: usize,
    },
    /// The file does not start with [`MAGIC`].
    BadMagic,
    /// The format version is not [`VERSION`].
    UnknownVersion(u16),
    /// The CRC stored at the end differs from the one computed over the rest.
    BadCrc {
        /// The CRC in the file.
        stored: u32,
        /// The CRC of the bytes before it.
        computed: u32,
    },
    /// The body is not a postcard [`Bundle`] (truncated, or a bad tag, length
    /// or string).
    Malformed,
    /// Bytes remain between the body and the CRC.
    TrailingBytes {
        /// How many.
        len: usize,
    },
    /// A header field disagrees with the model.
    ShapeMismatch(ShapeField),
    /// The model fails [`crate::Model::validate`].
    Model(ModelError),
}

impl fmt::Display for BundleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooShort { len } => write!(f, "{len} bytes is too short for a bundle"),
            Self::BadMagic => f.write_str("not a bundle: bad magic number"),
            Self::UnknownVersion(v) => write!(f, "bundle version {v}, expected {VERSION}"),
            Self::BadCrc { stored, computed } => {
                write!(f, "CRC mismatch: stored {stored:#010x}, computed {computed:#010x}")
            }
            Self::Malformed => f.write_str("bundle body does not decode"),
            Self::TrailingBytes { len } => write!(f, "{len} bytes after the bundle body"),
            Self::ShapeMismatch(field) => write!(f, "{field} disagrees with the model"),
            Self::Model(e) => write!(f, "invalid model: {e}"),
        }
    }
}

impl core::error::Error for BundleError {}

impl From<ModelError> for BundleError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// Checks length, magic, version and CRC, and returns the body.
///
/// # Errors
/// [`BundleError::TooShort`], [`BundleError::BadMagic`],
/// [`BundleError::UnknownVersion`] or [`BundleError::BadCrc`], checked in that
/// order: a file of another version may place its CRC differently.
///
/// # Examples
/// ```
/// use monitor_core::bundle::{BundleError, check_frame, checksum};
/// assert_eq!(check_frame(b"MFNL"), Err(BundleError::TooShort { len: 4 }));
/// let mut file = *b"MFNL\x03\x00\0\0\0\0";
/// assert_eq!(check_frame(&file), Err(BundleError::UnknownVersion(3)));
/// file[4] = 2;
/// assert!(matches!(check_frame(&file), Err(BundleError::BadCrc { .. })));
/// let crc = checksum(&file[..6]).to_le_bytes();
/// file[6..].copy_from_slice(&crc);
/// assert_eq!(check_frame(&file), Ok(&[][..])); // an empty body
/// ```
pub fn check_frame(bytes: &[u8]) -> Result<&[u8], BundleError> {
    let too_short = BundleError::TooShort { len: bytes.len() };
    let after_header = check_header(bytes)?;
    let (body, stored) = after_header.split_last_chunk::<CRC_LEN>().ok_or(too_short)?;
    let (covered, _) = bytes.split_last_chunk::<CRC_LEN>().ok_or(too_short)?;
    let (stored, computed) = (u32::from_le_bytes(*stored), checksum(covered));
    if stored != computed {
        return Err(BundleError::BadCrc { stored, computed });
    }
    Ok(body)
}

/// Checks magic and version; returns everything after them.
fn check_header(bytes: &[u8]) -> Result<&[u8], BundleError> {
    let too_short = BundleError::TooShort { len: bytes.len() };
    if bytes.len() < HEADER.len() + CRC_LEN {
        return Err(too_short);
    }
    let (magic, rest) = bytes.split_first_chunk::<4>().ok_or(too_short)?;
    if *magic != MAGIC {
        return Err(BundleError::BadMagic);
    }
    let (version, rest) = rest.split_first_chunk::<2>().ok_or(too_short)?;
    match u16::from_le_bytes(*version) {
        VERSION => Ok(rest),
        other => Err(BundleError::UnknownVersion(other)),
    }
}

impl Bundle<'_> {
    /// Checks the header fields against the model, then the model itself.
    ///
    /// # Errors
    /// [`BundleError::ShapeMismatch`] for the first disagreeing field, then
    /// [`BundleError::Model`].
    pub fn check(&self) -> Result<(), BundleError> {
        let mismatch = |field| Err(BundleError::ShapeMismatch(field));
        if usize::from(self.observation.dims) != self.model.scaling.dims() {
            return mismatch(ShapeField::ObservationDims);
        }
        if !self.observation.is_consistent() {
            return mismatch(ShapeField::ObservationNames);
        }
        if !self.lyapunov.matches(&self.model.lyapunov) {
            return mismatch(ShapeField::Lyapunov);
        }
        if !self.policy.matches(&self.model.policy) {
            return mismatch(ShapeField::Policy);
        }
        self.model.validate().map_err(BundleError::Model)
    }
}

/// Decodes and checks a bundle of exactly `bytes`, borrowing every array.
///
/// # Errors
/// The first failed check, in the order of the [module documentation](self).
#[cfg(feature = "serde")]
pub fn decode(bytes: &[u8]) -> Result<Bundle<'_>, BundleError> {
    let body = check_frame(bytes)?;
    let (bundle, rest) =
        postcard::take_from_bytes::<Bundle<'_>>(body).map_err(|_| BundleError::Malformed)?;
    if !rest.is_empty() {
        return Err(BundleError::TrailingBytes { len: rest.len() });
    }
    bundle.check()?;
    Ok(bundle)
}

/// Decodes and checks the bundle at the start of `region` (a flash partition,
/// say, padded after the file), and returns it with its length in bytes.
///
/// The end of the body, and so the CRC's place, is known only once the body
/// has decoded: corruption that breaks the body's structure is reported as
/// [`BundleError::Malformed`] rather than [`BundleError::BadCrc`].
///
/// # Errors
/// As [`decode`], except for [`BundleError::TrailingBytes`].
#[cfg(feature = "serde")]
pub fn decode_prefix(region: &[u8]) -> Result<(Bundle<'_>, usize), BundleError> {
    let after_header = check_header(region)?;
    let (bundle, rest) = postcard::take_from_bytes::<Bundle<'_>>(after_header)
        .map_err(|_| BundleError::Malformed)?;
    // `rest` is a suffix of `region`: no underflow.
    let len = (region.len() - rest.len()).saturating_add(CRC_LEN);
    let file = region.get(..len).ok_or(BundleError::Malformed)?;
    check_frame(file)?;
    bundle.check()?;
    Ok((bundle, len))
}
