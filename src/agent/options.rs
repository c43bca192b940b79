//! What a training run is given, and what follows from it alone: the network's input, a
//! fresh network, the learner, each new environment.

use std::path::PathBuf;

use burn::tensor::Device;

use super::batch::InputSpec;
use super::config::TrainConfig;
use super::learner::Learner;
use super::network::QNetwork;
use super::run::RunConfig;
use crate::env::{Env, env_seed};
use crate::scenario::Scenario;

pub struct TrainOptions {
    /// Scenarios as given on the command line (for the record) and as loaded.
    pub scenario_names: Vec<String>,
    pub scenarios: Vec<Scenario>,
    pub steps: u64,
    pub seed: u64,
    pub preset: String,
    pub config: TrainConfig,
    pub init_from: Option<PathBuf>,
    /// Run directory; `None` trains without writing anything (benchmarks).
    pub out: Option<PathBuf>,
    pub threads: usize,
    /// The training device, autodiff enabled.
    pub device: Device,
}

impl TrainOptions {
    /// Options that train `run` on `scenarios` (its scenarios loaded, which decide the
    /// feature layers), writing to `out` (`None`: nothing written), with `threads` worker
    /// threads, on `device` (autodiff enabled).
    pub fn new(
        run: &RunConfig,
        scenarios: Vec<Scenario>,
        out: Option<PathBuf>,
        threads: usize,
        device: Device,
    ) -> Self {
        Self {
            scenario_names: run.scenarios.clone(),
            scenarios,
            steps: run.steps,
            seed: run.seed,
            preset: run.preset.clone(),
            config: run.train.clone(),
            init_from: run.init_from.clone(),
            out,
            threads,
            device,
        }
    }

    /// Each training scenario's hash as resolved (unit statistics included): what tells
    /// a resume that a scenario file changed since the run started.
    pub fn scenario_hashes(&self) -> Vec<String> {
        self.scenarios
            .iter()
            .map(crate::recording::scenario_hash)
            .collect()
    }

    /// What the run directory's `config.toml` records for these options (at least one
    /// scenario needed).
    pub fn run_config(&self) -> RunConfig {
        RunConfig::new(
            self.scenario_names.clone(),
            self.scenarios[0].features.clone(),
            self.steps,
            self.seed,
            self.preset.clone(),
            self.init_from.clone(),
            self.config.clone(),
        )
    }

    /// The network's input, or why these options cannot train.
    pub(super) fn input(&self) -> anyhow::Result<InputSpec> {
        anyhow::ensure!(!self.scenarios.is_empty(), "no scenario to train on");
        self.config
            .check()
            .map_err(|(field, message)| anyhow::anyhow!("configuration: {field}: {message}"))?;
        let features = self.scenarios[0].features.clone();
        for s in &self.scenarios {
            anyhow::ensure!(
                s.features == features,
                "{} and {} have different feature layers; one network cannot take both",
                self.scenarios[0].name,
                s.name
            );
        }
        Ok(InputSpec::new(features, &self.config.network))
    }

    /// The network a run starts from, its weights drawn from the run's seed (a resumed run
    /// loads its checkpoint into one).
    pub(super) fn fresh_network(&self, input: &InputSpec) -> QNetwork {
        QNetwork::new(
            &self.config.network,
            input.channels,
            &self.device,
            self.seed,
        )
    }

    pub(super) fn learner(&self, online: QNetwork, input: &InputSpec) -> Learner {
        Learner::new(
            online,
            self.config.learning.clone(),
            self.config.network.screen_heads,
            self.device.clone(),
            input.clone(),
        )
    }

    /// A new environment on scenario `scenario`; `made` counts the envs made so far, so
    /// that each gets a seed of its own.
    pub(super) fn make_env(&self, scenario: usize, made: &mut u64) -> Env {
        let scenario = self.config.network.observe(&self.scenarios[scenario]);
        *made += 1;
        Env::new(scenario, env_seed(self.seed, *made - 1))
    }
}
