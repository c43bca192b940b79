//! `bench env`: environment speed, full observations included, played by RA.

use std::fmt;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::players::Scripted;
use crate::scenario::Scenario;

#[derive(Debug, Clone, Serialize)]
pub struct EnvBenchReport {
    pub scenario: String,
    /// Summed over threads, with full observations and the RA player.
    pub agent_steps_per_s: f64,
    pub threads: usize,
    pub screen: u32,
}

/// `threads` environments, one per thread, each stepped by its own RA player.
pub fn bench_env(scenario: &Scenario, seconds: f64, threads: usize) -> EnvBenchReport {
    let duration = Duration::from_secs_f64(seconds);
    let mut envs = crate::env::VecEnv::new(scenario, threads, 0, threads);
    let steps: u64 = envs
        .run(|i, env| {
            let mut player = Scripted::Ra.player(i as u64);
            let mut step = env.reset();
            let (start, mut steps) = (Instant::now(), 0u64);
            while start.elapsed() < duration {
                let action = player.act(&step.observation);
                step = env.step(&action).expect("the RA player acts validly");
                steps += 1;
            }
            steps
        })
        .into_iter()
        .sum();
    EnvBenchReport {
        scenario: scenario.name.clone(),
        agent_steps_per_s: steps as f64 / seconds,
        threads,
        screen: scenario.screen_size,
    }
}

impl fmt::Display for EnvBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} thread(s), {}x{} observations, RA player: {:.0} agent steps/s",
            self.scenario, self.threads, self.screen, self.screen, self.agent_steps_per_s
        )
    }
}
