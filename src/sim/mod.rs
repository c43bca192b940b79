//! The combat simulator: Bevy plugins, one per concern, run one game loop per pass of the
//! [`GameLoop`] schedule, in the explicit order of [`GameLoopSet`]; the [`EpisodeStart`]
//! schedule sets up each episode. Knows nothing of learning.
//!
//! - `episode`, [`spawn`]: the armies' layouts and spawning, the clock, win / draw / loss
//!   (`outcome`: [`Outcome`], [`OutcomeCounts`]); `components`: what a unit is made of;
//! - `orders`: SC2's order rules (group orders, scan range, call for help, leash);
//! - `movement`, `physics`: steering, and rapier's discs on a plane;
//! - `combat`, `regeneration`: weapons, damage, armour and bonuses; shields and health
//!   coming back;
//! - `opponent`: SC2's built-in opponent;
//! - `simulation`: [`Simulation`], the headless handle the other layers drive;
//! - `idle`: episodes with idle player units ([`play_idle`], what `simulate` prints).

mod combat;
mod components;
mod episode;
mod idle;
mod movement;
mod opponent;
mod orders;
mod outcome;
mod physics;
mod regeneration;
mod simulation;
pub mod spawn;

use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;

pub use combat::{CombatPlugin, DamageEvent, DamageLog, Hit, HitLog, damage_dealt};
pub use components::*;
pub use episode::{ActiveScenario, EpisodePlugin, EpisodeState, EpisodeStatus, SimRng};
pub use idle::{IdleReport, play_idle};
pub use movement::MovementPlugin;
pub use opponent::BuiltInOpponentPlugin;
pub use orders::{
    ARRIVAL_SLACK, CHASE_DROP, FORMATION_BOX, OrdersPlugin, group_goals, group_goals_on_map,
};
pub use outcome::{Outcome, OutcomeCounts};
pub use physics::{PhysicsPlugin, edge_distance};
pub use regeneration::RegenerationPlugin;
pub use simulation::{OrderError, Simulation, SimulationOptions, UnitState};

/// SC2's "faster" game speed.
pub const GAME_LOOPS_PER_SECOND: f32 = 22.4;
pub const LOOP_SECONDS: f32 = 1.0 / GAME_LOOPS_PER_SECOND;

/// One pass = one game loop.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct GameLoop;

/// Runs once at the start of every episode: clears the field and spawns the armies.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct EpisodeStart;

/// The phases of one game loop, in order. Physics (rapier's own sets) runs between
/// `Movement` and `Weapons`.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum GameLoopSet {
    /// Order rules and target acquisition.
    Orders,
    /// Velocities toward goals.
    Movement,
    /// Attacks and damage.
    Weapons,
    /// Shield and zerg regeneration.
    Regeneration,
    /// Units at 0 health leave the field.
    Deaths,
    /// Win / draw / loss and the time limit.
    EpisodeCheck,
}

/// The phases of an episode start, in order.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum EpisodeStartSet {
    /// A new physics world (so that an episode does not depend on the ones before).
    Physics,
    Spawn,
    /// Opening orders (the built-in opponent's attack-move).
    Opening,
}

/// Finishes a headless app: one `update` runs the startup schedules (rapier creates its
/// context there); from then on the driver runs [`GameLoop`] itself.
pub fn start_headless(app: &mut App) {
    app.finish();
    app.cleanup();
    app.update();
}

/// The [`GameLoop`] schedule, taken out of the world's `Schedules` once: running it from
/// there (take it out, run, put it back, by label) cost every loop as much as a system.
pub struct GameLoopRunner(Schedule);

impl GameLoopRunner {
    pub fn take(world: &mut World) -> Self {
        Self(
            world
                .resource_mut::<Schedules>()
                .remove(GameLoop)
                .expect("GameLoopPlugin creates the schedule"),
        )
    }

    /// One game loop, plus the tracker upkeep that `App::update` would otherwise do
    /// (keeps change detection and removal buffers bounded).
    pub fn run(&mut self, world: &mut World) {
        self.0.run(world);
        world.clear_trackers();
    }
}

/// Despawns every entity matching the filter `F` (e.g. `With<Side>`: every unit).
pub fn despawn_all<F: bevy::ecs::query::QueryFilter>(world: &mut World) {
    let doomed: Vec<Entity> = world.query_filtered::<Entity, F>().iter(world).collect();
    for entity in doomed {
        world.despawn(entity);
    }
}

/// Every plugin of the headless simulation except the opponent, which is pluggable.
pub struct SimulationPlugins;

impl PluginGroup for SimulationPlugins {
    fn build(self) -> bevy::app::PluginGroupBuilder {
        bevy::app::PluginGroupBuilder::start::<Self>()
            .add(GameLoopPlugin)
            .add(PhysicsPlugin)
            .add(EpisodePlugin)
            .add(OrdersPlugin)
            .add(MovementPlugin)
            .add(CombatPlugin)
            .add(RegenerationPlugin)
    }
}

/// Creates the two schedules and fixes the order of the phases, rapier's included.
pub struct GameLoopPlugin;

impl Plugin for GameLoopPlugin {
    fn build(&self, app: &mut App) {
        use bevy_rapier2d::plugin::PhysicsSet;
        app.init_schedule(GameLoop).init_schedule(EpisodeStart);
        app.configure_sets(
            GameLoop,
            (
                GameLoopSet::Orders,
                GameLoopSet::Movement,
                PhysicsSet::SyncBackend,
                PhysicsSet::StepSimulation,
                PhysicsSet::Writeback,
                GameLoopSet::Weapons,
                GameLoopSet::Regeneration,
                GameLoopSet::Deaths,
                GameLoopSet::EpisodeCheck,
            )
                .chain(),
        );
        app.configure_sets(
            EpisodeStart,
            (
                EpisodeStartSet::Physics,
                EpisodeStartSet::Spawn,
                EpisodeStartSet::Opening,
            )
                .chain(),
        );
    }
}
