//! The playback clock: how fast game loops are shown, pausing, the hold after an episode,
//! the `--max-seconds` / `--episodes` limits and the frame and game-loop rates.

use std::time::Instant;

use bevy::prelude::Resource;

use crate::sim::GAME_LOOPS_PER_SECOND;

/// Game speed: a multiple of real time (22.4 game loops/s), or as fast as possible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlaybackSpeed {
    Times(u32),
    Max,
}

impl PlaybackSpeed {
    pub const ALL: [PlaybackSpeed; 6] = [
        PlaybackSpeed::Times(1),
        PlaybackSpeed::Times(2),
        PlaybackSpeed::Times(4),
        PlaybackSpeed::Times(8),
        PlaybackSpeed::Times(16),
        PlaybackSpeed::Max,
    ];

    fn index(self) -> usize {
        Self::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }

    pub fn faster(self) -> Self {
        Self::ALL[(self.index() + 1).min(Self::ALL.len() - 1)]
    }

    pub fn slower(self) -> Self {
        Self::ALL[self.index().saturating_sub(1)]
    }

    pub fn label(self) -> String {
        match self {
            PlaybackSpeed::Times(k) => format!("{k}x"),
            PlaybackSpeed::Max => "max".to_string(),
        }
    }
}

impl std::str::FromStr for PlaybackSpeed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim().to_ascii_lowercase();
        if s == "max" {
            return Ok(PlaybackSpeed::Max);
        }
        let invalid = || format!("speed {s:?}: give 1, 2, 4, 8, 16 (optionally with x) or max");
        let k: u32 = s.trim_end_matches('x').parse().map_err(|_| invalid())?;
        Self::ALL
            .into_iter()
            .find(|sp| *sp == PlaybackSpeed::Times(k))
            .ok_or_else(invalid)
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Stats {
    frames: u64,
    loops: u64,
    steps: u64,
    episodes: u64,
    start: Option<Instant>,
}

#[derive(Resource)]
pub struct PlaybackClock {
    speed: PlaybackSpeed,
    paused: bool,
    /// Wall seconds the last frame of an episode stays up before the next one starts.
    hold: f32,
    /// Game loops owed at `Times(k)`, earned by wall time.
    budget: f64,
    max_seconds: Option<f64>,
    max_episodes: Option<u32>,
    stats: Stats,
}

impl PlaybackClock {
    pub(super) fn new(
        speed: PlaybackSpeed,
        paused: bool,
        max_seconds: Option<f64>,
        max_episodes: Option<u32>,
    ) -> Self {
        Self {
            speed,
            paused,
            hold: 0.0,
            budget: 0.0,
            max_seconds,
            max_episodes,
            stats: Stats::default(),
        }
    }

    pub fn speed(&self) -> PlaybackSpeed {
        self.speed
    }

    pub fn paused(&self) -> bool {
        self.paused
    }

    pub fn toggle_pause(&mut self) {
        self.paused = !self.paused;
    }

    pub fn faster(&mut self) {
        self.speed = self.speed.faster();
    }

    pub fn slower(&mut self) {
        self.speed = self.speed.slower();
    }

    /// Counts a rendered frame; the rates are measured from the first one.
    pub(super) fn count_frame(&mut self) {
        self.stats.frames += 1;
        self.stats.start.get_or_insert_with(Instant::now);
    }

    pub(super) fn count_step(&mut self, game_loops: u32) {
        self.stats.loops += u64::from(game_loops);
        self.stats.steps += 1;
    }

    /// An episode's last frame is up: it stays a moment, longer at real time.
    pub(super) fn count_episode(&mut self) {
        self.stats.episodes += 1;
        self.hold = match self.speed {
            PlaybackSpeed::Times(1) => 1.0,
            PlaybackSpeed::Times(_) => 0.4,
            PlaybackSpeed::Max => 0.0,
        };
    }

    /// Spends `seconds` of an ongoing hold; false when there is none.
    pub(super) fn wait(&mut self, seconds: f32) -> bool {
        if self.hold > 0.0 {
            self.hold -= seconds;
            return true;
        }
        false
    }

    pub(super) fn holding(&self) -> bool {
        self.hold > 0.0
    }

    pub(super) fn end_hold(&mut self) {
        self.hold = 0.0;
    }

    /// Game loops earned by `seconds` of wall time at `Times(k)`.
    pub(super) fn earn(&mut self, seconds: f32) {
        if let PlaybackSpeed::Times(k) = self.speed {
            self.budget += seconds as f64 * k as f64 * GAME_LOOPS_PER_SECOND as f64;
        }
    }

    /// Takes one earned game loop, unless an episode's end is being held.
    pub(super) fn take_loop(&mut self) -> bool {
        if self.budget >= 1.0 && self.hold <= 0.0 {
            self.budget -= 1.0;
            return true;
        }
        false
    }

    /// After a stall (a slow frame, a hold), playback does not race to catch up.
    pub(super) fn cap_budget(&mut self) {
        if let PlaybackSpeed::Times(k) = self.speed {
            self.budget = self.budget.min(k as f64 * 2.0);
        }
    }

    /// Whether `--max-seconds` / `--episodes` say to quit now.
    pub fn limits_reached(&self) -> bool {
        let elapsed = self.stats.start.map_or(0.0, |s| s.elapsed().as_secs_f64());
        self.max_seconds.is_some_and(|m| elapsed >= m)
            || self
                .max_episodes
                .is_some_and(|m| self.stats.episodes >= m as u64)
    }

    /// Frame and game-loop rates since the first frame.
    pub fn report(&self, scenario: &str) -> String {
        let s = self.stats;
        let secs = s.start.map_or(0.0, |t| t.elapsed().as_secs_f64()).max(1e-9);
        format!(
            "{}: {} frames in {secs:.1} s = {:.1} frames/s; {} game loops = {:.0} game loops/s ({:.1}x real time); {} agent steps, {} episodes (speed {})",
            scenario,
            s.frames,
            s.frames as f64 / secs,
            s.loops,
            s.loops as f64 / secs,
            s.loops as f64 / secs / GAME_LOOPS_PER_SECOND as f64,
            s.steps,
            s.episodes,
            self.speed.label()
        )
    }
}
