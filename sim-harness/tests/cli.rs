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
