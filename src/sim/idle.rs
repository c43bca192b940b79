//! Episodes with the player's units idle: what `simulate` prints, and a checksum that
//! tells whether two builds play the same game.

use std::fmt;

use serde::Serialize;

use super::{EpisodeStatus, GAME_LOOPS_PER_SECOND, OutcomeCounts, Simulation};
use crate::scenario::Scenario;

#[derive(Debug, Clone, Serialize)]
pub struct IdleReport {
    pub scenario: String,
    pub episodes: u32,
    pub seed: u64,
    pub outcomes: OutcomeCounts,
    pub mean_game_loops: f64,
    /// Episodes that ended at the scenario's time limit.
    pub time_limited: u32,
    /// Every episode's final state hash folded in order: equal checksums mean identical
    /// episodes.
    pub checksum: u64,
}

/// Plays `episodes` episodes of `scenario` from `seed`, the player's units given no order.
pub fn play_idle(scenario: Scenario, episodes: u32, seed: u64) -> IdleReport {
    let name = scenario.name.clone();
    let mut sim = Simulation::new(scenario, seed);
    let (mut outcomes, mut loops, mut time_limited) = (OutcomeCounts::default(), 0u64, 0u32);
    let mut checksum = 0u64;
    for _ in 0..episodes {
        let outcome = loop {
            if let EpisodeStatus::Finished(outcome) = sim.advance(u32::MAX) {
                break outcome;
            }
        };
        loops += sim.episode().game_loop as u64;
        time_limited += u32::from(sim.episode().game_loop >= sim.scenario().time_limit_loops());
        outcomes.record(outcome);
        checksum = checksum.rotate_left(5) ^ sim.state_hash();
    }
    IdleReport {
        scenario: name,
        episodes,
        seed,
        outcomes,
        mean_game_loops: loops as f64 / episodes.max(1) as f64,
        time_limited,
        checksum,
    }
}

impl fmt::Display for IdleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let OutcomeCounts {
            wins,
            draws,
            losses,
        } = self.outcomes;
        write!(
            f,
            "{}: {} episodes (seed {}), player idle vs the built-in opponent\n  wins {wins}  draws {draws}  losses {losses}\n  mean episode length {:.1} game seconds ({:.0} game loops), {} reached the time limit\n  checksum {:016x}",
            self.scenario,
            self.episodes,
            self.seed,
            self.mean_game_loops / GAME_LOOPS_PER_SECOND as f64,
            self.mean_game_loops,
            self.time_limited,
            self.checksum
        )
    }
}
