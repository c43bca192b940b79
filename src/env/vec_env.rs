//! N independent environments stepped in parallel.

use std::sync::Mutex;

use rayon::prelude::*;

use super::action::{Action, ActionError};
use super::environment::{Env, TimeStep};
use super::lockstep::Lockstep;
use crate::scenario::Scenario;

/// The seed of environment `index` of a run seeded `seed` (SplitMix64 of both), so that
/// env i plays the same episodes however many envs or threads there are.
pub fn env_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed
        ^ index
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn thread_pool(threads: usize) -> Option<Lockstep> {
    (threads > 1).then(|| Lockstep::new(threads))
}

/// Environments stepped together on `threads` threads: PySC2-shaped [`Env`]s, or any
/// other kind (SMAC's [`SmacEnv`](crate::smac::SmacEnv)). The envs are cut into `threads`
/// contiguous shares, each stepped on the same thread every call (the first on the
/// caller's) unless that thread is late (`lockstep.rs` says how, and why not rayon). Each
/// env is independent, so results do not depend on the thread count.
pub struct VecEnv<E = Env> {
    envs: Vec<E>,
    /// `None` for one thread.
    pool: Option<Lockstep>,
}

impl VecEnv {
    pub fn new(scenario: &Scenario, count: usize, seed: u64, threads: usize) -> Self {
        let make = |i: usize| Env::new(scenario.clone(), env_seed(seed, i as u64));
        let envs = if threads > 1 {
            (0..count).into_par_iter().map(make).collect()
        } else {
            (0..count).map(make).collect()
        };
        Self {
            envs,
            pool: thread_pool(threads),
        }
    }

    pub fn reset(&mut self) -> Vec<TimeStep> {
        self.run(|_, env| env.reset())
    }

    /// Steps env i with `actions[i]`.
    pub fn step(&mut self, actions: &[Action]) -> Vec<Result<TimeStep, ActionError>> {
        assert_eq!(actions.len(), self.envs.len(), "one action per environment");
        self.run(|i, env| env.step(&actions[i]))
    }
}

impl<E: Send> VecEnv<E> {
    /// Environments built elsewhere (e.g. of different scenarios).
    pub fn from_envs(envs: Vec<E>, threads: usize) -> Self {
        Self {
            envs,
            pool: thread_pool(threads),
        }
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    pub fn envs_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    /// Runs `work` on every env in parallel (e.g. whole episodes with a player each) and
    /// returns its results in env order. Rayon work that `work` starts runs on rayon's
    /// global pool.
    pub fn run<R: Send>(&mut self, work: impl Fn(usize, &mut E) -> R + Sync) -> Vec<R> {
        let Some(pool) = &self.pool else {
            return self
                .envs
                .iter_mut()
                .enumerate()
                .map(|(i, env)| work(i, env))
                .collect();
        };
        // Each env's lock is taken once a call, by the thread that runs it: never
        // contended.
        let cells: Vec<Mutex<(&mut E, Option<R>)>> = self
            .envs
            .iter_mut()
            .map(|env| Mutex::new((env, None)))
            .collect();
        pool.for_each(cells.len(), |i| {
            let mut cell = cells[i].lock().unwrap_or_else(|e| e.into_inner());
            let (env, result) = &mut *cell;
            *result = Some(work(i, env));
        });
        cells
            .into_iter()
            .map(|cell| {
                let (_, result) = cell.into_inner().unwrap_or_else(|e| e.into_inner());
                result.expect("every env is claimed once a call")
            })
            .collect()
    }
}
