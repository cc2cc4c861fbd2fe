//! `certify --what-if-bound` writes uncertified bundles, so it refuses every
//! path that the shipped models and their reports live at, before any work.

use std::process::Command;

fn certify(args: &[&str]) -> (bool, String) {
    let mut all = vec!["--robot", "sweeping", "--analytic"];
    all.extend_from_slice(args);
    let out = Command::new(env!("CARGO_BIN_EXE_certify")).args(&all).output().expect("runs");
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_what_if_bound_never_lands_where_the_shipped_models_are() {
    let repo = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let tmp = std::env::temp_dir().join("certify-cli-what-if");
    let tmp = tmp.to_str().expect("utf-8");
    let shipped_out = format!("{repo}/models/what-if.mfnl");
    let shipped_report = format!("{repo}/results/certify-sweeping");
    let cases: &[(&[&str], &str)] = &[
        (&["--what-if-bound", "0.001"], "needs --report"),
        (&["--what-if-bound", "NaN", "--report", tmp], "finite and non-negative"),
        (&["--what-if-bound=-1", "--report", tmp], "finite and non-negative"),
        (&["--what-if-bound", "inf", "--report", tmp], "finite and non-negative"),
        (&["--what-if-bound", "0.001", "--report", tmp, "--out", &shipped_out], "not into"),
        (&["--what-if-bound", "0.001", "--report", &shipped_report], "certified report"),
        (&["--what-if-bound", "0.001", "--bound-factor", "2", "--report", tmp], "cannot be used"),
    ];
    for (args, message) in cases {
        let (ok, err) = certify(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(message), "{args:?}: {err}");
    }
    assert!(!std::path::Path::new(&shipped_out).exists());
}
