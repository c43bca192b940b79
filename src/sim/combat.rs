//! Weapons, damage and deaths: attacks with SC2's damage point, resolved in SC2's random
//! order within a game loop (see [`fire_weapons`]).

use std::sync::Arc;

use bevy::prelude::*;
use rand::RngExt;
use rand::seq::SliceRandom;

use super::components::*;
use super::episode::{ActiveScenario, EpisodeState, SimRng};
use super::physics::edge_distance;
use super::{GameLoop, GameLoopSet};
use crate::scenario::{Attributes, UnitType};

pub struct CombatPlugin;

impl Plugin for CombatPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<HitLog>()
            .init_resource::<DamageLog>()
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

/// What one hit did to its victim's life (SC2's `UnitDamaged` event, as map triggers see it).
#[derive(Debug, Clone)]
pub struct DamageEvent {
    pub victim_side: Side,
    pub victim_type: Arc<UnitType>,
    pub life_before: f32,
    /// At least 0.
    pub life_after: f32,
}

/// The episode's damage events since a reader last took them
/// ([`Simulation::take_damage_events`](super::Simulation::take_damage_events)); emptied
/// at each episode start.
#[derive(Resource, Default, Debug)]
pub struct DamageLog(pub Vec<DamageEvent>);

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

/// What a weapon does this loop.
#[derive(Debug, Clone, Copy)]
enum WeaponEvent {
    /// Ready, with its target in range: the attack starts (and the cooldown with it).
    Start { attacker: Entity, victim: Entity },
    /// An attack started earlier reaches its damage point.
    Strike { attacker: Entity, victim: Entity },
    /// A later hit of an attack that strikes more than once.
    FollowUp { attacker: Entity, victim: Entity },
}

type AttackerQuery<'a> = (
    Entity,
    &'a Transform,
    &'a Radius,
    &'a Weapon,
    &'a Target,
    &'a mut WeaponCooldown,
    &'a mut Swing,
    &'a mut Backswing,
    &'a mut FollowUpHits,
);

type VictimQuery<'a> = (
    &'a Side,
    &'a UnitKind,
    &'a Transform,
    &'a Radius,
    &'a UnitAttributes,
    &'a Armour,
    &'a mut Health,
    &'a mut Shields,
    &'a mut LastDamaged,
);

/// The weapons phase. Each weapon's event of the loop (an attack starting, or reaching its
/// damage point) is collected, then they resolve one at a time in a seeded random order, as
/// SC2 updates units in a random order within a game loop: a unit killed earlier in the loop
/// does nothing, and no attack starts or strikes at a unit with no health left. An
/// instant-hit weapon's damage lands as it strikes; missiles (weapons that are not
/// instant-hit) launched this loop land together at its end, so they can overkill. An attack deals nothing when its attacker aims elsewhere by its
/// damage point (ordered away, or retargeted). An attack that strikes leaves its attacker
/// in its backswing. With `loop_order` off, every event is decided from the state at the
/// start of the phase and all damage lands at its end; with `damage_point` off, damage
/// comes as the attack starts.
fn fire_weapons(
    mut attackers: Query<AttackerQuery>,
    mut victims: Query<VictimQuery>,
    scenario: Res<ActiveScenario>,
    episode: Res<EpisodeState>,
    mut rng: ResMut<SimRng>,
    mut hits: ResMut<HitLog>,
    mut damage: ResMut<DamageLog>,
    mut events: Local<Vec<WeaponEvent>>,
    mut in_flight: Local<Vec<(Entity, Entity, Weapon)>>,
) {
    let mechanics = scenario.0.mechanics;
    let now = episode.game_loop;
    let mut logs = (hits.as_mut(), damage.as_mut());
    collect_weapon_events(&mut attackers, &victims, now, &mut events);
    if mechanics.loop_order {
        events.shuffle(&mut rng.0);
    }
    let alive = |victims: &Query<VictimQuery>, unit: Entity| {
        victims
            .get(unit)
            .is_ok_and(|(.., health, _, _)| health.current > 0.0)
    };
    for event in events.drain(..) {
        let (attacker, victim, strikes) = match event {
            WeaponEvent::Start { attacker, victim } => {
                if !alive(&victims, attacker) || !alive(&victims, victim) {
                    continue;
                }
                let Ok((.., weapon, _, mut cooldown, mut swing, _, _)) =
                    attackers.get_mut(attacker)
                else {
                    continue;
                };
                let jitter = rng.0.random_range(COOLDOWN_JITTER) as f32;
                // Keep the fractional remainder so the mean interval equals the base cooldown.
                cooldown.0 += weapon.cooldown_loops + jitter;
                let delay = if mechanics.damage_point {
                    weapon.damage_point_loops
                } else {
                    0
                };
                if delay > 0 {
                    swing.0 = Some((victim, now + delay));
                }
                (attacker, victim, delay == 0)
            }
            WeaponEvent::Strike { attacker, victim } => {
                let Ok((.., target, _, mut swing, _, _)) = attackers.get_mut(attacker) else {
                    continue;
                };
                swing.0 = None;
                let still_aimed = target.0 == Some(victim);
                (attacker, victim, still_aimed && alive(&victims, attacker))
            }
            WeaponEvent::FollowUp { attacker, victim } => {
                let Ok((_, transform, radius, weapon, .., mut follow_up)) =
                    attackers.get_mut(attacker)
                else {
                    continue;
                };
                let weapon = *weapon;
                let Some((_, interval, reach)) = weapon.follow_up else {
                    continue;
                };
                follow_up.0 = match follow_up.0 {
                    Some((v, due, left)) if left > 1 => Some((v, due + interval, left - 1)),
                    _ => None,
                };
                let from = (transform.translation.truncate(), radius.0);
                let within_reach = victims.get(victim).is_ok_and(|(_, _, t, r, ..)| {
                    edge_distance(from.0, from.1, t.translation.truncate(), r.0) <= reach
                });
                if within_reach && alive(&victims, attacker) && alive(&victims, victim) {
                    if mechanics.loop_order {
                        land(&mut victims, &mut logs, now, (attacker, victim, weapon));
                    } else {
                        in_flight.push((attacker, victim, weapon));
                    }
                }
                continue;
            }
        };
        if !strikes {
            continue;
        }
        let Ok((.., weapon, _, _, _, mut backswing, mut follow_up)) = attackers.get_mut(attacker)
        else {
            continue;
        };
        let weapon = *weapon;
        // No weapon fires at a unit with no health left (SC2's target filters exclude the
        // dead): the attack is lost, with nothing to recover from.
        if !alive(&victims, victim) {
            continue;
        }
        if let Some((hits, interval, _)) = weapon.follow_up {
            follow_up.0 = Some((victim, now + interval, hits));
        }
        if !mechanics.loop_order || !weapon.instant_hit {
            in_flight.push((attacker, victim, weapon));
        } else {
            land(&mut victims, &mut logs, now, (attacker, victim, weapon));
        }
        if mechanics.backswing {
            backswing.0 = Some(now + weapon.backswing_loops);
        }
    }
    for missile in in_flight.drain(..) {
        land(&mut victims, &mut logs, now, missile);
    }
}

/// Each weapon's event of this loop, in query order: cooldowns tick down, a hit of a
/// follow-up comes due, a swing reaches its damage point, or a ready weapon with its
/// target in range starts an attack.
fn collect_weapon_events(
    attackers: &mut Query<AttackerQuery>,
    victims: &Query<VictimQuery>,
    now: u32,
    events: &mut Vec<WeaponEvent>,
) {
    events.clear();
    for (attacker, transform, radius, weapon, target, mut cooldown, swing, _, follow_up) in
        attackers.iter_mut()
    {
        if cooldown.0 > 0.0 {
            cooldown.0 -= 1.0;
        }
        // Validation keeps the last later hit before the cooldown ends, so before the next
        // attack can start.
        if let Some((victim, due, _)) = follow_up.0
            && due <= now
        {
            events.push(WeaponEvent::FollowUp { attacker, victim });
        }
        if let Some((victim, due)) = swing.0 {
            // One attack at a time: the damage point is shorter than the cooldown.
            if due <= now {
                events.push(WeaponEvent::Strike { attacker, victim });
            }
            continue;
        }
        let Some(victim) = target.0 else { continue };
        if cooldown.0 > 0.0 {
            continue;
        }
        let Ok((_, _, t, r, ..)) = victims.get(victim) else {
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
        events.push(WeaponEvent::Start { attacker, victim });
    }
}

/// The damage of one attack on its victim (still there), logged for the order rules.
fn land(
    victims: &mut Query<VictimQuery>,
    (hits, damage): &mut (&mut HitLog, &mut DamageLog),
    now: u32,
    (attacker, victim, weapon): (Entity, Entity, Weapon),
) {
    let Ok((side, kind, transform, radius, attributes, armour, mut health, mut shields, mut last)) =
        victims.get_mut(victim)
    else {
        return;
    };
    let (to_shields, to_health) = damage_dealt(&weapon, attributes.0, shields.current, armour.0);
    shields.current -= to_shields;
    let life_before = health.current.max(0.0);
    health.current -= to_health;
    last.0 = Some(now);
    if to_health > 0.0 {
        damage.0.push(DamageEvent {
            victim_side: *side,
            victim_type: kind.0.clone(),
            life_before,
            life_after: health.current.max(0.0),
        });
    }
    hits.0.push(Hit {
        attacker,
        victim,
        victim_side: *side,
        victim_position: transform.translation.truncate(),
        victim_radius: radius.0,
        damage: to_shields + to_health,
    });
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
