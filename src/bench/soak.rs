//! `bench soak`: resident memory over a long run, to show that nothing leaks.

use std::fmt;
use std::time::Instant;

use serde::Serialize;

use super::train::unrecorded_trainer;
use crate::agent::TrainConfig;
use crate::players::Scripted;
use crate::scenario::Scenario;

/// Resident memory over a long run, sampled at even intervals.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    pub scenario: String,
    /// `env` (simulation + environment, the RA player) or `train` (a preset's training).
    pub mode: String,
    /// Env steps asked for.
    pub steps: u64,
    /// (env steps so far, resident MiB).
    pub samples: Vec<(u64, f64)>,
    /// Env steps after which memory should be flat (for training: the replay memory full).
    pub warm_up: u64,
    /// Growth from the first sample at or after the warm-up to the last, in percent
    /// (`None` when the run ended before its warm-up).
    pub growth_after_warm_up_percent: Option<f64>,
    pub seconds: f64,
}

/// This process's resident memory in MiB (Linux: /proc/self/statm).
pub fn resident_mib() -> anyhow::Result<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm")?;
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("/proc/self/statm: no resident field"))?
        .parse()?;
    Ok(pages * 4096.0 / (1024.0 * 1024.0))
}

impl SoakReport {
    fn new(
        scenario: &Scenario,
        mode: &str,
        steps: u64,
        samples: Vec<(u64, f64)>,
        warm_up: u64,
        start: Instant,
    ) -> Self {
        let after = samples.iter().find(|(s, _)| *s >= warm_up).map(|s| s.1);
        let last = samples.last().map(|s| s.1);
        Self {
            scenario: scenario.name.clone(),
            mode: mode.into(),
            steps,
            growth_after_warm_up_percent: match (after, last) {
                (Some(a), Some(l)) if a > 0.0 => Some(100.0 * (l - a) / a),
                _ => None,
            },
            samples,
            warm_up,
            seconds: start.elapsed().as_secs_f64(),
        }
    }
}

impl fmt::Display for SoakReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (steps, mib) in &self.samples {
            writeln!(f, "{steps:>10} env steps  {mib:>8.1} MiB resident")?;
        }
        let growth = match self.growth_after_warm_up_percent {
            Some(percent) => format!("{percent:.1}% growth after the warm-up"),
            None => "no sample after the warm-up".into(),
        };
        write!(
            f,
            "{} {} on {}: {growth} ({} env steps), {:.0} s",
            self.mode, self.steps, self.scenario, self.warm_up, self.seconds
        )
    }
}

/// `steps` steps of one environment played by RA, memory sampled `samples` times; the
/// first tenth is the warm-up.
pub fn soak_env(scenario: &Scenario, steps: u64, samples: u64) -> anyhow::Result<SoakReport> {
    let start = Instant::now();
    let mut env = crate::env::Env::new(scenario.clone(), 0);
    let mut player = Scripted::Ra.player(0);
    let mut step = env.reset();
    let every = (steps / samples.max(1)).max(1);
    let mut memory = Vec::new();
    for done in 1..=steps {
        let action = player.act(&step.observation);
        step = env.step(&action)?;
        if done % every == 0 {
            memory.push((done, resident_mib()?));
        }
    }
    Ok(SoakReport::new(
        scenario,
        "env",
        steps,
        memory,
        steps / 10,
        start,
    ))
}

/// `steps` env steps of training at `config`, memory sampled `samples` times; the
/// warm-up ends when the replay memory is full.
pub fn soak_train(
    scenario: &Scenario,
    preset: &str,
    config: TrainConfig,
    device: burn::tensor::Device,
    steps: u64,
    samples: u64,
    threads: usize,
) -> anyhow::Result<SoakReport> {
    let start = Instant::now();
    let warm_up = config.replay.capacity as u64;
    let mut trainer = unrecorded_trainer(scenario, preset, config, device, steps, threads)?;
    let every = (steps / samples.max(1)).max(1);
    let mut memory = Vec::new();
    while trainer.env_steps() < steps {
        let before = trainer.env_steps();
        trainer.step()?;
        if trainer.env_steps() / every > before / every {
            memory.push((trainer.env_steps(), resident_mib()?));
        }
    }
    Ok(SoakReport::new(
        scenario, "train", steps, memory, warm_up, start,
    ))
}
