//! Driving: playing agent steps and putting their game loops up, at the clock's pace,
//! episode after episode. The only part that writes to all the others.

use std::time::Instant;

use bevy::ecs::system::{SystemParam, SystemState};
use bevy::prelude::*;

use super::clock::{PlaybackClock, PlaybackSpeed};
use super::game::{Frame, Game};
use super::hot_reload::HotReload;
use super::messages::HudMessages;
use super::recording_sink::RecordingSink;
use super::replay_check::ReplayCheck;
use super::scoreboard::Scoreboard;
use super::shown::Shown;
use crate::recording::ScenarioSource;
use crate::viewer::layout::FieldLayout;

/// All the driver's parts, for the systems that step it (the frame's drive, the keyboard's
/// single step and restart); every other system reads only the parts it shows.
#[derive(SystemParam)]
pub struct Driving<'w> {
    game: ResMut<'w, Game>,
    clock: ResMut<'w, PlaybackClock>,
    score: ResMut<'w, Scoreboard>,
    sink: ResMut<'w, RecordingSink>,
    reload: ResMut<'w, HotReload>,
    replay: ResMut<'w, ReplayCheck>,
    messages: ResMut<'w, HudMessages>,
    shown: ResMut<'w, Shown>,
}

impl Driving<'_> {
    pub fn clock(&mut self) -> &mut PlaybackClock {
        &mut self.clock
    }

    pub fn limits_reached(&self) -> bool {
        self.clock.limits_reached()
    }

    /// Nothing more to play: the replay has ended, or the player failed.
    fn stopped(&self) -> bool {
        self.replay.finished() || self.messages.error().is_some()
    }

    /// Advances by `seconds` of wall time at the current speed.
    pub fn tick(&mut self, seconds: f32) {
        self.clock.count_frame();
        if self.stopped() || self.clock.paused() || self.clock.wait(seconds) {
            return;
        }
        match self.clock.speed() {
            PlaybackSpeed::Max => {
                // Whole agent steps for at most ~15 ms, so that the window stays responsive.
                let start = Instant::now();
                while !self.stopped() && !self.clock.holding() {
                    self.play_step();
                    if start.elapsed().as_secs_f64() > 0.015 || self.limits_reached() {
                        break;
                    }
                }
                self.clock.end_hold();
            }
            PlaybackSpeed::Times(_) => {
                self.clock.earn(seconds);
                while !self.stopped() && self.clock.take_loop() {
                    self.show_next_frame();
                    if self.limits_reached() {
                        break;
                    }
                }
                self.clock.cap_budget();
            }
        }
    }

    /// Shows the next game loop, playing the next agent step when none is queued.
    pub fn show_next_frame(&mut self) {
        if !self.game.has_frames() {
            self.compute_step();
        }
        if let Some(frame) = self.game.next_frame() {
            self.apply(frame);
        }
    }

    /// Plays the rest of the current agent step (or the next one) at once: single-step.
    pub fn play_step(&mut self) {
        if !self.game.has_frames() {
            self.compute_step();
        }
        while let Some(frame) = self.game.next_frame() {
            let end = frame.step_end;
            self.apply(frame);
            if end {
                break;
            }
        }
    }

    fn compute_step(&mut self) {
        if self.stopped() {
            return;
        }
        if self.game.between_episodes() {
            self.start_episode();
        } else if let Err(e) = self.agent_step() {
            self.messages.fail(e);
        }
    }

    fn start_episode(&mut self) {
        if let Some(line) = self.replay.finish_if_done(self.sink.episodes().len()) {
            eprintln!("{line}");
            self.messages.say(line);
            return;
        }
        if let Some(next) = self.reload.take_pending() {
            self.switch_scenario(next);
        }
        self.game.reset();
    }

    /// Hot reload: the next episodes play `next` (a new recording segment with `--record`).
    fn switch_scenario(&mut self, next: ScenarioSource) {
        if let Err(e) = self.game.switch(&next.scenario) {
            self.reload.reject(e);
            return;
        }
        self.shown.set_layout(FieldLayout::new(*self.game.camera()));
        self.reload.accept(next);
        self.sink.start_segment(self.reload.source(), &self.game);
        self.score.start_segment();
        let mut line = format!("reloaded {}", self.reload.source().arg);
        if let Some(path) = self.sink.file() {
            line += &format!("; recording continues in {}", path.display());
        }
        self.messages.say(line);
    }

    fn agent_step(&mut self) -> anyhow::Result<()> {
        let capture = self.clock.speed() != PlaybackSpeed::Max;
        let step = self.game.step(self.sink.episodes().len(), capture)?;
        self.clock.count_step(step.game_loops);
        self.sink.step(&step.action, step.reward);
        if let Some(outcome) = step.outcome {
            self.sink.finish(self.game.env_mut(), outcome);
            self.end_of_episode_checks()?;
        }
        self.game.queue(step.frames);
        Ok(())
    }

    fn end_of_episode_checks(&mut self) -> anyhow::Result<()> {
        let done = self.sink.episodes().len();
        let got = self.sink.episodes().last().expect("just finished");
        if let Some(line) = self.replay.check(done, got)? {
            self.messages.say(line);
        }
        self.sink.save()
    }

    fn apply(&mut self, frame: Frame) {
        if frame.start {
            self.score.start_episode();
        }
        self.score.add_reward(frame.reward);
        if let Some(outcome) = frame.outcome {
            self.score.record(outcome);
            self.clock.count_episode();
        }
        self.shown.show(frame);
    }

    /// Plays the current episode again from its first step: the environment is rebuilt
    /// from the scenario and seed and the episodes before it are replayed headlessly. Between
    /// episodes, the one just finished restarts.
    pub fn restart(&mut self) {
        if !self.game.rebuildable() {
            self.messages
                .say("this state was built by hand: it cannot be restarted");
            return;
        }
        let mut keep = self.sink.episodes().len();
        if self.game.between_episodes()
            && keep > 0
            && let Some(o) = self.score.last_outcome()
        {
            // Between episodes: the one just shown restarts.
            keep -= 1;
            self.score.undo(o);
        }
        let prefix = self.sink.actions(keep);
        self.game.rebuild(&prefix);
        self.sink.truncate(keep);
        self.shown.clear_flashes();
        self.replay.resume();
        self.messages.clear_error();
        self.clock.end_hold();
        self.score.rewind(keep);
        self.messages
            .say(format!("restarted episode {}", self.score.episode() + 1));
        self.show_next_frame();
    }
}

/// The driver of an app that is not running (offscreen rendering, tests): steps it by hand.
pub struct DriverMut<'w> {
    world: &'w mut World,
}

impl<'w> DriverMut<'w> {
    pub fn new(world: &'w mut World) -> Self {
        Self { world }
    }

    pub fn show_next_frame(&mut self) {
        self.drive(|d| d.show_next_frame());
    }

    pub fn play_step(&mut self) {
        self.drive(|d| d.play_step());
    }

    pub fn restart(&mut self) {
        self.drive(|d| d.restart());
    }

    pub fn title(&self) -> String {
        let replay = self.world.resource::<ReplayCheck>().file();
        self.world.resource::<Game>().title(replay)
    }

    pub fn shown(&self) -> &Shown {
        self.world.resource::<Shown>()
    }

    fn drive<R>(&mut self, f: impl FnOnce(&mut Driving<'_>) -> R) -> R {
        let mut state = SystemState::<Driving>::new(self.world);
        let mut driving = state
            .get_mut(self.world)
            .expect("the driver's resources are in the app");
        f(&mut driving)
    }
}
