//! `bench env`: environment speed, full observations included, played by RA.

use std::fmt;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::env::{Env, TimeStep, VecEnv, env_seed};
use crate::players::{Player, Scripted};
use crate::scenario::Scenario;

#[derive(Debug, Clone, Serialize)]
pub struct EnvBenchReport {
    pub scenario: String,
    /// Summed over threads, with full observations and the RA player.
    pub agent_steps_per_s: f64,
    pub threads: usize,
    pub screen: u32,
    /// Envs each thread steps in turn, as a `VecEnv` with more envs than threads does.
    pub envs_per_thread: usize,
    /// With several envs a thread: one env a thread, measured in slices interleaved with
    /// the main figure's, and the main figure over it (what an env loses to sharing a
    /// core's cache with the others).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_env_per_thread_steps_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub per_env_over_one: Option<f64>,
}

/// Interleaved slices when two figures are compared (the machine's speed drifts).
const SLICES: u32 = 10;

/// `threads` threads, each stepping `envs_per_thread` environments in turn, every env
/// played by its own RA player. With more than one env a thread, one env a thread is
/// measured too, in slices alternating with the main measurement's.
pub fn bench_env(
    scenario: &Scenario,
    seconds: f64,
    threads: usize,
    envs_per_thread: usize,
) -> EnvBenchReport {
    let mut many = Lanes::new(scenario, threads, envs_per_thread);
    let (rate, one_rate) = if envs_per_thread == 1 {
        (many.play(Duration::from_secs_f64(seconds)), None)
    } else {
        let mut one = Lanes::new(scenario, threads, 1);
        let slice = Duration::from_secs_f64(seconds / f64::from(SLICES));
        let (mut many_rates, mut one_rates) = (0.0, 0.0);
        for _ in 0..SLICES {
            many_rates += many.play(slice);
            one_rates += one.play(slice);
        }
        let slices = f64::from(SLICES);
        (many_rates / slices, Some(one_rates / slices))
    };
    EnvBenchReport {
        scenario: scenario.name.clone(),
        agent_steps_per_s: rate,
        threads,
        screen: scenario.screen_size,
        envs_per_thread,
        one_env_per_thread_steps_per_s: one_rate,
        per_env_over_one: one_rate.map(|one| rate / one),
    }
}

/// Envs with their players and current steps, `per_thread` of them to each thread.
struct Lanes {
    envs: VecEnv<Lane>,
}

struct Lane {
    envs: Vec<(Env, Box<dyn Player>, TimeStep)>,
}

impl Lanes {
    fn new(scenario: &Scenario, threads: usize, per_thread: usize) -> Self {
        let lanes = (0..threads)
            .map(|t| Lane {
                envs: (0..per_thread)
                    .map(|j| {
                        let i = (t * per_thread + j) as u64;
                        let mut env = Env::new(scenario.clone(), env_seed(0, i));
                        let first = env.reset();
                        (env, Scripted::Ra.player(i), first)
                    })
                    .collect(),
            })
            .collect();
        Self {
            envs: VecEnv::from_envs(lanes, threads),
        }
    }

    /// Plays for `duration` (and the round of envs that runs past it): agent steps/s,
    /// summed over threads.
    fn play(&mut self, duration: Duration) -> f64 {
        self.envs
            .run(|_, lane| {
                let (start, mut steps) = (Instant::now(), 0u64);
                while start.elapsed() < duration {
                    for (env, player, step) in &mut lane.envs {
                        let action = player.act(&step.observation);
                        *step = env.step(&action).expect("the RA player acts validly");
                        steps += 1;
                    }
                }
                steps as f64 / start.elapsed().as_secs_f64()
            })
            .into_iter()
            .sum()
    }
}

impl fmt::Display for EnvBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} thread(s), {} env(s) each, {}x{} observations, RA player: {:.0} agent steps/s",
            self.scenario,
            self.threads,
            self.envs_per_thread,
            self.screen,
            self.screen,
            self.agent_steps_per_s
        )?;
        if let (Some(one), Some(ratio)) =
            (self.one_env_per_thread_steps_per_s, self.per_env_over_one)
        {
            write!(
                f,
                "; one env a thread, interleaved: {one:.0} agent steps/s, an env of {} at {:.1}% of it",
                self.envs_per_thread,
                ratio * 100.0
            )?;
        }
        Ok(())
    }
}
