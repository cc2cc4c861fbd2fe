//! The tiny bundle the golden file pins (both networks 2→2→1), and the
//! corruptions every bundle is put through.
#![allow(dead_code)]

use model_bundle::{LayerArrays, ModelArrays, NetArrays, OwnedBundle, OwnedProvenance};
use monitor_core::bundle::{self, Bundle, BundleError};
use monitor_core::{Geometry, RobotId};

pub const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/tiny.mfnl");

fn net(weights: [[i8; 4]; 2], bias: [i32; 3], scales: [f32; 2]) -> NetArrays {
    let [w0, w1] = weights;
    let hidden = LayerArrays::new((2, 2), &w0, &bias[..2], &scales, 1.0, Some(0.5)).unwrap();
    let out = LayerArrays::new((2, 1), &w1[..2], &bias[2..], &[0.01], 0.5, None).unwrap();
    NetArrays(vec![hidden, out])
}

pub fn tiny_arrays() -> ModelArrays {
    let mut arrays = ModelArrays {
        lyapunov: net([[1, -1, 2, 3], [4, 5, 0, 0]], [0, 7, -3], [0.5, 0.25]),
        policy: net([[-2, 1, 1, -2], [6, -6, 0, 0]], [1, -1, 0], [0.125, 0.125]),
        inv_step: Vec::new(),
        keys: Vec::new(),
        radii: Vec::new(),
        geometry: Geometry {
            robot_radius: 0.1,
            hazard_radius: 0.15,
            safety_margin: 0.0,
            goal_tolerance: 0.1,
            workspace_bound: 2.0,
        },
        v_error_bound: 0.01,
        lyapunov_form: Default::default(),
    };
    arrays.set_inv_step(&[100.0, 100.0]);
    arrays.set_table(&[0.1, 0.2, 0.4], &[0.05, 0.25, 0.5]);
    arrays
}

pub fn tiny() -> OwnedBundle {
    let provenance = OwnedProvenance {
        seed: 42,
        commit: "0123456789abcdef0123456789abcdef01234567".into(),
        steps: 1000,
        created_by: "model-bundle golden test".into(),
    };
    OwnedBundle::new(RobotId::Sweeping, &["goal.x", "goal.y"], provenance, tiny_arrays())
}

/// Frames a body the way the encoder does, without its checks.
pub fn seal_view(view: &Bundle<'_>) -> Vec<u8> {
    let mut bytes = postcard::to_extend(view, bundle::HEADER.to_vec()).unwrap();
    bytes.extend(bundle::checksum(&bytes).to_le_bytes());
    bytes
}

/// Rewrites the CRC of a file whose body was edited.
pub fn reseal(bytes: &mut [u8]) {
    let n = bytes.len() - bundle::CRC_LEN;
    let crc = bundle::checksum(&bytes[..n]).to_le_bytes();
    bytes[n..].copy_from_slice(&crc);
}

/// Decodes with model-bundle, checking that a rejection names the length.
pub fn decode(bytes: &[u8]) -> Result<OwnedBundle, BundleError> {
    OwnedBundle::decode(bytes).map_err(|e| {
        assert_eq!(e.len, bytes.len());
        e.source
    })
}

/// Calls `f(bit, file)` with every single-bit flip of `bytes`, one at a time.
pub fn for_each_bit_flip(bytes: &[u8], mut f: impl FnMut(usize, &[u8])) {
    let mut flipped = bytes.to_vec();
    for bit in 0..bytes.len() * 8 {
        let mask = 1 << (bit % 8);
        flipped[bit / 8] ^= mask;
        f(bit, &flipped);
        flipped[bit / 8] ^= mask;
    }
}

/// Calls `f(len, prefix)` with every proper prefix of `bytes`, the empty one too.
pub fn for_each_truncation(bytes: &[u8], mut f: impl FnMut(usize, &[u8])) {
    for len in 0..bytes.len() {
        f(len, &bytes[..len]);
    }
}

/// The variant of a rejection, without its payload: `BadCrc`,
/// `Model(RadiiNotMonotone)`, `ShapeMismatch(Policy)`.
pub fn kind(e: &BundleError) -> String {
    fn variant(debug: String) -> String {
        debug.split(['(', ' ', '{']).next().unwrap_or_default().to_owned()
    }
    match e {
        BundleError::Model(m) => format!("Model({})", variant(format!("{m:?}"))),
        BundleError::ShapeMismatch(field) => format!("ShapeMismatch({field:?})"),
        other => variant(format!("{other:?}")),
    }
}
