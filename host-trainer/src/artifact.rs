//! The trained model as the quantization and radius-table step reads it:
//! `models/trained/<robot>/{policy,v,obs_box,provenance}.json`.
//!
//! The networks are float [`Mlp`]s on raw observations: input scaling folded into the first
//! layer, `V(s_o) = 0` folded into V's last bias. The policy is `[obs, h, h, act]` with ReLU
//! hidden layers and tanh outputs; V is a [`VFunction`], a `[obs, h, h, 1]` network with a
//! linear output and the form that makes V of it (`v.json` without a form: the output as it is).

use std::path::Path;

use serde::{Deserialize, Serialize};
use sim_harness::robot::RobotKind;

use crate::error::{Result, TrainError};
use crate::evaluate::{LyapunovQuality, ObsBox, ReachSummary};
use crate::nn::Mlp;
use crate::v_function::VFunction;

/// Where a model came from and what it measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The robot.
    pub robot: RobotKind,
    /// `colearn`, `td3`, `ppo` or `postlearn`.
    pub algo: String,
    /// Seed of the run.
    pub seed: u64,
    /// Environment steps trained (post-learn: V updates).
    pub steps: usize,
    /// `git rev-parse HEAD` when the model was written.
    pub git_commit: String,
    /// The raw sink observation `s_o`.
    pub sink: Vec<f32>,
    /// `|V(s_o)|` of `v.json` as saved; `None` for a controller without V (plain TD3, PPO), which
    /// JSON writes as `null`.
    pub abs_v_sink: Option<f64>,
    /// Control quality measured at export.
    pub reach: Option<ReachSummary>,
    /// Lyapunov quality measured at export.
    pub lyapunov: Option<LyapunovQuality>,
    /// The full training configuration, TOML.
    pub config: String,
}

/// A saved model.
#[derive(Debug, Clone, PartialEq)]
pub struct Artifact {
    /// The policy.
    pub policy: Mlp,
    /// V (absent for plain TD3 and PPO).
    pub v: Option<VFunction>,
    /// Visited-observation statistics.
    pub obs_box: ObsBox,
    /// Provenance.
    pub provenance: Provenance,
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string(value).map_err(|e| TrainError::json(path, e))?;
    std::fs::write(path, text).map_err(|e| TrainError::io(path, e))
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| TrainError::json(path, e))
}

/// Reads one network file.
///
/// # Errors
/// I/O or JSON errors naming the file, [`TrainError::Mismatch`] if its shapes are inconsistent.
pub fn read_mlp(path: &Path) -> Result<Mlp> {
    let net: Mlp = read_json(path)?;
    check_shape(path, &net)?;
    Ok(net)
}

fn check_shape(path: &Path, net: &Mlp) -> Result<()> {
    net.validate().map_err(|e| TrainError::Mismatch {
        what: format!("{}: network shape", path.display()),
        expected: "consistent layers".into(),
        got: e.to_string(),
    })
}

/// Reads a V file (a network, with its form if it has one).
///
/// # Errors
/// As [`read_mlp`].
pub fn read_v(path: &Path) -> Result<VFunction> {
    let v: VFunction = read_json(path)?;
    check_shape(path, &v.net)?;
    v.form.validate().map_err(|e| TrainError::Mismatch {
        what: format!("{}: the form of V", path.display()),
        expected: "a finite positive cone slope".into(),
        got: format!("{:?}: {e}", v.form),
    })?;
    Ok(v)
}

impl Artifact {
    /// Writes the files into `dir` (created if missing).
    ///
    /// # Errors
    /// I/O or JSON errors naming the file.
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
        write_json(&dir.join("policy.json"), &self.policy)?;
        if let Some(v) = &self.v {
            write_json(&dir.join("v.json"), v)?;
        }
        write_json(&dir.join("obs_box.json"), &self.obs_box)?;
        let text =
            serde_json::to_string_pretty(&self.provenance).map_err(|e| TrainError::json(dir, e))?;
        let path = dir.join("provenance.json");
        std::fs::write(&path, text).map_err(|e| TrainError::io(&path, e))
    }

    /// Reads the files of `dir`; `v.json` is optional.
    ///
    /// # Errors
    /// I/O, JSON or shape errors naming the file.
    pub fn load(dir: &Path) -> Result<Artifact> {
        let v_path = dir.join("v.json");
        Ok(Artifact {
            policy: read_mlp(&dir.join("policy.json"))?,
            v: if v_path.exists() { Some(read_v(&v_path)?) } else { None },
            obs_box: read_json(&dir.join("obs_box.json"))?,
            provenance: read_json(&dir.join("provenance.json"))?,
        })
    }
}

/// The current commit, or `unknown` outside a git checkout.
pub fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(|| "unknown".into(), |o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
}
