//! Every way a bundle is rejected, each with its own error, and never a panic.
//!
//! Field corruptions rewrite the CRC afterwards, so that decoding gets past
//! the frame to the check under test.

mod support;

use model_bundle::EncodeError;
use monitor_core::bundle::{self, BundleError, ShapeField};
use monitor_core::{ModelError, RobotId};

fn golden() -> Vec<u8> {
    support::tiny().encode().unwrap()
}

fn decode(bytes: &[u8]) -> Result<(), BundleError> {
    support::decode(bytes).map(drop)
}

#[test]
fn bad_magic() {
    let mut bytes = golden();
    bytes[0] = b'X';
    assert_eq!(decode(&bytes), Err(BundleError::BadMagic));
}

#[test]
fn unknown_version_is_reported_before_the_crc() {
    let mut bytes = golden();
    bytes[4..6].copy_from_slice(&7u16.to_le_bytes());
    assert_eq!(decode(&bytes), Err(BundleError::UnknownVersion(7)));
}

#[test]
fn bad_crc_names_both_values() {
    let mut bytes = golden();
    let n = bytes.len();
    let stored = u32::from_le_bytes(bytes[n - 4..].try_into().unwrap());
    bytes[10] ^= 0x20;
    let computed = bundle::checksum(&bytes[..n - 4]);
    assert_eq!(decode(&bytes), Err(BundleError::BadCrc { stored, computed }));
}

#[test]
fn every_single_bit_flip_is_rejected() {
    support::for_each_bit_flip(&golden(), |bit, flipped| {
        assert!(decode(flipped).is_err(), "bit {bit} flipped and accepted");
    });
}

#[test]
fn truncation_is_rejected_at_every_length() {
    support::for_each_truncation(&golden(), |len, short| {
        let err = decode(short).unwrap_err();
        match len {
            0..10 => assert_eq!(err, BundleError::TooShort { len }),
            _ => assert!(matches!(err, BundleError::BadCrc { .. }), "{len}: {err:?}"),
        }
    });
}

#[test]
fn a_truncated_body_with_a_valid_crc_is_malformed() {
    let bytes = golden();
    let body_end = bytes.len() - 4;
    for cut in 1..body_end - 6 {
        let mut short = bytes[..body_end - cut].to_vec();
        short.extend([0; 4]);
        support::reseal(&mut short);
        assert_eq!(decode(&short), Err(BundleError::Malformed), "cut {cut}");
    }
}

#[test]
fn bytes_after_the_body_are_rejected() {
    let mut bytes = golden();
    let n = bytes.len() - 4;
    bytes.splice(n..n, [0, 0]);
    support::reseal(&mut bytes);
    assert_eq!(decode(&bytes), Err(BundleError::TrailingBytes { len: 2 }));
}

#[test]
fn any_byte_with_a_resealed_crc_never_panics() {
    let bytes = golden();
    for at in 6..bytes.len() - 4 {
        for value in [0x00, 0x01, 0x7F, 0x80, 0xFF] {
            let mut edited = bytes.clone();
            edited[at] = value;
            support::reseal(&mut edited);
            let _ = decode(&edited);
        }
    }
}

#[test]
fn an_unknown_robot_is_malformed() {
    let mut bytes = golden();
    assert_eq!(bytes[6], RobotId::Sweeping as u8, "the body starts with the robot");
    bytes[6] = 9;
    support::reseal(&mut bytes);
    assert_eq!(decode(&bytes), Err(BundleError::Malformed));
}

/// An edit of a decoded bundle's header fields.
type Edit = dyn Fn(&mut monitor_core::Bundle<'_>);

#[test]
fn declared_shapes_must_match_the_model() {
    let owned = support::tiny();
    let mismatch = |edit: &Edit| {
        let mut view = owned.view();
        edit(&mut view);
        decode(&support::seal_view(&view))
    };
    let cases: [(ShapeField, &Edit); 5] = [
        (ShapeField::ObservationDims, &|b| b.observation.dims = 3),
        (ShapeField::ObservationNames, &|b| b.observation.names = "goal.x"),
        (ShapeField::ObservationNames, &|b| b.observation.names = "goal.x,"),
        (ShapeField::Lyapunov, &|b| b.lyapunov.widths[1] = 3),
        (ShapeField::Policy, &|b| _ = b.policy.widths.pop()),
    ];
    for (field, edit) in cases {
        assert_eq!(mismatch(edit), Err(BundleError::ShapeMismatch(field)));
    }
}

#[test]
fn a_shape_byte_edited_in_the_file_is_a_mismatch() {
    let mut bytes = golden();
    // robot, dims, names length, "goal.x,goal.y", then V's widths [2, 2, 1].
    let at = 6 + 1 + 1 + 1 + "goal.x,goal.y".len();
    assert_eq!(bytes[at..at + 4], [3, 2, 2, 1]);
    bytes[at + 2] = 5;
    support::reseal(&mut bytes);
    assert_eq!(decode(&bytes), Err(BundleError::ShapeMismatch(ShapeField::Lyapunov)));
}

#[test]
fn a_non_monotone_table_is_rejected() {
    let mut bytes = golden();
    let radii: Vec<u8> = [0.05f32, 0.25, 0.5].iter().flat_map(|r| r.to_le_bytes()).collect();
    let at = bytes.windows(radii.len()).position(|w| w == radii).unwrap();
    // Swap the last two radii: 0.05, 0.5, 0.25.
    bytes[at + 4..at + 12].rotate_left(4);
    support::reseal(&mut bytes);
    let expected = BundleError::Model(ModelError::RadiiNotMonotone { index: 2 });
    assert_eq!(decode(&bytes), Err(expected));
}

#[test]
fn encoding_refuses_a_bundle_that_would_not_decode() {
    let mut owned = support::tiny();
    owned.arrays.set_table(&[0.1, 0.2], &[0.3, 0.2]);
    let expected = BundleError::Model(ModelError::RadiiNotMonotone { index: 1 });
    let source = match owned.encode() {
        Err(EncodeError::Invalid { robot: RobotId::Sweeping, source }) => source,
        other => panic!("{other:?}"),
    };
    assert_eq!(source, expected);

    let mut owned = support::tiny();
    owned.observation = "goal.x,goal.y,speed".into();
    let err = owned.encode().unwrap_err();
    assert!(err.to_string().contains("observation width"), "{err}");
}
