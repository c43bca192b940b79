//! The headless facade a driver (the environment layer, a benchmark, a test) uses:
//! create from a scenario and seed, give orders, advance game loops, read the state.

use std::sync::Arc;

use rand_pcg::Pcg64Mcg;

use bevy::ecs::query::QueryState;
use bevy::prelude::*;

use super::components::*;
use bevy_rapier2d::plugin::context::RapierRigidBodySet;

use super::combat::{DamageEvent, DamageLog};
use super::episode::{ActiveScenario, EpisodeState, EpisodeStatus, SimRng, unit_bundle};
use super::orders::group_goals_on_map;
use super::{
    BuiltInOpponentPlugin, EpisodeStart, GameLoopRunner, SimulationPlugins, despawn_all,
    start_headless,
};
use crate::scenario::{Scenario, UnitType};
use crate::stable_hash::Fnv1a;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimulationOptions {
    /// SC2's built-in opponent drives the enemy side; off, the enemy's units only follow
    /// orders given through [`Simulation::order`] (e.g. a scripted player's).
    pub built_in_opponent: bool,
}

impl Default for SimulationOptions {
    fn default() -> Self {
        Self {
            built_in_opponent: true,
        }
    }
}

/// A unit as a reader sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitState {
    pub entity: Entity,
    pub side: Side,
    pub unit_type: Arc<UnitType>,
    pub position: Vec2,
    pub radius: f32,
    pub health: Health,
    pub shields: Shields,
    pub order: Order,
    pub target: Option<Entity>,
    pub weapon_cooldown: f32,
    pub selected: bool,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrderError {
    #[error("unit {0} does not exist (dead, or from another episode)")]
    NoSuchUnit(Entity),
    #[error("attack target {0} does not exist (dead, or from another episode)")]
    NoSuchTarget(Entity),
    #[error("unit {0} cannot attack itself")]
    SelfTarget(Entity),
    #[error("point ({0}, {1}) is not finite")]
    BadPoint(f32, f32),
}

type UnitQuery = (
    Entity,
    &'static Side,
    &'static UnitKind,
    &'static Transform,
    &'static Radius,
    &'static Health,
    &'static Shields,
    &'static Order,
    &'static Target,
    &'static WeaponCooldown,
    &'static Selected,
);

/// Holds the `World` of a built app (schedules included) rather than the `App`, whose
/// runner is not `Send`: a simulation can then move to whichever thread steps it.
pub struct Simulation {
    world: World,
    game_loop: GameLoopRunner,
    units: QueryState<UnitQuery>,
    scenario: Arc<Scenario>,
    /// The random stream as the current episode started: with it and the episode's
    /// orders, the episode can be played again in another simulation.
    episode_rng: Pcg64Mcg,
}

impl Simulation {
    pub fn new(scenario: Scenario, seed: u64) -> Self {
        Self::with_options(scenario, seed, SimulationOptions::default())
    }

    pub fn with_options(scenario: Scenario, seed: u64, options: SimulationOptions) -> Self {
        let scenario = Arc::new(scenario);
        let mut app = App::new();
        app.insert_resource(ActiveScenario(scenario.clone()))
            .insert_resource(SimRng::new(seed))
            .add_plugins(SimulationPlugins);
        if options.built_in_opponent {
            app.add_plugins(BuiltInOpponentPlugin);
        }
        start_headless(&mut app);
        let mut world = std::mem::take(app.world_mut());
        let game_loop = GameLoopRunner::take(&mut world);
        let units = world.query::<UnitQuery>();
        let episode_rng = world.resource::<SimRng>().0.clone();
        let mut sim = Self {
            world,
            game_loop,
            units,
            scenario,
            episode_rng,
        };
        sim.reset();
        sim
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Starts a new episode with a new random layout.
    pub fn reset(&mut self) {
        self.episode_rng = self.world.resource::<SimRng>().0.clone();
        self.world.run_schedule(EpisodeStart);
    }

    /// The random stream's state when the current episode started.
    pub fn episode_rng(&self) -> &Pcg64Mcg {
        &self.episode_rng
    }

    /// Starts an episode from a random stream state that [`episode_rng`](Self::episode_rng)
    /// returned, here or in another simulation of the same scenario: given the same
    /// orders, it plays as that episode did (the world keeps nothing else across episodes).
    pub fn reset_from(&mut self, rng: Pcg64Mcg) {
        self.world.resource_mut::<SimRng>().0 = rng;
        self.reset();
    }

    /// Runs up to `loops` game loops, stopping early when the episode ends. Called on a
    /// finished episode, it first starts the next one (automatic reset).
    pub fn advance(&mut self, loops: u32) -> EpisodeStatus {
        self.advance_observed(loops, &mut |_: &mut Simulation| {})
    }

    /// [`advance`](Self::advance), calling `after_loop` after every game loop (the viewer
    /// reads each loop's units and [`HitLog`](super::HitLog) this way).
    pub fn advance_observed(
        &mut self,
        loops: u32,
        after_loop: &mut dyn FnMut(&mut Simulation),
    ) -> EpisodeStatus {
        if self.status() != EpisodeStatus::Running {
            self.reset();
        }
        for _ in 0..loops {
            self.game_loop.run(&mut self.world);
            after_loop(self);
            if self.status() != EpisodeStatus::Running {
                break;
            }
        }
        self.status()
    }

    pub fn status(&self) -> EpisodeStatus {
        self.episode().status
    }

    pub fn episode(&self) -> &EpisodeState {
        self.world.resource::<EpisodeState>()
    }

    pub fn order(&mut self, unit: Entity, order: Order) -> Result<(), OrderError> {
        match order {
            Order::Move(p) | Order::AttackMove(p) if !p.is_finite() => {
                return Err(OrderError::BadPoint(p.x, p.y));
            }
            Order::AttackUnit(t) if t == unit => return Err(OrderError::SelfTarget(unit)),
            Order::AttackUnit(t) if self.world.get::<Side>(t).is_none() => {
                return Err(OrderError::NoSuchTarget(t));
            }
            _ => {}
        }
        let world = &mut self.world;
        let mut current = world
            .get_mut::<Order>(unit)
            .ok_or(OrderError::NoSuchUnit(unit))?;
        *current = order;
        // A new order ends the backswing of the unit's last attack.
        if let Some(mut backswing) = world.get_mut::<Backswing>(unit) {
            backswing.set_if_neq(Backswing(None));
        }
        Ok(())
    }

    /// One order given to all of `units` at once, as SC2 treats a command to a selection:
    /// a point order keeps a compact group's formation (see [`group_goals`](super::group_goals)), an
    /// AttackUnit is the same target for all (a unit never attacks itself: it is left
    /// out). Checked whole first: an error changes nothing.
    pub fn order_group(&mut self, units: &[Entity], order: Order) -> Result<(), OrderError> {
        let mut circles = Vec::with_capacity(units.len());
        for &unit in units {
            let (Some(transform), Some(radius)) = (
                self.world.get::<Transform>(unit),
                self.world.get::<Radius>(unit),
            ) else {
                return Err(OrderError::NoSuchUnit(unit));
            };
            circles.push((transform.translation.truncate(), radius.0));
        }
        let orders: Vec<Order> = match order {
            Order::Move(p) | Order::AttackMove(p) if !p.is_finite() => {
                return Err(OrderError::BadPoint(p.x, p.y));
            }
            Order::Move(p) => group_goals_on_map(&circles, p, &self.scenario)
                .into_iter()
                .map(Order::Move)
                .collect(),
            Order::AttackMove(p) => group_goals_on_map(&circles, p, &self.scenario)
                .into_iter()
                .map(Order::AttackMove)
                .collect(),
            Order::AttackUnit(t) if self.world.get::<Side>(t).is_none() => {
                return Err(OrderError::NoSuchTarget(t));
            }
            Order::AttackUnit(_) | Order::Idle => vec![order; units.len()],
        };
        for (&unit, order) in units.iter().zip(orders) {
            if order != Order::AttackUnit(unit) {
                self.order(unit, order)?;
            }
        }
        Ok(())
    }

    /// The damage events since the last call (or the episode's start), swapped into `into`
    /// (emptied first): what map triggers on `UnitDamaged` see.
    pub fn take_damage_events(&mut self, into: &mut Vec<DamageEvent>) {
        into.clear();
        std::mem::swap(into, &mut self.world.resource_mut::<DamageLog>().0);
    }

    pub fn set_selected(&mut self, unit: Entity, selected: bool) -> Result<(), OrderError> {
        let mut current = self
            .world
            .get_mut::<Selected>(unit)
            .ok_or(OrderError::NoSuchUnit(unit))?;
        current.set_if_neq(Selected(selected));
        Ok(())
    }

    /// Removes every unit (for hand-built situations; the episode keeps running).
    pub fn clear_units(&mut self) {
        despawn_all::<With<Side>>(&mut self.world);
    }

    /// Places one idle unit (for hand-built situations: tests, tutorials, the viewer).
    pub fn spawn_unit(&mut self, unit_type: &UnitType, side: Side, position: Vec2) -> Entity {
        self.world
            .spawn(unit_bundle(&Arc::new(unit_type.clone()), side, position))
            .id()
    }

    /// Bodies in the rapier world (units and map edges), to check that removals reach physics.
    pub fn physics_bodies(&mut self) -> usize {
        let world = &mut self.world;
        world
            .query::<&RapierRigidBodySet>()
            .iter(world)
            .map(|set| set.bodies.len())
            .sum()
    }

    /// All living units, in a deterministic order.
    pub fn units(&mut self) -> Vec<UnitState> {
        let mut units: Vec<UnitState> = self
            .units
            .iter(&self.world)
            .map(
                |(
                    entity,
                    side,
                    kind,
                    transform,
                    radius,
                    health,
                    shields,
                    order,
                    target,
                    cooldown,
                    selected,
                )| UnitState {
                    entity,
                    side: *side,
                    unit_type: kind.0.clone(),
                    position: transform.translation.truncate(),
                    radius: radius.0,
                    health: *health,
                    shields: *shields,
                    order: *order,
                    target: target.0,
                    weapon_cooldown: cooldown.0,
                    selected: selected.0,
                },
            )
            .collect();
        // Query order is spawn order within an episode; entity ids are not (they are
        // recycled from the episodes before).
        units.sort_by_key(|u| u.side);
        units
    }

    /// A hash of every unit's position, health, shields and cooldown: equal hashes over a
    /// whole episode mean a bit-identical trajectory.
    pub fn state_hash(&mut self) -> u64 {
        let mut hash = Fnv1a::new();
        let episode = self.episode().clone();
        hash.u64(episode.index.into()).u64(episode.game_loop.into());
        // Units in spawn order: entity ids are recycled from earlier episodes.
        for (i, u) in self.units().iter().enumerate() {
            hash.u64(i as u64).u64(u.side as u64);
            for x in [
                u.position.x,
                u.position.y,
                u.health.current,
                u.shields.current,
                u.weapon_cooldown,
            ] {
                hash.f32(x);
            }
        }
        hash.finish()
    }

    /// Direct access for layers built on top (the environment, the viewer).
    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }
}
