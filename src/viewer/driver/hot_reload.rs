//! Hot reload: the scenario file is watched, a good edit is played from the next episode
//! on, a broken one is reported and the last good scenario kept.

use std::path::Path;
use std::time::SystemTime;

use bevy::prelude::Resource;

use crate::recording::{ScenarioSource, scenario_hash};
use crate::scenario::UnitTypes;

#[derive(Resource)]
pub struct HotReload {
    /// Off for shipped scenarios and for replays (the file must play as recorded).
    enabled: bool,
    /// The last good scenario: what the episodes play and the recording names.
    source: ScenarioSource,
    unit_types: UnitTypes,
    watched: Option<SystemTime>,
    pending: Option<ScenarioSource>,
    error: Option<String>,
}

impl HotReload {
    pub(super) fn new(source: ScenarioSource, unit_types: UnitTypes, enabled: bool) -> Self {
        Self {
            enabled,
            watched: source.file().and_then(modified),
            source,
            unit_types,
            pending: None,
            error: None,
        }
    }

    pub(super) fn source(&self) -> &ScenarioSource {
        &self.source
    }

    /// Why the last edit was not taken.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Checks the file for edits (call now and then); the line for the HUD when an edit
    /// is waiting for the next episode.
    pub(super) fn poll(&mut self) -> Option<String> {
        if !self.enabled {
            return None;
        }
        let path = self.source.file()?.to_path_buf();
        let now = modified(&path);
        if now == self.watched || now.is_none() {
            return None;
        }
        self.watched = now;
        match ScenarioSource::load(&self.source.arg, &self.unit_types) {
            Ok(next) => {
                self.error = None;
                if scenario_hash(&next.scenario) == scenario_hash(&self.source.scenario)
                    && self.pending.is_none()
                {
                    return None;
                }
                self.pending = Some(next);
                Some(format!(
                    "{} changed: the next episode plays it",
                    path.display()
                ))
            }
            Err(e) => {
                self.pending = None;
                self.error = Some(format!("{e:#}"));
                None
            }
        }
    }

    /// The edit waiting for the next episode.
    pub(super) fn take_pending(&mut self) -> Option<ScenarioSource> {
        self.pending.take()
    }

    pub(super) fn accept(&mut self, next: ScenarioSource) {
        self.source = next;
    }

    /// The edit loads but the player cannot play it.
    pub(super) fn reject(&mut self, e: anyhow::Error) {
        self.error = Some(format!("{e:#} (keeping the last good scenario)"));
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}
