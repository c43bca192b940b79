//! `bench train`: acting and learning together at a preset.

use std::fmt;
use std::time::Instant;

use serde::Serialize;

use crate::agent::{TrainConfig, Trainer};
use crate::scenario::Scenario;

#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchReport {
    pub preset: String,
    pub scenario: String,
    pub device: String,
    pub env_steps_per_s: f64,
    pub updates_per_s: f64,
    pub batch_size: usize,
    pub envs: usize,
    pub bytes_per_transition: usize,
}

/// Full training (acting, storing, learning every `train_every` steps) for `seconds`,
/// after a warm-up that fills the replay memory past a few batches. Nothing is written.
pub fn bench_train(
    scenario: &Scenario,
    preset: &str,
    mut config: TrainConfig,
    device: burn::tensor::Device,
    device_line: &str,
    seconds: f64,
    threads: usize,
) -> anyhow::Result<TrainBenchReport> {
    let warm_up = (config.learning.batch_size * 4) as u64;
    config.learning.learning_starts = warm_up;
    // Act greedily as late training does (the network runs for ~95% of the envs).
    config.exploration.epsilon_start = config.exploration.epsilon_end;
    let steps = 1 << 40;
    let mut trainer = unrecorded_trainer(scenario, preset, config.clone(), device, steps, threads)?;
    while trainer.env_steps() < warm_up + config.envs as u64 {
        trainer.step()?;
    }
    let (steps0, updates0) = (trainer.env_steps(), trainer.updates());
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        trainer.step()?;
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok(TrainBenchReport {
        preset: preset.to_string(),
        scenario: scenario.name.clone(),
        device: device_line.to_string(),
        env_steps_per_s: (trainer.env_steps() - steps0) as f64 / elapsed,
        updates_per_s: (trainer.updates() - updates0) as f64 / elapsed,
        batch_size: config.learning.batch_size,
        envs: config.envs,
        bytes_per_transition: trainer.memory().bytes() / trainer.memory().len().max(1),
    })
}

impl fmt::Display for TrainBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} on {}: {:.0} env steps/s, {:.1} learner updates/s (batch {}), replay {} bytes/transition",
            self.preset,
            self.scenario,
            self.env_steps_per_s,
            self.updates_per_s,
            self.batch_size,
            self.bytes_per_transition
        )
    }
}

/// A seed-0 trainer on one scenario that writes no run directory (for benchmarks).
pub(super) fn unrecorded_trainer(
    scenario: &Scenario,
    preset: &str,
    config: TrainConfig,
    device: burn::tensor::Device,
    steps: u64,
    threads: usize,
) -> anyhow::Result<Trainer> {
    Trainer::new(crate::agent::TrainOptions {
        scenario_names: vec![scenario.name.clone()],
        scenarios: vec![scenario.clone()],
        steps,
        seed: 0,
        preset: preset.to_string(),
        config,
        init_from: None,
        out: None,
        threads,
        device: device.autodiff(),
    })
}
