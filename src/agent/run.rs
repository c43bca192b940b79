//! A run directory: the resolved configuration, checkpoints (written atomically),
//! metrics and the final evaluation; and loading a trained model back from it.

use std::path::{Path, PathBuf};

use anyhow::Context;
use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

use super::batch::InputSpec;
use super::config::TrainConfig;
use super::greedy::GreedyRule;
use super::network::QNetwork;
use super::policy::Policy;
use crate::scenario::{FeatureConfig, Scenario};

// Atomic files are the library's, not only the agent's (recordings, reports); their
// old home still names them.
pub use crate::files::{PARTIAL_SUFFIX, write_atomic};
pub(crate) use crate::files::{read_toml_if_present, sync_folder, write_synced};

pub const CONFIG_FILE: &str = "config.toml";
pub const MODEL_FILE: &str = "model.bpk";
/// The target network at the checkpoint: it values the greedy choices of the model.
pub const TARGET_FILE: &str = "target.bpk";
pub const CHECKPOINT_FILE: &str = "checkpoint.toml";
pub const METRICS_FILE: &str = "metrics.csv";
pub const EVAL_FILE: &str = "eval.json";
/// Every validation of the run (a run with validation on).
pub const VALIDATION_FILE: &str = "validation.json";
/// A finished validated run's last networks (`model.bpk` and `target.bpk` hold the
/// best-validated pair, which may be earlier ones).
pub const LAST_MODEL_FILE: &str = "last-model.bpk";
pub const LAST_TARGET_FILE: &str = "last-target.bpk";
pub const LOCK_FILE: &str = "train.lock";
/// A run of several learners ([`super::learners`]): their seeds, then the choice.
pub const LEARNERS_FILE: &str = "learners.toml";

/// Locks `dir` for the training process that holds the returned file (the OS lets go when
/// the process ends, killed or not): two processes in one run directory would interleave
/// their checkpoints and metrics.
pub fn lock_run_dir(dir: &Path) -> anyhow::Result<std::fs::File> {
    let path = dir.join(LOCK_FILE);
    let file = std::fs::File::options()
        .create(true)
        .write(true)
        .truncate(false)
        .open(&path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => anyhow::bail!(
            "{}: another process is training in this run directory",
            dir.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("cannot lock {}", path.display()))
        }
    }
}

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

impl RunConfig {
    /// A run of `scenarios` (as given: names or files) observed with `features`.
    pub fn new(
        scenarios: Vec<String>,
        features: FeatureConfig,
        steps: u64,
        seed: u64,
        preset: String,
        init_from: Option<PathBuf>,
        train: TrainConfig,
    ) -> Self {
        Self {
            scenarios,
            steps,
            seed,
            preset,
            init_from,
            channels: crate::env::channels(&features),
            features,
            train,
        }
    }
}

/// Where the last checkpoint stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointInfo {
    pub env_steps: u64,
    pub episodes: u64,
    pub finished: bool,
    /// The folder holding what `train --resume` continues from (none once finished, and
    /// in runs written before resuming existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume: Option<String>,
    /// The env step of the validation whose networks `model.bpk` holds, once a validated
    /// run is finished (none: its last networks).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_env_step: Option<u64>,
}

/// The run directory's checkpoint record; `None` before the first checkpoint.
pub fn read_checkpoint(dir: &Path) -> anyhow::Result<Option<CheckpointInfo>> {
    read_toml_if_present(&dir.join(CHECKPOINT_FILE), "checkpoint record")
}

/// Creates the run directory `dir` for a new run of `run`, locked: its `config.toml`, and
/// its `metrics.csv` opened to write.
pub(crate) fn start_run_dir(
    dir: &Path,
    run: &RunConfig,
) -> anyhow::Result<(csv::Writer<std::fs::File>, std::fs::File)> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let lock = lock_run_dir(dir)?;
    write_atomic(&dir.join(CONFIG_FILE), toml::to_string(run)?.as_bytes())?;
    let path = dir.join(METRICS_FILE);
    let metrics = csv::Writer::from_path(&path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok((metrics, lock))
}

pub(crate) fn read(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

pub fn network_bytes(network: &QNetwork) -> anyhow::Result<Vec<u8>> {
    Ok(network
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| anyhow::anyhow!("cannot serialise the network: {e:?}"))?
        .to_vec())
}

/// The model and its target network, then the checkpoint record (last, so that it never
/// names a step whose networks are not on disk).
pub fn save_checkpoint(
    dir: &Path,
    network: &QNetwork,
    target: &QNetwork,
    info: &CheckpointInfo,
) -> anyhow::Result<()> {
    write_atomic(&dir.join(MODEL_FILE), &network_bytes(network)?)?;
    write_atomic(&dir.join(TARGET_FILE), &network_bytes(target)?)?;
    write_atomic(
        &dir.join(CHECKPOINT_FILE),
        toml::to_string(info)?.as_bytes(),
    )
}

pub fn load_network(path: &Path, network: QNetwork) -> anyhow::Result<QNetwork> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(read(path)?))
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
    /// Its target network, when the run saved one (runs before it did, did not).
    pub target: Option<QNetwork>,
}

/// Which of a run's networks to load.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Networks {
    /// What the run delivers (`model.bpk`): the best-validated networks, else the last.
    #[default]
    Delivered,
    /// A validated run's last networks.
    Last,
}

impl Model {
    /// The networks the run delivers.
    pub fn load(dir: &Path, device: &Device) -> anyhow::Result<Self> {
        Self::load_networks(dir, Networks::Delivered, device)
    }

    pub fn load_networks(dir: &Path, which: Networks, device: &Device) -> anyhow::Result<Self> {
        let run = read_run_config(dir)?;
        let fresh = || QNetwork::new(&run.train.network, run.channels, device, 0);
        let (model_file, target_file) = match which {
            Networks::Delivered => (MODEL_FILE, TARGET_FILE),
            Networks::Last => (LAST_MODEL_FILE, LAST_TARGET_FILE),
        };
        let model_path = dir.join(model_file);
        anyhow::ensure!(
            which == Networks::Delivered || model_path.exists(),
            "{}: no last networks apart from the model (the run is unfinished or was \
             not validated)",
            dir.display()
        );
        let network = load_network(&model_path, fresh())?;
        let target_path = dir.join(target_file);
        let target = match target_path.exists() {
            true => Some(load_network(&target_path, fresh())?),
            false => None,
        };
        Ok(Self {
            run,
            network,
            target,
        })
    }

    /// The scenario as this model plays it: observed with the feature layers it was
    /// trained on, at its network's screen size (so a model trained on one unit type
    /// plays another's scenarios as it would its own).
    pub fn adapt(&self, scenario: &Scenario) -> Scenario {
        let mut scenario = self.run.train.network.observe(scenario);
        scenario.features = self.run.features.clone();
        scenario
    }

    /// The greedy policy, with the target network valuing its choices as in training.
    pub fn policy(&self, scenario: &Scenario) -> Policy {
        let network = &self.run.train.network;
        Policy::new(
            &self.network,
            self.target.as_ref(),
            InputSpec::new(scenario.features.clone(), network),
            GreedyRule::new(
                self.run.train.learning.selection,
                network.screen_heads,
                network.screen_size as usize,
            ),
        )
    }
}

/// Where a new run is written: `out` if it holds no run yet, else (no `out`)
/// `runs/<scenarios>-<preset>-seed<seed>`, numbered `-2`, `-3`, ... if taken.
pub fn new_run_dir(
    out: Option<&Path>,
    scenarios: &[String],
    preset: &str,
    seed: u64,
) -> anyhow::Result<PathBuf> {
    if let Some(out) = out {
        anyhow::ensure!(
            !out.join(CONFIG_FILE).exists() && !out.join(LEARNERS_FILE).exists(),
            "{} already holds a run; choose another --out, or continue it with \
             `skirmish train --resume {}`",
            out.display(),
            out.display()
        );
        return Ok(out.to_path_buf());
    }
    let base = format!("runs/{}-{preset}-seed{seed}", scenarios.join("+"));
    Ok((1..)
        .map(|n| match n {
            1 => PathBuf::from(&base),
            n => PathBuf::from(format!("{base}-{n}")),
        })
        .find(|p| !p.exists())
        .expect("a free name"))
}
