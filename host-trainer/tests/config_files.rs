//! Every training configuration the results name still loads, and so does the config each
//! shipped model's provenance carries (they predate the `[ppo]` table).

use std::path::{Path, PathBuf};

use host_trainer::artifact::Artifact;
use host_trainer::config::TrainConfig;
use host_trainer::ppo::PpoConfig;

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
