//! The firmware decides bit for bit as the host does.
//!
//! The host replays the firmware's recorded scenario (the same source files,
//! included with `#[path]`) through monitor-core, the point scenes through the
//! shipped point model and then the sweeping scenes through the shipped
//! sweeping model, and must print exactly the lines of
//! `firmware/expected/replay.run`, the golden output of the QEMU run.
//! When `qemu-system-arm` is installed, the test also builds the firmware,
//! boots it on QEMU's `mps2-an386` (Cortex-M4F) and requires its decision
//! lines to equal the host's byte for byte; without QEMU that part is skipped
//! with a message (`firmware/ci.sh` installs it).
//!
//! Regenerate the golden file from a QEMU run with
//! `BLESS=1 cargo test --test firmware_bit_exact` (QEMU required).

#[allow(dead_code)]
#[path = "../models/point.rs"]
mod model;
#[allow(dead_code)]
#[path = "../firmware/src/scenario.rs"]
mod scenario;
#[allow(dead_code)]
#[path = "../firmware/src/generated/scenes.rs"]
mod scenes;
#[allow(dead_code)]
#[path = "../models/sweeping.rs"]
mod sweeping;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use monitor_core::{Alarms, FaultReason, Status, StepInput, StepOutput};
use scenario::{FwMonitor, Probe};

/// Runs the replay on the host, keeping every line and every output.
#[derive(Default)]
struct Host {
    text: Vec<u8>,
    outputs: Vec<StepOutput>,
}

impl Probe for Host {
    fn step(&mut self, monitor: &mut FwMonitor<'_>, input: &StepInput<'_>) -> StepOutput {
        let out = monitor.step(input);
        self.outputs.push(out);
        out
    }

    fn line(&mut self, line: &[u8]) {
        self.text.extend_from_slice(line);
    }
}

fn host_replay() -> Host {
    let mut host = Host::default();
    scenario::replay(&model::MODEL, scenes::SEARCH, &scenes::SCENES, &mut host);
    scenario::replay(
        &sweeping::MODEL,
        scenes::SWEEPING_SEARCH,
        &scenes::SWEEPING_SCENES,
        &mut host,
    );
    host
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn golden_path() -> PathBuf {
    root().join("firmware/expected/replay.run")
}

/// The lines of a QEMU run that are decisions (measurement lines start with `# `).
fn decision_lines(stdout: &[u8]) -> Vec<u8> {
    stdout
        .split_inclusive(|&b| b == b'\n')
        .filter(|l| !l.starts_with(b"# "))
        .flatten()
        .copied()
        .collect()
}

fn qemu_available() -> bool {
    Command::new("qemu-system-arm")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Builds the release firmware in `firmware/target` and returns the ELF.
fn build_firmware() -> PathBuf {
    let dir = root().join("firmware");
    let target_dir = dir.join("target");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "--quiet"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target_dir)
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("CARGO_BUILD_RUSTFLAGS")
        .status()
        .expect("cargo runs");
    assert!(status.success(), "the firmware does not build");
    target_dir.join("thumbv7em-none-eabihf/release/mfnlc-firmware")
}

/// Boots `elf` on QEMU; returns its stdout after a successful semihosting exit.
fn run_qemu(elf: &std::path::Path) -> Vec<u8> {
    let mut child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic"])
        .args(["-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .expect("qemu-system-arm starts");
    let stdout = child.stdout.take().expect("stdout");
    let reader = std::thread::spawn(move || {
        let mut stdout = stdout;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut bytes).map(|_| bytes)
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for qemu") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("QEMU did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let bytes = reader.join().expect("reader thread").expect("read qemu stdout");
    assert!(
        status.success(),
        "the firmware failed on QEMU ({status}):\n{}",
        String::from_utf8_lossy(&bytes)
    );
    bytes
}

fn first_difference(a: &[u8], b: &[u8]) -> String {
    let (a, b) = (String::from_utf8_lossy(a), String::from_utf8_lossy(b));
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  host: {x}\n  other: {y}", i + 1);
        }
    }
    format!("lengths differ: {} vs {} lines", a.lines().count(), b.lines().count())
}

#[test]
fn decisions_are_bit_exact_with_the_firmware() {
    let host = host_replay().text;
    let bless = std::env::var_os("BLESS").is_some();
    if qemu_available() {
        let qemu = decision_lines(&run_qemu(&build_firmware()));
        assert!(
            qemu == host,
            "QEMU and host decisions differ at {}",
            first_difference(&host, &qemu)
        );
        if bless {
            std::fs::write(golden_path(), &qemu).expect("write the golden file");
        }
    } else {
        assert!(!bless, "BLESS=1 needs qemu-system-arm: the golden file is the QEMU output");
        eprintln!(
            "SKIPPED the QEMU run: qemu-system-arm is not installed \
             (apt-get install qemu-system-arm, or run firmware/ci.sh); \
             comparing the host with the golden QEMU output only"
        );
    }
    let golden = std::fs::read(golden_path()).expect("firmware/expected/replay.run exists");
    assert!(
        golden == host,
        "host decisions differ from the golden QEMU output at {}; \
         if the change is intended, rerun `BLESS=1 cargo test --test firmware_bit_exact`",
        first_difference(&host, &golden)
    );
}

/// Every scene's name and step count, in the order of the replay.
fn scene_lengths() -> impl Iterator<Item = (&'static str, usize)> {
    let point = scenes::SCENES.iter().map(|s| (s.name, s.steps.len()));
    point.chain(scenes::SWEEPING_SCENES.iter().map(|s| (s.name, s.steps.len())))
}

fn outputs_of(host: &Host, scene: &str) -> Vec<StepOutput> {
    let mut at = 0;
    for (name, len) in scene_lengths() {
        if name == scene {
            return host.outputs[at..at + len].to_vec();
        }
        at += len;
    }
    panic!("no scene {scene}");
}

#[test]
fn scenario_covers_the_required_cases() {
    let host = host_replay();
    assert_eq!(host.outputs.len(), scene_lengths().map(|(_, len)| len).sum::<usize>());

    let faults = outputs_of(&host, "faults");
    let status: Vec<Status> = faults.iter().map(|o| o.decision.status).collect();
    assert_eq!(status[0], Status::Tracking);
    assert_eq!(status[1], Status::Fault(FaultReason::NonFiniteObservation));
    assert_eq!(status[2], Status::Fault(FaultReason::NonFinitePosition));
    assert_eq!(status[3], Status::Fault(FaultReason::NonFinitePosition));
    assert_eq!(status[4], Status::Fault(FaultReason::PositionOutOfRange));
    assert_eq!(status[5], Status::Fault(FaultReason::ObservationOutOfRange));
    assert_eq!(status[6], Status::Fault(FaultReason::NonFiniteObservation));
    assert_eq!(status[7], Status::Fault(FaultReason::NonFinitePosition));
    assert_eq!(status[8], Status::Tracking);
    assert_eq!(faults[8].telemetry.step, 2, "a fault changes no state");

    let hold = outputs_of(&host, "hold");
    for (k, out) in hold.iter().enumerate().skip(3).take(3) {
        assert_eq!(out.decision.status, Status::Hold, "hold:{k}");
        assert_eq!(out.telemetry.held_for, k as u32 - 2);
        assert_eq!(out.decision.sink, hold[2].decision.sink, "the held sink does not move");
        assert!(out.telemetry.candidates > 0);
    }
    assert_eq!(hold[6].decision.status, Status::Tracking);

    let track = outputs_of(&host, "track");
    assert!(track.iter().filter(|o| o.decision.status == Status::Tracking).count() > 10);
    assert_eq!(track.last().map(|o| o.decision.status), Some(Status::Reached));

    for (k, out) in outputs_of(&host, "worst").iter().enumerate() {
        let t = &out.telemetry;
        assert_eq!(out.decision.status, Status::Tracking, "worst:{k}");
        assert_eq!(
            (t.candidates, t.v_evaluations),
            (49, 49),
            "worst:{k} evaluates every candidate"
        );
        assert_eq!(t.hazard_tests, 49 * 128, "worst:{k} measures every hazard distance");
    }
    assert_eq!(scenes::SCENES[3].path.len(), scenario::MAX_WAYPOINTS);
    assert_eq!(scenes::SCENES[3].steps[0].hazards.len(), 128);
    let worst = outputs_of(&host, "worst");
    assert!(worst[1..].iter().all(|o| o.telemetry.v_held.is_finite()), "K + 1 evaluations");

    let sweeping_worst = outputs_of(&host, "sweeping_worst");
    let candidates = scenes::SWEEPING_SEARCH.candidates;
    assert_eq!(candidates, 20);
    for (k, out) in sweeping_worst.iter().enumerate() {
        let t = &out.telemetry;
        assert_eq!(out.decision.status, Status::Tracking, "sweeping_worst:{k}");
        assert_eq!((t.candidates, t.v_evaluations), (candidates, candidates), "sweeping_worst:{k}");
        assert_eq!(t.hazard_tests, u32::from(candidates) * 128, "sweeping_worst:{k}");
    }
    assert!(sweeping_worst[1..].iter().all(|o| o.telemetry.v_held.is_finite()));
    let scene = &scenes::SWEEPING_SCENES[0];
    assert_eq!((scene.name, scene.path.len()), ("sweeping_worst", scenario::MAX_WAYPOINTS));
    assert!(scene.steps.iter().all(|s| s.hazards.len() == 128));

    let sweeping_faults = outputs_of(&host, "sweeping_faults");
    let status: Vec<Status> = sweeping_faults.iter().map(|o| o.decision.status).collect();
    assert_eq!(status[0], Status::Tracking);
    assert_eq!(status[1], Status::Fault(FaultReason::NonFinitePosition));
    assert_eq!(status[2], Status::Fault(FaultReason::PositionOutOfRange));
    assert_eq!(status[3], Status::Tracking);
    assert_eq!(sweeping_faults[3].telemetry.step, 2, "a fault changes no state");

    let alarms = outputs_of(&host, "alarms");
    let flags: Vec<Alarms> = alarms.iter().map(|o| o.telemetry.alarms).collect();
    assert_eq!(alarms[0].decision.status, Status::Tracking);
    for k in [1, 2] {
        assert!(flags[k].contains(Alarms::OUTSIDE_CIRCLE), "alarms:{k} {:?}", alarms[k]);
    }
    assert_eq!(flags[4], Alarms::LYAPUNOV_RISE, "{:?}", alarms[4]);
    assert!(flags[5].contains(Alarms::LYAPUNOV_RISE), "{:?}", alarms[5]);
    for k in [0, 3, 6] {
        assert!(flags[k].is_empty(), "alarms:{k} {:?}", alarms[k]);
        assert_ne!(alarms[k].decision.status, Status::Hold, "alarms:{k} steers again");
    }
    for k in [1, 2, 4, 5] {
        let d = &alarms[k].decision;
        assert_eq!(d.status, Status::Hold, "alarms:{k}");
        assert!(d.action.as_slice().iter().all(|&a| a == 0.0), "alarms:{k} zero action");
        assert_eq!(d.sink, alarms[k - 1].decision.sink, "alarms:{k} keeps the sink");
        assert_eq!(alarms[k].telemetry.candidates, 0, "alarms:{k} searches nothing");
    }
    for scene in ["track", "hold"] {
        assert!(outputs_of(&host, scene).iter().all(|o| o.telemetry.alarms.is_empty()));
    }
}
