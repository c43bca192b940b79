//! A run directory: the resolved configuration, checkpoints (written atomically),
//! metrics and the final evaluation; and loading a trained model back from it.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

use super::config::TrainConfig;
use super::network::QNetwork;
use super::policy::{InputSpec, Policy};
use crate::scenario::{FeatureConfig, Scenario};

pub const CONFIG_FILE: &str = "config.toml";
pub const MODEL_FILE: &str = "model.bpk";
pub const CHECKPOINT_FILE: &str = "checkpoint.toml";
pub const METRICS_FILE: &str = "metrics.csv";
pub const EVAL_FILE: &str = "eval.json";

/// Everything that determines a run: with it, the run can be repeated exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Scenario names or files, as given.
    pub scenarios: Vec<String>,
    pub steps: u64,
    pub seed: u64,
    pub preset: String,
    pub init_from: Option<PathBuf>,
    /// Network input channels and the feature configuration that produces them.
    pub channels: usize,
    pub features: FeatureConfig,
    pub train: TrainConfig,
}

/// Where the last checkpoint stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointInfo {
    pub env_steps: u64,
    pub episodes: u64,
    pub finished: bool,
}

/// Writes `bytes` to `path` so that readers see the old file or the new one, never a
/// part: a temporary file in the same folder, flushed to disk, then renamed over.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let folder = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().context("a file name")?.to_string_lossy();
    let temporary = folder.join(format!(".{name}.partial"));
    let mut file = std::fs::File::create(&temporary)
        .with_context(|| format!("cannot write {}", temporary.display()))?;
    file.write_all(bytes)?;
    file.sync_all()?;
    drop(file);
    std::fs::rename(&temporary, path)
        .with_context(|| format!("cannot replace {}", path.display()))?;
    if let Ok(dir) = std::fs::File::open(folder) {
        // Persist the rename itself; not every filesystem supports syncing a folder.
        let _ = dir.sync_all();
    }
    Ok(())
}

pub fn save_checkpoint(
    dir: &Path,
    network: &QNetwork,
    info: &CheckpointInfo,
) -> anyhow::Result<()> {
    let bytes = network
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| anyhow::anyhow!("cannot serialise the network: {e:?}"))?;
    write_atomic(&dir.join(MODEL_FILE), &bytes)?;
    write_atomic(
        &dir.join(CHECKPOINT_FILE),
        toml::to_string(info)?.as_bytes(),
    )
}

pub fn load_network(path: &Path, network: QNetwork) -> anyhow::Result<QNetwork> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes))
        .map_err(|e| anyhow::anyhow!("{}: not a model file: {e:?}", path.display()))?;
    network
        .try_load_record(record)
        .map_err(|e| anyhow::anyhow!("{}: does not fit this network: {e:?}", path.display()))
}

pub fn read_run_config(dir: &Path) -> anyhow::Result<RunConfig> {
    let path = dir.join(CONFIG_FILE);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{} is not a run directory (no {CONFIG_FILE})",
            dir.display()
        )
    })?;
    toml::from_str(&text)
        .with_context(|| format!("{}: malformed run configuration", path.display()))
}

/// A trained network with what it was trained on.
pub struct Model {
    pub run: RunConfig,
    pub network: QNetwork,
}

impl Model {
    pub fn load(dir: &Path, device: &Device) -> anyhow::Result<Self> {
        let run = read_run_config(dir)?;
        let fresh = QNetwork::new(&run.train.network, run.channels, device, 0);
        let network = load_network(&dir.join(MODEL_FILE), fresh)?;
        Ok(Self { run, network })
    }

    /// The scenario as this model sees it (its screen size), or why it cannot play it.
    pub fn adapt(&self, scenario: &Scenario) -> anyhow::Result<Scenario> {
        let channels = crate::env::channels(&scenario.features);
        anyhow::ensure!(
            channels == self.run.channels,
            "{}: the model takes {} input channels, this scenario's features give {}",
            scenario.name,
            self.run.channels,
            channels
        );
        Ok(self.run.train.network.observe(scenario))
    }

    pub fn policy(&self, scenario: &Scenario) -> Policy {
        Policy::new(
            &self.network,
            InputSpec {
                features: scenario.features.clone(),
                channels: self.run.channels,
                size: self.run.train.network.screen_size as usize,
            },
        )
    }
}
