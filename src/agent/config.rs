//! Training configuration: named presets, overridable from a TOML file, written out in
//! full with every run so that the run can be repeated exactly.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::replay::PriorityConfig;
use crate::scenario::source::Source;
use crate::scenario::{AssetError, Scenario};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    pub network: NetworkConfig,
    pub learning: LearningConfig,
    pub replay: ReplayConfig,
    pub exploration: ExplorationConfig,
    /// Environments stepped together (their observations form one acting batch).
    pub envs: usize,
    /// Checkpoint every this many env steps (and at the end).
    pub checkpoint_every: u64,
    /// Greedy evaluation episodes per training scenario at the end of a run.
    pub eval_episodes: u32,
}

/// The reference architecture with every size a parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// The environment's screen is set to this size (S x S feature layers).
    pub screen_size: u32,
    /// Trunk blocks in order; each runs parallel convolutions (one per kernel size, all
    /// with `filters` filters) and concatenates them.
    pub trunk: Vec<ConvBlock>,
    /// Filters of the 3x3 convolution that starts the screen and screen2 branches.
    pub screen_filters: usize,
    /// Max-pool kernel (and stride) before the dense layers of value and function.
    pub pool: usize,
    /// Hidden dense layers of the value and function branches.
    pub dense: Vec<usize>,
    /// One screen head for every pointing function (the reference), or one each.
    #[serde(default)]
    pub screen_heads: ScreenHeads,
}

/// Whether select_rect's first corner, attack_screen and move_screen share one screen
/// head. Shared, a pixel's value mixes "attack here", "walk here without firing" and
/// "a rectangle corner here"; per function, each has its own head.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScreenHeads {
    #[default]
    Shared,
    PerFunction,
}

/// How the greedy action's function is chosen, when acting and for the target's a'_0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// The reference: argmax of the function head alone. The function head then values
    /// attack_screen at the pixels in the data, which while the policy never attacks are
    /// random ones: a fixed point at no_op.
    #[default]
    FunctionHead,
    /// Each function scored by the mean of its components' values at the greedy
    /// indices (the average the default target takes), the indices chosen by the acting
    /// network and valued by the target network, as double DQN does, so that the
    /// maximum over many noisy pixels does not favour the functions with most components.
    Joint,
}

impl NetworkConfig {
    /// The scenario as this network sees it: its screen at the network's input size.
    pub fn observe(&self, scenario: &Scenario) -> Scenario {
        let mut scenario = scenario.clone();
        scenario.screen_size = self.screen_size;
        scenario
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvBlock {
    pub filters: usize,
    pub kernels: Vec<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum LossFormula {
    /// y = r + gamma * mean of the next action's used components' target values;
    /// loss = sum over used components of Huber(w (y - Q_d)).
    AvgYComparedToComponents,
    /// Same y; loss = Huber(w (y - mean of the used components' Q)).
    AvgYComparedToAvgPrediction,
    /// y_d = r + gamma * q'_d per component; loss = sum over used of Huber(w (y_d - Q_d)).
    PairwiseComponentComparison,
}

impl LossFormula {
    pub fn name(self) -> &'static str {
        match self {
            LossFormula::AvgYComparedToComponents => "avg_y_compared_to_components",
            LossFormula::AvgYComparedToAvgPrediction => "avg_y_compared_to_avg_prediction",
            LossFormula::PairwiseComponentComparison => "pairwise_component_comparison",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningConfig {
    pub learning_rate: f64,
    /// L2 penalty on the weights (Adam's weight decay).
    pub l2: f32,
    pub discount: f32,
    pub batch_size: usize,
    /// One learning batch every this many env steps.
    pub train_every: u64,
    /// Copy the online network to the target network every this many env steps.
    pub target_update: u64,
    /// Env steps of uniformly random play before learning starts.
    pub learning_starts: u64,
    pub double_dqn: bool,
    pub loss: LossFormula,
    pub huber_delta: f32,
    #[serde(default)]
    pub selection: Selection,
    /// Steps summed into one return before bootstrapping (1: the reference).
    #[serde(default = "one")]
    pub n_step: u32,
}

fn one() -> u32 {
    1
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayConfig {
    pub capacity: usize,
    pub prioritized: bool,
    pub alpha: f64,
    pub beta_start: f64,
    pub priority_epsilon: f64,
}

impl ReplayConfig {
    pub fn priorities(&self) -> Option<PriorityConfig> {
        self.prioritized.then_some(PriorityConfig {
            alpha: self.alpha,
            beta_start: self.beta_start,
            epsilon: self.priority_epsilon,
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplorationConfig {
    pub epsilon_start: f64,
    pub epsilon_end: f64,
    /// Epsilon moves from start to end over this fraction of the run, then stays.
    pub anneal_fraction: f64,
    #[serde(default)]
    pub schedule: Schedule,
    /// Count the anneal from the end of the random warm-up instead of from step 0.
    #[serde(default)]
    pub from_warmup_end: bool,
    /// When exploring, each pixel a random function uses is the greedy pixel (of that
    /// function's head) with this probability, else uniform: component-wise exploration,
    /// so that a function gets data at the pixels the policy would click. 0: the reference.
    #[serde(default)]
    pub keep_greedy_pixel: f64,
    /// Break exact ties between greedy values at random instead of taking the first.
    #[serde(default)]
    pub random_ties: bool,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    #[default]
    Exponential,
    Linear,
}

impl ExplorationConfig {
    /// Epsilon after `step` of `total` env steps, the first `warmup` of them random.
    pub fn epsilon(&self, step: u64, total: u64, warmup: u64) -> f64 {
        if step < warmup {
            return 1.0;
        }
        let (step, total) = if self.from_warmup_end {
            (step - warmup, total.saturating_sub(warmup))
        } else {
            (step, total)
        };
        let horizon = (self.anneal_fraction * total as f64).max(1.0);
        let t = (step as f64 / horizon).min(1.0);
        match self.schedule {
            Schedule::Exponential => {
                self.epsilon_start * (self.epsilon_end / self.epsilon_start).powf(t)
            }
            Schedule::Linear => self.epsilon_start + (self.epsilon_end - self.epsilon_start) * t,
        }
    }
}

impl ReplayConfig {
    /// Importance-weight exponent, annealed linearly to 1 over the run.
    pub fn beta(&self, step: u64, total: u64) -> f64 {
        let t = (step as f64 / total.max(1) as f64).min(1.0);
        self.beta_start + (1.0 - self.beta_start) * t
    }
}

/// The presets `--preset` names.
pub const PRESETS: [&str; 3] = ["reference", "cpu", "tiny"];

impl TrainConfig {
    /// The reference work's network and hyperparameters: needs a GPU.
    pub fn reference() -> Self {
        Self {
            network: NetworkConfig {
                screen_size: 84,
                trunk: vec![
                    ConvBlock {
                        filters: 16,
                        kernels: vec![7, 5, 3],
                    },
                    ConvBlock {
                        filters: 32,
                        kernels: vec![5, 3],
                    },
                    ConvBlock {
                        filters: 32,
                        kernels: vec![3],
                    },
                ],
                screen_filters: 32,
                pool: 3,
                dense: vec![256, 256],
                screen_heads: ScreenHeads::Shared,
            },
            learning: LearningConfig {
                learning_rate: 1e-3,
                l2: 1e-5,
                discount: 0.99,
                batch_size: 64,
                train_every: 4,
                target_update: 10_000,
                learning_starts: 10_000,
                double_dqn: true,
                loss: LossFormula::AvgYComparedToComponents,
                huber_delta: 1.0,
                selection: Selection::FunctionHead,
                n_step: 1,
            },
            replay: ReplayConfig {
                capacity: 60_000,
                prioritized: true,
                alpha: 0.6,
                beta_start: 0.4,
                priority_epsilon: 1e-6,
            },
            exploration: ExplorationConfig {
                epsilon_start: 1.0,
                epsilon_end: 0.05,
                anneal_fraction: 0.8,
                schedule: Schedule::Exponential,
                from_warmup_end: false,
                keep_greedy_pixel: 0.0,
                random_ties: false,
            },
            envs: 8,
            checkpoint_every: 50_000,
            eval_episodes: 1000,
        }
    }

    /// This configuration with the learner's options beyond the reference all switched
    /// on (`true`: joint selection, per-function screen heads, component-wise
    /// exploration, 3-step returns, linear epsilon from the warm-up's end, random ties)
    /// or all off (`false`: the reference behaviour).
    pub fn with_options(mut self, on: bool) -> Self {
        let (n, e) = (&mut self.network, &mut self.exploration);
        let l = &mut self.learning;
        if on {
            n.screen_heads = ScreenHeads::PerFunction;
            l.selection = Selection::Joint;
            l.n_step = 3;
            e.keep_greedy_pixel = 0.5;
            e.schedule = Schedule::Linear;
        } else {
            n.screen_heads = ScreenHeads::Shared;
            l.selection = Selection::FunctionHead;
            l.n_step = 1;
            e.keep_greedy_pixel = 0.0;
            e.schedule = Schedule::Exponential;
        }
        e.from_warmup_end = on;
        e.random_ties = on;
        self
    }

    /// The same design shrunk to train at 100+ env steps/s on a 2-core CPU (burn Flex):
    /// a 12x12 screen, a quarter of the filters, one parallel block, batch 32, and a
    /// schedule for runs of 50k-300k steps. The learner's options stay off: at the
    /// default run's 60k steps, all of them together did no better than the reference
    /// behaviour over 4m and 8m (docs/learning).
    pub fn cpu() -> Self {
        let mut config = Self::reference();
        config.network = NetworkConfig {
            screen_size: 12,
            trunk: vec![
                ConvBlock {
                    filters: 4,
                    kernels: vec![5, 3],
                },
                ConvBlock {
                    filters: 8,
                    kernels: vec![3],
                },
            ],
            screen_filters: 4,
            pool: 2,
            dense: vec![64],
            screen_heads: config.network.screen_heads,
        };
        config.learning.batch_size = 32;
        config.learning.target_update = 2_000;
        config.learning.learning_starts = 2_000;
        config.checkpoint_every = 10_000;
        config.eval_episodes = 200;
        config
    }

    /// Smallest that still has every part: for tests and smoke runs.
    pub fn tiny() -> Self {
        let mut config = Self::cpu();
        config.network = NetworkConfig {
            screen_size: 8,
            trunk: vec![
                ConvBlock {
                    filters: 2,
                    kernels: vec![5, 3],
                },
                ConvBlock {
                    filters: 4,
                    kernels: vec![3],
                },
            ],
            screen_filters: 4,
            pool: 2,
            dense: vec![32],
            screen_heads: config.network.screen_heads,
        };
        config.learning.batch_size = 32;
        config.learning.target_update = 500;
        config.learning.learning_starts = 500;
        config.replay.capacity = 20_000;
        config.checkpoint_every = 2_000;
        config.eval_episodes = 100;
        config
    }

    pub fn preset(name: &str) -> anyhow::Result<Self> {
        match name {
            "reference" => Ok(Self::reference()),
            "cpu" => Ok(Self::cpu()),
            "tiny" => Ok(Self::tiny()),
            other => anyhow::bail!("unknown preset {other:?} (presets: {})", PRESETS.join(", ")),
        }
    }

    /// The named preset, with the TOML file at `overrides` laid over it if given.
    pub fn resolve(preset: &str, overrides: Option<&Path>) -> anyhow::Result<Self> {
        let config = Self::preset(preset)?;
        Ok(match overrides {
            Some(path) => Self::from_file(&config, path)?,
            None => config,
        })
    }

    /// The preset with the values the TOML file at `path` sets laid over it. Every key
    /// the file has must exist and have the right type; errors name the file, line and field.
    pub fn from_file(base: &Self, path: &Path) -> Result<Self, AssetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Source::new(&file, "").file_error("", format!("cannot read: {e}")))?;
        Self::from_toml(base, &text, &file)
    }

    pub fn from_toml(base: &Self, text: &str, file: &str) -> Result<Self, AssetError> {
        let source = Source::new(file, text);
        let overrides: toml::Table = source.parse()?;
        let spans = toml::de::DeTable::parse(text)
            .map_err(|e| source.error(e.span().unwrap_or(0..0), "?", e.message().trim()))?;
        base.with_overrides(&overrides).map_err(|(field, message)| {
            match find(spans.get_ref(), &field) {
                Some(span) => source.error(span, &field, message),
                None => source.file_error(&field, message),
            }
        })
    }

    /// This configuration with the values of `overrides` (a table shaped like the config)
    /// laid over it, one key at a time so that a wrong one is named: Err((field, why)).
    pub fn with_overrides(&self, overrides: &toml::Table) -> Result<Self, (String, String)> {
        let mut merged = toml::Table::try_from(self).expect("a config serialises");
        for path in table_leaves(overrides, &[]) {
            let field = path.join(".");
            let value = lookup(overrides, &path).expect("a leaf").clone();
            if !set(&mut merged, &path, value) {
                return Err((field, "unknown field".into()));
            }
            if let Err(e) = merged.clone().try_into::<Self>() {
                return Err((field, e.message().trim().to_string()));
            }
        }
        let config: Self = merged.try_into().expect("checked key by key");
        config.validate()?;
        Ok(config)
    }

    /// Values that deserialise but cannot work: (field, why).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |field: &str, message: &str| Err((field.to_string(), message.to_string()));
        let n = &self.network;
        if !(4..=256).contains(&n.screen_size) {
            return fail("network.screen_size", "must be 4..=256");
        }
        if n.trunk.is_empty()
            || n.trunk
                .iter()
                .any(|b| b.filters == 0 || b.kernels.is_empty())
        {
            return fail("network.trunk", "needs blocks with filters > 0 and kernels");
        }
        if n.trunk
            .iter()
            .flat_map(|b| &b.kernels)
            .any(|&k| k == 0 || k % 2 == 0)
        {
            return fail("network.trunk", "kernels must be odd (same padding)");
        }
        if n.pool == 0 || n.pool > n.screen_size as usize {
            return fail("network.pool", "must be 1..=screen_size");
        }
        if n.screen_filters == 0 || n.dense.contains(&0) {
            return fail("network.dense", "layer sizes must be positive");
        }
        let l = &self.learning;
        if l.batch_size == 0 || l.train_every == 0 || l.target_update == 0 {
            return fail(
                "learning",
                "batch_size, train_every and target_update must be positive",
            );
        }
        if !(l.learning_rate > 0.0) || !(0.0..=1.0).contains(&l.discount) {
            return fail(
                "learning",
                "learning_rate must be > 0 and discount in 0..=1",
            );
        }
        if self.replay.capacity < l.batch_size {
            return fail("replay.capacity", "must hold at least one batch");
        }
        let e = &self.exploration;
        if !(0.0 < e.epsilon_end
            && e.epsilon_end <= 1.0
            && 0.0 < e.epsilon_start
            && e.epsilon_start <= 1.0)
        {
            return fail("exploration", "epsilons must be in (0, 1]");
        }
        if !(1..=32).contains(&l.n_step) {
            return fail("learning.n_step", "must be 1..=32");
        }
        if !(0.0..=1.0).contains(&e.keep_greedy_pixel) {
            return fail("exploration.keep_greedy_pixel", "must be in 0..=1");
        }
        if self.envs == 0 || self.checkpoint_every == 0 {
            return fail("envs", "envs and checkpoint_every must be positive");
        }
        Ok(())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config serialises")
    }
}

/// Every non-table value in the file with its dotted path and its span.
fn leaves(table: &toml::de::DeTable, prefix: &str) -> Vec<(Vec<String>, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    for (key, value) in table {
        let path: Vec<String> = prefix
            .split('.')
            .filter(|p| !p.is_empty())
            .map(str::to_string)
            .chain([key.get_ref().to_string()])
            .collect();
        match value.get_ref().as_table() {
            Some(inner) => out.extend(leaves(inner, &path.join("."))),
            None => out.push((path, key.span())),
        }
    }
    out
}

/// Every non-table value's dotted path in a plain table.
fn table_leaves(table: &toml::Table, prefix: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (key, value) in table {
        let mut path = prefix.to_vec();
        path.push(key.clone());
        match value.as_table() {
            Some(inner) => out.extend(table_leaves(inner, &path)),
            None => out.push(path),
        }
    }
    out
}

fn find(table: &toml::de::DeTable, field: &str) -> Option<std::ops::Range<usize>> {
    leaves(table, "")
        .into_iter()
        .find(|(path, _)| path.join(".").starts_with(field))
        .map(|(_, span)| span)
}

fn lookup<'a>(table: &'a toml::Table, path: &[String]) -> Option<&'a toml::Value> {
    let (last, parents) = path.split_last()?;
    let mut table = table;
    for key in parents {
        table = table.get(key)?.as_table()?;
    }
    table.get(last)
}

/// Sets an existing key; false if the path does not exist in `table`.
fn set(table: &mut toml::Table, path: &[String], value: toml::Value) -> bool {
    let (last, parents) = path.split_last().expect("a non-empty path");
    let mut table = table;
    for key in parents {
        match table.get_mut(key).and_then(toml::Value::as_table_mut) {
            Some(t) => table = t,
            None => return false,
        }
    }
    match table.get_mut(last) {
        Some(slot) => {
            *slot = value;
            true
        }
        None => false,
    }
}
