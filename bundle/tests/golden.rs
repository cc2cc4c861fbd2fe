//! The bytes of the tiny bundle are pinned: any change to the format, the
//! field order or postcard's encoding shows here first.
//!
//! Rewrite the golden file, for an intended format change (with a version
//! bump), with `BLESS=1 cargo test -p model-bundle --test golden`.

mod support;

use model_bundle::{FileError, OwnedBundle};
use monitor_core::bundle::{self, MAGIC, VERSION};

#[test]
fn tiny_bundle_bytes_are_pinned() {
    let bytes = support::tiny().encode().unwrap();
    if std::env::var_os("BLESS").is_some() {
        support::tiny().write(support::GOLDEN).unwrap(); // atomic: other tests read it
    }
    let golden = std::fs::read(support::GOLDEN).unwrap();
    if let Some(at) = bytes.iter().zip(&golden).position(|(a, b)| a != b) {
        panic!(
            "byte {at} differs from {}: {:#04x} now, {:#04x} pinned; if intended, bump \
             bundle::VERSION and rerun with BLESS=1 cargo test -p model-bundle --test golden",
            support::GOLDEN,
            bytes[at],
            golden[at]
        );
    }
    assert_eq!(bytes.len(), golden.len(), "length differs from {}", support::GOLDEN);
}

#[test]
fn golden_file_decodes_to_the_tiny_bundle() {
    let golden = std::fs::read(support::GOLDEN).unwrap();
    assert_eq!(golden[..4], MAGIC);
    assert_eq!(golden[4..6], VERSION.to_le_bytes());
    let (covered, crc) = golden.split_at(golden.len() - 4);
    assert_eq!(crc, bundle::checksum(covered).to_le_bytes());
    assert_eq!(OwnedBundle::decode(&golden).unwrap(), support::tiny());
}

#[test]
fn decoding_borrows_the_file() {
    let bytes = support::tiny().encode().unwrap();
    let view = bundle::decode(&bytes).unwrap();
    let range = bytes.as_ptr_range();
    assert!(range.contains(&view.model.policy.layers[1].weights.bytes().as_ptr()));
    assert!(range.contains(&view.provenance.commit.as_ptr()));
    assert_eq!(view.lyapunov.widths, [2, 2, 1]);
    assert_eq!(view.observation.names().collect::<Vec<_>>(), ["goal.x", "goal.y"]);
    assert_eq!(view.model, support::tiny_arrays().view());
}

#[test]
fn a_bundle_decodes_from_the_start_of_a_padded_partition() {
    let bytes = support::tiny().encode().unwrap();
    let mut partition = bytes.clone();
    partition.resize(4096, 0xFF);
    let (view, len) = bundle::decode_prefix(&partition).unwrap();
    assert_eq!(len, bytes.len());
    assert_eq!(view, bundle::decode(&bytes).unwrap());
    drop(view);
    partition[len - 1] ^= 1;
    assert!(matches!(bundle::decode_prefix(&partition), Err(bundle::BundleError::BadCrc { .. })));
}

#[test]
fn files_round_trip_and_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("model-bundle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tiny.mfnl");
    support::tiny().write(&path).unwrap();
    assert_eq!(OwnedBundle::read(&path).unwrap(), support::tiny());

    std::fs::write(&path, b"not a bundle at all").unwrap();
    let err = OwnedBundle::read(&path).unwrap_err();
    assert!(matches!(err, FileError::Decode { .. }), "{err}");
    assert!(err.to_string().contains("tiny.mfnl"), "{err}");
    assert!(err.to_string().contains("bad magic"), "{err}");

    let missing = dir.join("missing.mfnl");
    let err = OwnedBundle::read(&missing).unwrap_err();
    assert!(matches!(err, FileError::Read { .. }) && err.to_string().contains("missing.mfnl"));
    std::fs::remove_dir_all(&dir).unwrap();
}
