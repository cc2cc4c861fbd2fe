//! Bundles for the codegen tests: the golden tiny one and a point-sized one.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use model_bundle::{LayerArrays, ModelArrays, NetArrays, OwnedBundle, OwnedProvenance};
use monitor_core::{Geometry, RobotId};

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_owned()
}

pub fn tiny() -> OwnedBundle {
    OwnedBundle::read(workspace().join("bundle/tests/golden/tiny.mfnl")).unwrap()
}

/// A small linear congruential generator: the data never depends on a crate's RNG.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn int(&mut self, lo: i32, hi: i32) -> i32 {
        lo + (self.next() % (hi - lo + 1) as u32) as i32
    }
}

fn net(widths: &[usize], rng: &mut Lcg) -> NetArrays {
    let mut layers = Vec::new();
    for (i, pair) in widths.windows(2).enumerate() {
        let (n, m) = (pair[0], pair[1]);
        let w: Vec<i8> = (0..n * m).map(|_| rng.int(-127, 127) as i8).collect();
        let b: Vec<i32> = (0..m).map(|_| rng.int(-2000, 2000)).collect();
        let s: Vec<f32> = (0..m).map(|_| (rng.int(50, 150) as f32) / 12_700.0).collect();
        let hidden = i + 2 < widths.len();
        let s_in = if i == 0 { 1.0 } else { 0.75 };
        layers.push(LayerArrays::new((n, m), &w, &b, &s, s_in, hidden.then_some(0.75)).unwrap());
    }
    NetArrays(layers)
}

/// The point robot's shapes with seeded weights: V 14→64→64→1, policy 14→64→64→2.
pub fn point_like() -> OwnedBundle {
    let mut rng = Lcg(7);
    let mut arrays = ModelArrays {
        lyapunov: net(&[14, 64, 64, 1], &mut rng),
        policy: net(&[14, 64, 64, 2], &mut rng),
        inv_step: Vec::new(),
        keys: Vec::new(),
        radii: Vec::new(),
        geometry: Geometry {
            robot_radius: 0.3,
            hazard_radius: 0.2,
            safety_margin: 0.0,
            goal_tolerance: 0.3,
            workspace_bound: 9.0,
        },
        v_error_bound: 0.0625,
        lyapunov_form: Default::default(),
    };
    let mut inv_step = vec![12.5f32; 2];
    inv_step.extend([10.0f32; 12]);
    arrays.set_inv_step(&inv_step);
    let keys: Vec<f32> = (0..10).map(|i| 0.1 * i as f32).collect();
    let radii: Vec<f32> = (0..10).map(|i| 0.05 + 0.1 * i as f32).collect();
    arrays.set_table(&keys, &radii);
    let names = [
        "goal.x",
        "goal.y",
        "accelerometer.x",
        "accelerometer.y",
        "accelerometer.z",
        "gyro.x",
        "gyro.y",
        "gyro.z",
        "magnetometer.x",
        "magnetometer.y",
        "magnetometer.z",
        "velocimeter.x",
        "velocimeter.y",
        "velocimeter.z",
    ];
    let provenance = OwnedProvenance {
        seed: 3,
        commit: String::new(),
        steps: 200_000,
        created_by: "codegen tests, a point-sized model with seeded weights and no training".into(),
    };
    OwnedBundle::new(RobotId::Point, &names, provenance, arrays)
}

/// `rustfmt --check` on `source` under the workspace's rustfmt.toml, or
/// `None` when rustfmt is not installed.
pub fn rustfmt_check(source: &str, name: &str) -> Option<Result<(), String>> {
    let dir = std::env::temp_dir().join(format!("codegen-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(name);
    std::fs::write(&file, source).unwrap();
    let config = workspace().join("rustfmt.toml");
    let output = Command::new("rustfmt")
        .args(["--check", "--edition", "2024", "--config-path"])
        .arg(&config)
        .arg(&file)
        .output()
        .ok()?;
    std::fs::remove_file(&file).unwrap();
    Some(if output.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&output.stdout).into_owned())
    })
}
