//! The named presets: the reference work's configuration and smaller ones for CPUs.

use super::{
    ConvBlock, ExplorationConfig, LearningConfig, LossFormula, NetworkConfig, ReplayConfig,
    Schedule, ScreenHeads, Scripted, Selection, TrainConfig, ValidationConfig,
};

/// The presets `--preset` names.
pub const PRESETS: [&str; 4] = ["reference", "cpu", "cpu84", "tiny"];

impl TrainConfig {
    /// The reference work's network and hyperparameters: needs a GPU.
    pub fn reference() -> Self {
        Self {
            network: NetworkConfig {
                screen_size: 84,
                trunk: vec![
                    ConvBlock::new(16, &[7, 5, 3]),
                    ConvBlock::new(32, &[5, 3]),
                    ConvBlock::new(32, &[3]),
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
                ema_decay: 0.0,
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
                guide_share: 0.0,
                guide: Scripted::Awn,
            },
            envs: 8,
            checkpoint_every: 50_000,
            eval_episodes: 1000,
            validation: ValidationConfig::default(),
        }
    }

    /// This configuration with every learner option beyond the reference switched on:
    /// joint selection, per-function screen heads, component-wise exploration, 3-step
    /// returns, linear epsilon from the warm-up's end, random ties.
    pub fn with_all_learner_options(mut self) -> Self {
        let (n, e) = (&mut self.network, &mut self.exploration);
        let l = &mut self.learning;
        n.screen_heads = ScreenHeads::PerFunction;
        l.selection = Selection::Joint;
        l.n_step = 3;
        e.keep_greedy_pixel = 0.5;
        e.schedule = Schedule::Linear;
        e.from_warmup_end = true;
        e.random_ties = true;
        self
    }

    /// The same design shrunk to train at 100+ env steps/s on a 2-core CPU (burn Flex):
    /// a 12x12 screen, a quarter of the filters, one parallel block, batch 32, and a
    /// schedule for runs of 50k-300k steps. The learner's options stay off: at 60k steps
    /// (then the default run's), all of them together did no better than the reference
    /// behaviour over 4m and 8m (docs/learning). Validated every 5,000 env steps: the
    /// greedy policy's score swings from one validation to the next, and a run delivers
    /// its best instead of wherever the swing left it.
    pub fn cpu() -> Self {
        let mut config = Self::reference();
        config.network = NetworkConfig {
            screen_size: 12,
            trunk: vec![ConvBlock::new(4, &[5, 3]), ConvBlock::new(8, &[3])],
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
        config.validation = ValidationConfig {
            every: 5_000,
            episodes: 200,
        };
        config
    }

    /// The cpu preset's schedule at the mission's 84x84 screen: the first block turns
    /// each 4 x 4 patch into one pixel, every later convolution runs at 21x21, and the
    /// screen branches return to 84x84 through sub-pixel outputs and a 1x1 convolution
    /// of the input layers (`NetworkConfig::trunk`), so a click can land on one Marine.
    pub fn cpu84() -> Self {
        let mut config = Self::cpu();
        config.network = NetworkConfig {
            screen_size: 84,
            trunk: vec![
                ConvBlock::new(16, &[4]).strided(4),
                ConvBlock::new(16, &[3]),
            ],
            screen_filters: 8,
            pool: 3,
            dense: vec![64],
            screen_heads: config.network.screen_heads,
        };
        config
    }

    /// Smallest that still has every part: for tests and smoke runs.
    pub fn tiny() -> Self {
        let mut config = Self::cpu();
        // cpu's network halved on an 8x8 screen: the smallest that keeps every part.
        let network = &mut config.network;
        network.screen_size = 8;
        network.trunk[0].filters = 2;
        network.trunk[1].filters = 4;
        network.dense = vec![32];
        config.learning.target_update = 500;
        config.learning.learning_starts = 500;
        config.replay.capacity = 20_000;
        config.checkpoint_every = 2_000;
        config.eval_episodes = 100;
        // Tests and smoke runs validate only when they ask to.
        config.validation = ValidationConfig::default();
        config
    }

    pub fn preset(name: &str) -> anyhow::Result<Self> {
        match name {
            "reference" => Ok(Self::reference()),
            "cpu" => Ok(Self::cpu()),
            "cpu84" => Ok(Self::cpu84()),
            "tiny" => Ok(Self::tiny()),
            other => anyhow::bail!("unknown preset {other:?} (presets: {})", PRESETS.join(", ")),
        }
    }
}
