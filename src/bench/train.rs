//! `bench train`: acting and learning together at a preset.

use std::fmt;
use std::time::Instant;

use serde::Serialize;

use crate::agent::run::RunConfig;
use crate::agent::timing::StepTimes;
use crate::agent::{TrainConfig, TrainOptions, Trainer};
use crate::scenario::Scenario;

#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchReport {
    pub preset: String,
    pub scenario: String,
    pub device: String,
    /// The screen the network observes and clicks on (S x S).
    pub screen_size: u32,
    pub env_steps_per_s: f64,
    pub updates_per_s: f64,
    pub batch_size: usize,
    pub envs: usize,
    pub bytes_per_transition: usize,
    /// Milliseconds per env step spent in each part (`StepTimes`), summing to about
    /// 1000 / env_steps_per_s.
    pub ms_per_env_step: TimeShares,
}

/// `StepTimes` as milliseconds per env step, one field per part.
#[derive(Debug, Clone, Serialize)]
pub struct TimeShares {
    pub acting: f64,
    pub env: f64,
    pub replay: f64,
    pub inputs: f64,
    pub targets: f64,
    pub forward: f64,
    pub backward: f64,
    pub optimiser: f64,
    /// What no part accounts for (the loop, metrics, episode resets).
    pub other: f64,
}

impl TimeShares {
    fn new(times: &StepTimes, steps: u64, elapsed: f64) -> Self {
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1000.0 / steps as f64;
        let measured: f64 = times.parts().iter().map(|&(_, d)| ms(d)).sum();
        Self {
            acting: ms(times.acting),
            env: ms(times.env),
            replay: ms(times.replay),
            inputs: ms(times.inputs),
            targets: ms(times.targets),
            forward: ms(times.forward),
            backward: ms(times.backward),
            optimiser: ms(times.optimiser),
            other: (elapsed * 1000.0 / steps as f64 - measured).max(0.0),
        }
    }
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
    let (steps0, updates0, times0) = (trainer.env_steps(), trainer.updates(), *trainer.times());
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        trainer.step()?;
    }
    let elapsed = start.elapsed().as_secs_f64();
    let steps = trainer.env_steps() - steps0;
    Ok(TrainBenchReport {
        preset: preset.to_string(),
        scenario: scenario.name.clone(),
        device: device_line.to_string(),
        screen_size: config.network.screen_size,
        ms_per_env_step: TimeShares::new(&trainer.times().since(&times0), steps, elapsed),
        env_steps_per_s: steps as f64 / elapsed,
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
            "{} on {} at {}x{}: {:.0} env steps/s, {:.1} learner updates/s (batch {}), replay {} bytes/transition",
            self.preset,
            self.scenario,
            self.screen_size,
            self.screen_size,
            self.env_steps_per_s,
            self.updates_per_s,
            self.batch_size,
            self.bytes_per_transition
        )?;
        let t = &self.ms_per_env_step;
        write!(
            f,
            "\n  ms per env step: acting {:.2}, env {:.2}, replay {:.2}, inputs {:.2}, targets {:.2}, forward {:.2}, backward {:.2}, optimiser {:.2}, other {:.2}",
            t.acting,
            t.env,
            t.replay,
            t.inputs,
            t.targets,
            t.forward,
            t.backward,
            t.optimiser,
            t.other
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
    let run = RunConfig::new(
        vec![scenario.name.clone()],
        scenario.features.clone(),
        steps,
        0,
        preset.to_string(),
        None,
        config,
    );
    let scenarios = vec![scenario.clone()];
    Trainer::new(TrainOptions::new(
        &run,
        scenarios,
        None,
        threads,
        device.autodiff(),
    ))
}
