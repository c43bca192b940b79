//! The driver: steps the environment with the pilot's actions at the chosen speed and
//! hands the display one frame per game loop (each agent step's `step_mul` loops are
//! captured as the environment plays them). Episodes follow one another on one
//! environment; every episode is recorded (in memory, and to a file with `--record`), which
//! is also how "restart episode" rebuilds the exact state before it.
//!
//! Its state is one resource per concern, so that each system borrows only what it reads:
//! the [`Game`] (environment, pilot, queued frames), the [`PlaybackClock`], the
//! [`Scoreboard`], the [`RecordingSink`], [`HotReload`], the [`ReplayCheck`], the
//! [`HudMessages`] and what is [`Shown`]. [`Driving`] writes to them all.

mod clock;
mod driving;
mod game;
mod hot_reload;
mod messages;
mod recording_sink;
mod replay_check;
mod scoreboard;
mod shown;

use std::path::PathBuf;

use bevy::prelude::*;

pub use clock::{PlaybackClock, PlaybackSpeed};
pub use driving::{DriverMut, Driving};
pub use game::{Frame, Game, StepView};
pub use hot_reload::HotReload;
pub use messages::HudMessages;
pub use recording_sink::RecordingSink;
pub use replay_check::{ReplayCheck, ReplayInfo};
pub use scoreboard::Scoreboard;
pub use shown::{Flash, Shown};

use super::layout::FieldLayout;
use super::pilot::Pilot;
use crate::env::Env;
use crate::recording::ScenarioSource;
use crate::scenario::UnitTypes;

pub struct DriverConfig {
    pub source: ScenarioSource,
    pub unit_types: UnitTypes,
    pub seed: u64,
    pub pilot: Pilot,
    pub speed: PlaybackSpeed,
    pub paused: bool,
    /// Write the recording here after every episode.
    pub record: Option<PathBuf>,
    /// Reload the scenario file when it changes (between episodes).
    pub hot_reload: bool,
    pub replay: Option<ReplayInfo>,
    /// Quit after this many seconds / episodes, printing frame and game-loop rates.
    pub max_seconds: Option<f64>,
    pub max_episodes: Option<u32>,
    /// Play on this environment (e.g. a hand-built state) instead of a fresh one.
    pub env: Option<Env>,
}

impl DriverConfig {
    pub fn new(source: ScenarioSource, pilot: Pilot) -> Self {
        Self {
            source,
            unit_types: UnitTypes::shipped(),
            seed: 0,
            pilot,
            speed: PlaybackSpeed::Times(1),
            paused: false,
            record: None,
            hot_reload: false,
            replay: None,
            max_seconds: None,
            max_episodes: None,
            env: None,
        }
    }
}

/// The driver's resources, built from a config, before they go into the app.
pub struct Driver {
    game: Game,
    clock: PlaybackClock,
    sink: RecordingSink,
    reload: HotReload,
    replay: ReplayCheck,
    shown: Shown,
}

impl Driver {
    pub fn new(config: DriverConfig) -> anyhow::Result<Self> {
        let game = Game::new(
            config.pilot,
            &config.source.scenario,
            config.seed,
            config.env,
        )?;
        let sink = RecordingSink::new(config.record, &config.source, &game);
        let shown = Shown::new(FieldLayout::new(*game.camera()));
        // A replay plays the scenario it recorded, whatever the file says now.
        let hot_reload = config.hot_reload && config.replay.is_none();
        Ok(Self {
            clock: PlaybackClock::new(
                config.speed,
                config.paused,
                config.max_seconds,
                config.max_episodes,
            ),
            reload: HotReload::new(config.source, config.unit_types, hot_reload),
            replay: ReplayCheck::new(config.replay),
            game,
            sink,
            shown,
        })
    }

    pub fn title(&self) -> String {
        self.game.title(self.replay.file())
    }

    pub fn insert_into(self, world: &mut World) {
        world.insert_resource(self.game);
        world.insert_resource(self.clock);
        world.insert_resource(Scoreboard::default());
        world.insert_resource(self.sink);
        world.insert_resource(self.reload);
        world.insert_resource(self.replay);
        world.insert_resource(HudMessages::default());
        world.insert_resource(self.shown);
    }
}

pub struct DriverPlugin;

impl Plugin for DriverPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            Update,
            (poll_scenario, drive).chain().in_set(ViewerSet::Drive),
        )
        .add_systems(Last, report_on_exit)
        .configure_sets(
            Update,
            (ViewerSet::Input, ViewerSet::Drive, ViewerSet::Draw).chain(),
        );
    }
}

/// The viewer's phases within a frame.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum ViewerSet {
    Input,
    Drive,
    Draw,
}

fn poll_scenario(
    mut reload: ResMut<HotReload>,
    mut messages: ResMut<HudMessages>,
    time: Res<Time>,
    mut last: Local<f32>,
) {
    if time.elapsed_secs() - *last >= 0.5 {
        *last = time.elapsed_secs();
        if let Some(line) = reload.poll() {
            messages.say(line);
        }
    }
}

fn drive(mut driving: Driving, time: Res<Time>, mut exit: MessageWriter<AppExit>) {
    driving.tick(time.delta_secs());
    if driving.limits_reached() {
        exit.write(AppExit::Success);
    }
}

fn report_on_exit(
    clock: Res<PlaybackClock>,
    game: Res<Game>,
    mut exits: MessageReader<AppExit>,
    mut done: Local<bool>,
) {
    if exits.read().next().is_some() && !*done {
        *done = true;
        println!("{}", clock.report(&game.scenario().name));
    }
}
