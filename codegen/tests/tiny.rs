//! The checked-in source of the golden tiny bundle compiles, equals the bundle
//! and is current.
//!
//! Regenerate with `cargo run -p codegen -- bundle/tests/golden/tiny.mfnl
//! --out codegen/tests/generated/tiny.rs`.

mod support;

mod generated {
    include!("generated/tiny.rs");
}

const COMMAND: &str = "codegen bundle/tests/golden/tiny.mfnl --out codegen/tests/generated/tiny.rs";

#[test]
fn generated_model_equals_the_bundle() {
    let bundle = support::tiny();
    let view = bundle.view();
    assert_eq!(generated::MODEL, view.model);
    assert_eq!(generated::PROVENANCE, view.provenance);
    assert_eq!(generated::OBSERVATION.join(","), view.observation.names);
    assert_eq!(generated::ROBOT, view.robot.name());
    generated::MODEL.validate().unwrap();
}

#[test]
fn generated_source_is_current() {
    let expected = codegen::rust_source(&support::tiny().view(), &codegen::Options::new(COMMAND));
    let path = support::workspace().join("codegen/tests/generated/tiny.rs");
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(current == expected, "stale: run `cargo run -p codegen -- {}`", &COMMAND[8..]);
}
