//! The bundle decoders on arbitrary bytes, as given and with the CRC resealed.
//!
//! - `monitor_core::bundle::decode` returns a bundle that passes its checks
//!   and whose model validates, or a typed error;
//! - model-bundle's `OwnedBundle::decode` accepts exactly the same files, with
//!   the same error, and what it accepts re-encodes to the same bundle;
//! - `decode_prefix` accepts every file `decode` accepts, at its full length,
//!   and what it accepts is the file `decode` accepts at that length;
//! - a monitor built on an accepted model keeps the step contract for a few
//!   steps (`monitor-core/tests/support/invariants.rs`).
#![no_main]

#[path = "../../monitor-core/tests/support/invariants.rs"]
mod invariants;

use libfuzzer_sys::fuzz_target;
use mfnlc_fuzz::reseal;
use model_bundle::OwnedBundle;
use monitor_core::{Bundle, SearchConfig, bundle};

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Some(sealed) = reseal(data) {
        check(&sealed);
    }
});

fn check(bytes: &[u8]) {
    let core = bundle::decode(bytes);
    match (&core, OwnedBundle::decode(bytes)) {
        (Ok(view), Ok(owned)) => accepted(view, &owned),
        (Err(e), Err(host)) => {
            assert_eq!(*e, host.source, "the decoders reject with different errors");
            assert_eq!(host.len, bytes.len());
        }
        (core, host) => panic!("the decoders disagree: {core:?} against {host:?}"),
    }
    match bundle::decode_prefix(bytes) {
        Ok((prefix, len)) => {
            assert!(len <= bytes.len(), "prefix of {len} bytes in {}", bytes.len());
            assert_eq!(bundle::decode(&bytes[..len]).as_ref(), Ok(&prefix));
            if let Ok(whole) = &core {
                assert_eq!((len, &prefix), (bytes.len(), whole), "decode_prefix stops early");
            }
        }
        Err(e) => assert!(core.is_err(), "decode accepts what decode_prefix rejects: {e}"),
    }
}

fn accepted(view: &Bundle<'_>, owned: &OwnedBundle) {
    assert_eq!(view.check(), Ok(()));
    assert_eq!(view.model.validate(), Ok(()));
    assert_eq!(owned.view(), *view, "the owned copy differs from the view");
    match owned.encode().map(|bytes| OwnedBundle::decode(&bytes)) {
        Ok(Ok(again)) => assert_eq!(again, *owned, "re-encoding changed the bundle"),
        other => panic!("an accepted bundle does not re-encode: {other:?}"),
    }
    // A layer too wide for the monitor's capacity is a typed error, not a finding.
    let _ = invariants::few_steps(&view.model, SearchConfig { step: 0.01, candidates: 49 }, 3);
}
