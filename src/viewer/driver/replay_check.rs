//! The replay check: a recording played back must end every episode as the file says.

use std::path::{Path, PathBuf};

use bevy::prelude::Resource;

use crate::recording::EpisodeRecord;

/// A recording being played back, with what each episode must end as.
pub struct ReplayInfo {
    pub file: PathBuf,
    pub expected: Vec<EpisodeRecord>,
}

#[derive(Resource)]
pub struct ReplayCheck {
    replay: Option<ReplayInfo>,
    /// Every episode of the file has been shown.
    finished: bool,
}

impl ReplayCheck {
    pub(super) fn new(replay: Option<ReplayInfo>) -> Self {
        Self {
            replay,
            finished: false,
        }
    }

    pub(super) fn file(&self) -> Option<&Path> {
        self.replay.as_ref().map(|r| r.file.as_path())
    }

    pub fn finished(&self) -> bool {
        self.finished
    }

    /// The replay goes on (an episode restarts).
    pub(super) fn resume(&mut self) {
        self.finished = false;
    }

    /// Before an episode starts, with `done` episodes played: ends the replay when the
    /// file has no more, with the line that says so.
    pub(super) fn finish_if_done(&mut self, done: usize) -> Option<String> {
        let replay = self.replay.as_ref()?;
        if done < replay.expected.len() {
            return None;
        }
        self.finished = true;
        Some(format!(
            "replay finished: {} episode(s), each ended exactly as recorded",
            replay.expected.len()
        ))
    }

    /// Compares episode `done` (1-based), just finished, with the file: an error when it
    /// ended otherwise, else the line that says it matched.
    pub(super) fn check(&self, done: usize, got: &EpisodeRecord) -> anyhow::Result<Option<String>> {
        let Some(replay) = &self.replay else {
            return Ok(None);
        };
        let want = &replay.expected[done - 1];
        anyhow::ensure!(
            got.final_state == want.final_state && got.outcome == want.outcome,
            "{}: episode {done} replayed to {:?} with final state {}, the file says {:?} with {}",
            replay.file.display(),
            got.outcome,
            got.final_state,
            want.outcome,
            want.final_state
        );
        Ok(Some(format!(
            "episode {done} of {}: {:?}, final state {} as recorded",
            replay.expected.len(),
            got.outcome,
            got.final_state
        )))
    }
}
