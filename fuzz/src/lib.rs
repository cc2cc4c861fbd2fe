//! Helpers shared by the fuzz targets in `fuzz_targets/`.

use monitor_core::bundle::{self, CRC_LEN, HEADER};

/// `bytes` with its last four bytes replaced by the CRC of the rest, or
/// `None` when too short for a bundle frame.
///
/// A mutated body almost never keeps a valid CRC, so without this the
/// decoders' structural checks would see nothing but the frame check.
pub fn reseal(bytes: &[u8]) -> Option<Vec<u8>> {
    let n = bytes.len().checked_sub(CRC_LEN).filter(|&n| n >= HEADER.len())?;
    let mut sealed = bytes.to_vec();
    let crc = bundle::checksum(&sealed[..n]).to_le_bytes();
    sealed[n..].copy_from_slice(&crc);
    Some(sealed)
}
