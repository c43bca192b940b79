//! Weapons, damage and deaths.
//!
//! All attacks of a loop are decided from the state at the start of the phase and then
//! applied together, so two units can kill each other in the same loop (a draw).

use bevy::prelude::*;
use rand::RngExt;

use super::components::*;
use super::episode::{EpisodeState, SimRng};
use super::physics::edge_distance;
use super::{GameLoop, GameLoopSet};
use crate::scenario::Attributes;

pub struct CombatPlugin;

impl Plugin for CombatPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<HitLog>()
            .add_systems(GameLoop, fire_weapons.in_set(GameLoopSet::Weapons))
            .add_systems(
                GameLoop,
                // Despawning goes through commands, whose flush costs a loop as much as
                // a system: run only when there is someone to remove.
                remove_dead.run_if(any_dead).in_set(GameLoopSet::Deaths),
            );
    }
}

/// One attack that landed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub attacker: Entity,
    pub victim: Entity,
    pub victim_side: Side,
    pub victim_position: Vec2,
    pub victim_radius: f32,
    pub damage: f32,
}

/// This loop's hits; the order rules read them next loop (units respond to attackers).
#[derive(Resource, Default, Debug)]
pub struct HitLog(pub Vec<Hit>);

/// Cooldown jitter in game loops, inclusive (SC2 randomises attack timing).
pub const COOLDOWN_JITTER: std::ops::RangeInclusive<i32> = -1..=2;

/// SC2 damage: base + bonus against the target's attribute; shields absorb first
/// (shield armour 0); what reaches health is reduced by armour, to no less than 0.5.
/// Returns (shield damage, health damage).
pub fn damage_dealt(weapon: &Weapon, target: Attributes, shields: f32, armour: f32) -> (f32, f32) {
    let bonus = weapon
        .bonus
        .filter(|(a, _)| target.contains(*a))
        .map_or(0.0, |(_, b)| b);
    let raw = weapon.damage + bonus;
    let to_shields = raw.min(shields.max(0.0));
    let rest = raw - to_shields;
    let to_health = if rest > 0.0 {
        (rest - armour).max(0.5)
    } else {
        0.0
    };
    (to_shields, to_health)
}

fn fire_weapons(
    mut attackers: Query<(
        Entity,
        &Transform,
        &Radius,
        &Weapon,
        &Target,
        &mut WeaponCooldown,
    )>,
    mut victims: Query<(
        &Side,
        &Transform,
        &Radius,
        &UnitAttributes,
        &Armour,
        &mut Health,
        &mut Shields,
        &mut LastDamaged,
    )>,
    episode: Res<EpisodeState>,
    mut rng: ResMut<SimRng>,
    mut hits: ResMut<HitLog>,
    mut attacks: Local<Vec<(Entity, Entity, Weapon)>>,
) {
    attacks.clear();
    for (entity, transform, radius, weapon, target, mut cooldown) in &mut attackers {
        if cooldown.0 > 0.0 {
            cooldown.0 -= 1.0;
        }
        let Some(victim) = target.0 else { continue };
        if cooldown.0 > 0.0 {
            continue;
        }
        let Ok((_, t, r, ..)) = victims.get(victim) else {
            continue;
        };
        if edge_distance(
            transform.translation.truncate(),
            radius.0,
            t.translation.truncate(),
            r.0,
        ) > weapon.range
        {
            continue;
        }
        let jitter = rng.0.random_range(COOLDOWN_JITTER) as f32;
        // Keep the fractional remainder so the mean interval equals the base cooldown.
        cooldown.0 += weapon.cooldown_loops + jitter;
        attacks.push((entity, victim, *weapon));
    }
    for (attacker, victim, weapon) in attacks.drain(..) {
        let Ok((side, transform, radius, attributes, armour, mut health, mut shields, mut last)) =
            victims.get_mut(victim)
        else {
            continue;
        };
        let (to_shields, to_health) =
            damage_dealt(&weapon, attributes.0, shields.current, armour.0);
        shields.current -= to_shields;
        health.current -= to_health;
        last.0 = Some(episode.game_loop);
        hits.0.push(Hit {
            attacker,
            victim,
            victim_side: *side,
            victim_position: transform.translation.truncate(),
            victim_radius: radius.0,
            damage: to_shields + to_health,
        });
    }
}

fn any_dead(units: Query<&Health>) -> bool {
    units.iter().any(|health| health.current <= 0.0)
}

fn remove_dead(mut commands: Commands, units: Query<(Entity, &Health)>) {
    for (entity, health) in &units {
        if health.current <= 0.0 {
            commands.entity(entity).despawn();
        }
    }
}
