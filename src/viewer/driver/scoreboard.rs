//! The scoreboard: the episode being shown, its reward so far, how it ended, and the
//! outcomes of the episodes shown.

use bevy::prelude::Resource;

use crate::sim::{Outcome, OutcomeCounts};

#[derive(Resource, Default)]
pub struct Scoreboard {
    tally: OutcomeCounts,
    episode: u32,
    /// Episodes shown before the current recording segment (a hot reload starts one).
    segment_offset: u32,
    reward: f32,
    last_outcome: Option<Outcome>,
}

impl Scoreboard {
    /// The outcomes of the episodes shown.
    pub fn tally(&self) -> OutcomeCounts {
        self.tally
    }

    /// The episode shown, counted from 1 (0 before the first).
    pub fn episode(&self) -> u32 {
        self.episode
    }

    pub fn reward(&self) -> f32 {
        self.reward
    }

    /// How the episode shown ended, once its last frame is up.
    pub fn last_outcome(&self) -> Option<Outcome> {
        self.last_outcome
    }

    pub(super) fn start_episode(&mut self) {
        self.episode += 1;
        self.reward = 0.0;
        self.last_outcome = None;
    }

    pub(super) fn add_reward(&mut self, reward: f32) {
        self.reward += reward;
    }

    pub(super) fn record(&mut self, outcome: Outcome) {
        self.tally.record(outcome);
        self.last_outcome = Some(outcome);
    }

    /// Takes back an episode that is being played again.
    pub(super) fn undo(&mut self, outcome: Outcome) {
        self.tally.forget(outcome);
    }

    /// A new recording segment starts after the episodes shown so far.
    pub(super) fn start_segment(&mut self) {
        self.segment_offset = self.episode;
    }

    /// Back to the point where `kept` episodes of the current segment have been played.
    pub(super) fn rewind(&mut self, kept: usize) {
        self.episode = self.segment_offset + kept as u32;
    }
}
