//! Every training configuration the results name still loads, and so does the config each
//! shipped model's provenance carries (they predate the `[ppo]` table).

use std::path::{Path, PathBuf};

use host_trainer::artifact::Artifact;
use host_trainer::config::{Algo, TrainConfig};
use host_trainer::learner::Learner;
use host_trainer::ppo::PpoConfig;
use host_trainer::train::Trainer;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn tomls(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn results_configs_load() {
    let files: Vec<PathBuf> = [repo().join("results"), repo().join("results/e2e")]
        .iter()
        .flat_map(|d| tomls(d))
        .collect();
    assert!(files.len() >= 8, "{files:?}");
    for path in &files {
        let c = TrainConfig::from_toml_file(path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.ppo, PpoConfig::default(), "{}", path.display());
    }
}

#[test]
fn shipped_provenance_configs_load() {
    let dir = repo().join("models/trained");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let model = entry.unwrap().path();
        if !model.join("provenance.json").exists() {
            continue;
        }
        let art = Artifact::load(&model).unwrap_or_else(|e| panic!("{e}"));
        let c: TrainConfig = toml::from_str(&art.provenance.config)
            .unwrap_or_else(|e| panic!("{}: {e}", model.display()));
        c.validate().unwrap();
        seen += 1;
    }
    assert!(seen >= 1, "no model in {}", dir.display());
}

#[test]
fn a_ppo_table_overrides_its_defaults_and_picks_the_learner() {
    let dir = std::env::temp_dir().join(format!("ht-ppo-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ppo.toml");
    std::fs::write(&path, "robot = \"sweeping\"\nalgo = \"ppo\"\n[ppo]\nepochs = 4\n").unwrap();
    let c = TrainConfig::from_toml_file(&path).unwrap();
    assert_eq!(c.algo, Algo::Ppo);
    assert_eq!(c.ppo, PpoConfig { epochs: 4, ..PpoConfig::default() });
    assert!(matches!(Learner::new(c.clone()).unwrap(), Learner::Ppo(_)));
    let err = Trainer::new(c).unwrap_err();
    assert!(err.to_string().contains("ppo"), "{err}");

    std::fs::write(&path, "robot = \"sweeping\"\nalgo = \"ppo\"\n[ppo]\nepoch = 4\n").unwrap();
    assert!(TrainConfig::from_toml_file(&path).is_err(), "a misspelt PPO field is an error");
    std::fs::write(&path, "robot = \"sweeping\"\nalgo = \"ppo\"\n[ppo]\nclip = 1.5\n").unwrap();
    assert!(TrainConfig::from_toml_file(&path).is_err(), "clip out of range");
}
