//! The shipped bundles (`models/sweeping.mfnl`, `models/point.mfnl`) through
//! every single-bit flip and every truncation, read by both decoders: the
//! host's `OwnedBundle::decode` and the flash reader `bundle::decode_prefix`.
//! Each corrupted file is rejected with a typed error, or decodes to a model
//! that validates and on which a few monitor steps keep the step contract
//! (`monitor-core/tests/support/invariants.rs`).
//!
//! The same flips with the CRC rewritten afterwards get past the frame check
//! to the body's own checks (see `reseal_stride` for how many).
//! `-- --nocapture` prints the counts per error kind.

mod support;

#[path = "../../monitor-core/tests/support/invariants.rs"]
mod invariants;

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use monitor_core::bundle::{self, BundleError, CRC_LEN, HEADER};
use monitor_core::{Model, SearchConfig};

/// Few candidates: the steps prove the model runs, not how far it sees.
const SEARCH: SearchConfig = SearchConfig { step: 0.01, candidates: 4 };
const STEPS: usize = 2;

/// Outcomes of one decoder over one family of corrupted files.
#[derive(Debug, Default)]
struct Tally {
    rejected: BTreeMap<String, usize>,
    /// Accepted files (whose model the monitor ran, for `decode`).
    accepted: usize,
    /// Accepted files whose model the monitor refused, by `ModelError`.
    refused: BTreeMap<String, usize>,
}

impl Tally {
    /// Counts `result`; an accepted model is validated, and run when `run`.
    fn record(&mut self, result: Result<&Model<'_>, &BundleError>, run: bool) {
        match result {
            Ok(model) => {
                assert_eq!(model.validate(), Ok(()), "an accepted model does not validate");
                match if run { invariants::few_steps(model, SEARCH, STEPS) } else { Ok(()) } {
                    Ok(()) => self.accepted += 1,
                    Err(e) => *self.refused.entry(format!("{e:?}")).or_default() += 1,
                }
            }
            Err(e) => *self.rejected.entry(support::kind(e)).or_default() += 1,
        }
    }

    fn rejected(&self, kind: &str) -> usize {
        self.rejected.get(kind).copied().unwrap_or(0)
    }
}

impl fmt::Display for Tally {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "rejected {:?}, accepted {}", self.rejected, self.accepted)?;
        if !self.refused.is_empty() {
            write!(f, " (and refused by the monitor {:?})", self.refused)?;
        }
        Ok(())
    }
}

/// Both decoders' tallies over one family.
#[derive(Debug, Default)]
struct Both {
    host: Tally,
    flash: Tally,
}

impl Both {
    fn record(&mut self, bytes: &[u8]) {
        let owned = support::decode(bytes);
        let view = owned.as_ref().map(|o| o.arrays.view());
        self.host.record(view.as_ref().map_err(|e| *e), true);
        // The same model when both accept (the bundle_decode fuzz target holds
        // them equal): running it once is enough.
        let flash = bundle::decode_prefix(bytes);
        self.flash.record(flash.as_ref().map(|(b, _)| &b.model), false);
    }

    fn print(&self, what: &str) {
        println!("  {what}\n    decode:        {}\n    decode_prefix: {}", self.host, self.flash);
    }
}

/// Which flips get a rewritten CRC: every bit of a small bundle; of a large
/// one every 7th (prime, so every bit position of a byte and every array is
/// hit), since each accepted model decodes, copies and runs.
/// `SHIPPED_CORRUPTION_FULL=1` flips every bit.
fn reseal_stride(len: usize) -> usize {
    if len <= 4096 || std::env::var_os("SHIPPED_CORRUPTION_FULL").is_some() { 1 } else { 7 }
}

fn shipped(name: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn corrupt(name: &str) {
    let bytes = shipped(name);
    let n = bytes.len();
    println!("{name}: {n} bytes");

    let start = std::time::Instant::now();
    let mut flips = Both::default();
    support::for_each_bit_flip(&bytes, |_, flipped| flips.record(flipped));
    flips.print(&format!("{} single-bit flips ({:.1?})", 8 * n, start.elapsed()));
    // CRC-32 detects every single-bit error: nothing gets past the frame.
    let h = &flips.host;
    assert_eq!((h.accepted, h.refused.len()), (0, 0), "{h}");
    assert_eq!(h.rejected("BadMagic"), 8 * 4, "{h}");
    assert_eq!(h.rejected("UnknownVersion"), 8 * 2, "{h}");
    assert_eq!(h.rejected("BadCrc"), 8 * (n - HEADER.len()), "{h}");
    assert_eq!((flips.flash.accepted, flips.flash.refused.len()), (0, 0), "{}", flips.flash);

    let start = std::time::Instant::now();
    let mut cuts = Both::default();
    support::for_each_truncation(&bytes, |_, short| cuts.record(short));
    cuts.print(&format!("{n} truncations ({:.1?})", start.elapsed()));
    let h = &cuts.host;
    let too_short = HEADER.len() + CRC_LEN;
    assert_eq!(h.rejected("TooShort"), too_short, "{h}");
    assert_eq!(h.rejected("BadCrc"), n - too_short, "{h}");
    assert_eq!((cuts.flash.accepted, cuts.flash.refused.len()), (0, 0), "{}", cuts.flash);

    let start = std::time::Instant::now();
    let stride = reseal_stride(n);
    let mut resealed = Both::default();
    support::for_each_bit_flip(&bytes, |bit, flipped| {
        if bit % stride == 0 {
            let mut edited = flipped.to_vec();
            support::reseal(&mut edited);
            resealed.record(&edited);
        }
    });
    let count = (8 * n).div_ceil(stride);
    resealed.print(&format!(
        "{count} single-bit flips (1 in {stride}), CRC rewritten ({:.1?})",
        start.elapsed()
    ));
    let total = |t: &Tally| {
        t.rejected.values().sum::<usize>() + t.accepted + t.refused.values().sum::<usize>()
    };
    assert_eq!(total(&resealed.host), count);
    // Both read the same frame when the CRC is right, so they agree.
    assert_eq!(resealed.host.accepted, resealed.flash.accepted);
}

#[test]
fn every_flip_and_truncation_of_the_sweeping_bundle_is_rejected_or_runs() {
    corrupt("sweeping.mfnl");
}

#[test]
fn every_flip_and_truncation_of_the_point_bundle_is_rejected_or_runs() {
    corrupt("point.mfnl");
}
