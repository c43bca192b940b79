//! The HUD's messages: a passing note (hot reload, replay checks, restarts) and a lasting
//! error (the player failed), which also stops playback.

use std::time::{Duration, Instant};

use bevy::prelude::Resource;

#[derive(Resource, Default)]
pub struct HudMessages {
    /// A note, and the wall time until it shows.
    note: Option<(String, Instant)>,
    error: Option<String>,
}

impl HudMessages {
    pub(super) fn say(&mut self, line: impl Into<String>) {
        self.note = Some((line.into(), Instant::now() + Duration::from_secs(4)));
    }

    /// The note, while it is fresh.
    pub fn note(&self) -> Option<&str> {
        match &self.note {
            Some((line, until)) if *until > Instant::now() => Some(line),
            _ => None,
        }
    }

    pub(super) fn fail(&mut self, e: anyhow::Error) {
        let line = format!("{e:#}");
        eprintln!("error: {line}");
        self.error = Some(line);
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    pub(super) fn clear_error(&mut self) {
        self.error = None;
    }
}
