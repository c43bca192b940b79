//! SC2 order semantics and target acquisition, decided once per game loop.
//!
//! - Idle: acquires enemies within its acquire range, or whoever attacked it or an ally
//!   within its help radius; chases within its leash from home, then walks back.
//! - Move: goes to the point ignoring enemies; idle on arrival.
//! - AttackMove: engages enemies met on the way (those that can fight back first, then the
//!   nearest; keeps a target while it stays in weapon range); idle on arrival.
//! - AttackUnit: that unit and nothing else, friend or foe, until it dies; then idle.

use bevy::prelude::*;

use super::combat::HitLog;
use super::components::*;
use super::physics::edge_distance;
use super::{GameLoop, GameLoopSet};

pub struct OrdersPlugin;

impl Plugin for OrdersPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(GameLoop, resolve_orders.in_set(GameLoopSet::Orders));
    }
}

/// A point counts as reached within this distance plus the unit's radius, so that a group
/// sent to one point settles instead of pushing for the exact spot forever.
pub const ARRIVAL_SLACK: f32 = 0.1;

pub fn arrived(position: Vec2, radius: f32, goal: Vec2) -> bool {
    position.distance(goal) <= radius + ARRIVAL_SLACK
}

/// What the order rules need to know about every unit, taken before any order changes.
#[derive(Clone, Copy)]
struct Seen {
    entity: Entity,
    side: Side,
    position: Vec2,
    radius: f32,
    armed: bool,
}

fn resolve_orders(
    mut units: Query<(
        Entity,
        &Side,
        &Transform,
        &Radius,
        &Weapon,
        &Awareness,
        &mut Order,
        &mut Target,
        &mut Home,
    )>,
    mut hits: ResMut<HitLog>,
    mut seen: Local<Vec<Seen>>,
) {
    seen.clear();
    seen.extend(
        units
            .iter()
            .map(|(entity, side, transform, radius, weapon, ..)| Seen {
                entity,
                side: *side,
                position: transform.translation.truncate(),
                radius: radius.0,
                armed: weapon.damage > 0.0,
            }),
    );
    seen.sort_unstable_by_key(|s| s.entity);
    let find = |e: Entity| {
        seen.binary_search_by_key(&e, |s| s.entity)
            .ok()
            .map(|i| seen[i])
    };

    for (entity, side, transform, radius, weapon, awareness, mut order, mut target, mut home) in
        &mut units
    {
        let me = Seen {
            entity,
            side: *side,
            position: transform.translation.truncate(),
            radius: radius.0,
            armed: weapon.damage > 0.0,
        };
        let current = target.0.and_then(find);
        let in_weapon_range =
            |t: &Seen| edge_distance(me.position, me.radius, t.position, t.radius) <= weapon.range;
        // Best enemy within acquire range: armed ones first, then the nearest (ties: entity order).
        let acquire = || {
            seen.iter()
                .filter(|s| s.side != me.side)
                .map(|s| {
                    (
                        s,
                        edge_distance(me.position, me.radius, s.position, s.radius),
                    )
                })
                .filter(|(_, d)| *d <= awareness.acquire_range)
                .min_by(|(a, da), (b, db)| b.armed.cmp(&a.armed).then(da.total_cmp(db)))
                .map(|(s, _)| s.entity)
        };
        // An attacker of this unit or of an ally close by ("call for help").
        let attacker = || {
            hits.0.iter().find_map(|hit| {
                let near = hit.victim == me.entity
                    || (hit.victim_side == me.side
                        && hit.victim_position.distance(me.position) <= awareness.help_radius);
                let alive = find(hit.attacker).is_some_and(|a| a.side != me.side);
                (near && alive).then_some(hit.attacker)
            })
        };

        let (next_order, next_target) = match *order {
            Order::AttackUnit(t) => match find(t) {
                Some(_) if t != entity => (Order::AttackUnit(t), Some(t)),
                _ => (Order::Idle, None),
            },
            Order::Move(goal) => {
                if arrived(me.position, me.radius, goal) {
                    (Order::Idle, None)
                } else {
                    (Order::Move(goal), None)
                }
            }
            Order::AttackMove(goal) => {
                let keep = current
                    .filter(|t| t.side != me.side && in_weapon_range(t))
                    .map(|t| t.entity);
                let chosen = keep.or_else(acquire).or_else(attacker);
                if chosen.is_none() && arrived(me.position, me.radius, goal) {
                    (Order::Idle, None)
                } else {
                    (Order::AttackMove(goal), chosen)
                }
            }
            Order::Idle => {
                if current.is_some() && me.position.distance(home.0) > awareness.leash {
                    // Chased too far: give up and walk back, as SC2 units leash.
                    (Order::Move(home.0), None)
                } else {
                    let keep = current.filter(|t| t.side != me.side);
                    let chosen = keep
                        .filter(|t| in_weapon_range(t))
                        .map(|t| t.entity)
                        .or_else(acquire)
                        .or_else(|| keep.map(|t| t.entity))
                        .or_else(attacker);
                    if chosen.is_none() {
                        home.0 = me.position;
                    }
                    (Order::Idle, chosen)
                }
            }
        };
        order.set_if_neq(next_order);
        target.set_if_neq(Target(next_target));
    }
    hits.0.clear();
}
