//! The command-line tool rejects bad input with a clear message and a non-zero exit.

use std::process::Command;

fn run(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-harness")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_arguments_fail_clearly() {
    let (ok, err) = run(&["eval", "--robot", "rover"]);
    assert!(!ok);
    assert!(err.contains("unknown robot"), "{err}");
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--level", "4"]);
    assert!(!ok);
    assert!(err.contains("level"), "{err}");
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--dropout", "2"]);
    assert!(!ok);
    assert!(err.contains("dropout"), "{err}");
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--map", "/nonexistent/map.toml"]);
    assert!(!ok);
    assert!(err.contains("/nonexistent/map.toml"), "{err}");
    let point_map = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/narrow_corridor.toml");
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--map", point_map]);
    assert!(!ok);
    assert!(err.contains("is for the point robot"), "{err}");
    let (ok, err) = run(&["plot", "--trace", "/nonexistent/trace.jsonl", "--out", "x.svg"]);
    assert!(!ok);
    assert!(err.contains("/nonexistent/trace.jsonl"), "{err}");
}

#[test]
fn bad_fault_values_fail_clearly() {
    let cases: &[(&[&str], &str)] = &[
        (&["--position-noise", "-0.1"], "finite and non-negative"),
        (&["--sensor-noise", "NaN"], "NaN is not allowed"),
        (&["--sensor-noise", "inf"], "finite and non-negative"),
        (&["--dropout", "nan"], "NaN is not allowed"),
        (&["--dropout", "-0.5"], "[0, 1]"),
        (&["--saturation", "0"], "(0, 1]"),
        (&["--saturation", "1.5"], "(0, 1]"),
        (&["--saturation", "NaN"], "NaN is not allowed"),
        (&["--dropout-mode", "zero"], "invalid value 'zero'"),
        (&["--delay", "-1"], "--delay"),
        (&["--position-offset", "0.1"], "expected X,Y"),
        (&["--position-offset", "0.1,nan"], "NaN is not allowed"),
        (&["--position-offset", "0.1,inf"], "must be finite"),
        (&["--stuck-sensor", "position"], "--stuck-at"),
        (&["--v-rise-bounds", "-1"], "non-negative"),
        (&["--no-checks", "--v-rise-bounds", "4"], "cannot be used with"),
        (&["--no-checks", "--frozen-steps", "3"], "cannot be used with"),
        (&["--frozen-steps", "-1"], "--frozen-steps"),
        (&["--safety-margin", "-0.1"], "finite and non-negative"),
        (&["--safety-margin", "inf"], "finite and non-negative"),
        (&["--planner-room", "-0.3"], "finite and non-negative"),
        (&["--planner-room", "NaN"], "NaN is not allowed"),
    ];
    for (flags, message) in cases {
        let mut args = vec!["eval", "--robot", "sweeping", "--episodes", "1"];
        args.extend_from_slice(flags);
        let (ok, err) = run(&args);
        assert!(!ok, "{flags:?} was accepted");
        assert!(err.contains(message), "{flags:?}: {err}");
    }
    // Good values run: a negative offset, NaN frames, a stuck sensor, a delay.
    let (ok, err) = run(&[
        "eval",
        "--robot",
        "sweeping",
        "--episodes",
        "1",
        "--position-offset",
        "-0.01,0.02",
        "--dropout",
        "0.1",
        "--dropout-mode",
        "nan",
        "--stuck-at",
        "50",
        "--delay",
        "2",
        "--saturation",
        "0.5",
        "--v-rise-bounds",
        "inf",
    ]);
    assert!(ok, "{err}");
}

#[test]
fn model_files_are_checked_before_any_episode() {
    let sweeping = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/sweeping.mfnl");
    let (ok, err) = run(&["eval", "--robot", "point", "--model", sweeping]);
    assert!(!ok);
    assert!(err.contains("is for the sweeping robot, not point"), "{err}");
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--model", "/nonexistent/m.mfnl"]);
    assert!(!ok);
    assert!(err.contains("/nonexistent/m.mfnl"), "{err}");
    let mut bytes = std::fs::read(sweeping).unwrap();
    bytes[40] ^= 0x10;
    let corrupted = std::env::temp_dir().join("sim-harness-cli-corrupted.mfnl");
    std::fs::write(&corrupted, bytes).unwrap();
    let (ok, err) = run(&["eval", "--robot", "sweeping", "--model", corrupted.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.to_lowercase().contains("crc"), "{err}");
}

#[test]
fn eval_writes_csv_and_a_trace_that_plots() {
    let dir = std::env::temp_dir().join(format!("sim-harness-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, trace, svg) = (dir.join("e.csv"), dir.join("t.jsonl"), dir.join("p.svg"));
    let (ok, err) = run(&[
        "eval",
        "--robot",
        "sweeping",
        "--episodes",
        "2",
        "--seed",
        "3",
        "--csv",
        csv.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 3);
    let (ok, err) =
        run(&["plot", "--trace", trace.to_str().unwrap(), "--out", svg.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let (ok, err) = run(&[
        "plot",
        "--trace",
        trace.to_str().unwrap(),
        "--episode",
        "9",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("no episode 9"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_hand_built_map_runs_every_episode() {
    let map = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/narrow_corridor_sweeping.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_sim-harness"))
        .args(["eval", "--robot", "sweeping", "--map", map, "--level", "2", "--episodes", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    // Row: robot, level, episodes, seed, safety violation, reach rate, …
    let row: Vec<&str> = table.lines().last().unwrap().split('|').map(str::trim).collect();
    assert_eq!(row[5], "0.00", "{table}");
    assert_eq!(row[6], "1.00", "{table}");
}
