//! The recording sink: every episode is recorded, in memory (restart rebuilds the state
//! from it, a replay indexes its actions by it) and with `--record` to a file after each
//! episode; a hot reload starts a new segment in a file of its own.

use std::path::PathBuf;

use bevy::prelude::Resource;

use super::game::Game;
use crate::env::{Action, Env};
use crate::recording::{EpisodeRecord, Recorder, ScenarioSource, decode_action};
use crate::sim::Outcome;

#[derive(Resource)]
pub struct RecordingSink {
    path: Option<PathBuf>,
    /// Counted from 1; segment 1 is written to `path` itself.
    segment: u32,
    recorder: Recorder,
}

impl RecordingSink {
    pub(super) fn new(path: Option<PathBuf>, source: &ScenarioSource, game: &Game) -> Self {
        Self {
            path,
            segment: 1,
            recorder: recorder(source, game),
        }
    }

    /// The episodes of the current segment, finished ones only.
    pub(super) fn episodes(&self) -> &[EpisodeRecord] {
        self.recorder.episodes()
    }

    pub(super) fn step(&mut self, action: &Action, reward: f32) {
        self.recorder.step(action, reward);
    }

    pub(super) fn finish(&mut self, env: &mut Env, outcome: Outcome) {
        self.recorder.finish(env, outcome);
    }

    /// Writes the segment so far to its file, with `--record`.
    pub(super) fn save(&self) -> anyhow::Result<()> {
        match self.file() {
            Some(path) => self.recorder.save(&path),
            None => Ok(()),
        }
    }

    /// The actions of the first `n` episodes, to play them again.
    pub(super) fn actions(&self, n: usize) -> Vec<Vec<Action>> {
        self.episodes()[..n]
            .iter()
            .map(|e| {
                e.actions
                    .iter()
                    .map(|a| decode_action(a).expect("recorded by this driver"))
                    .collect()
            })
            .collect()
    }

    /// Keeps the first `n` finished episodes.
    pub(super) fn truncate(&mut self, n: usize) {
        self.recorder.truncate(n);
    }

    /// The scenario changed (hot reload): the next episodes are a recording of their own.
    pub(super) fn start_segment(&mut self, source: &ScenarioSource, game: &Game) {
        self.recorder = recorder(source, game);
        self.segment += 1;
    }

    /// Where the current segment is written: `path`, then `stem-2.ext`, `stem-3.ext`, ...
    pub(super) fn file(&self) -> Option<PathBuf> {
        let path = self.path.as_ref()?;
        if self.segment == 1 {
            return Some(path.clone());
        }
        let stem = path
            .file_stem()
            .map_or("recording".into(), |s| s.to_string_lossy());
        let ext = path
            .extension()
            .map_or("json".into(), |s| s.to_string_lossy());
        Some(path.with_file_name(format!("{stem}-{}.{ext}", self.segment)))
    }
}

fn recorder(source: &ScenarioSource, game: &Game) -> Recorder {
    Recorder::new(source, game.scenario(), game.seed(), game.pilot_name())
}
