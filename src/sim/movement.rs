//! Velocities toward each unit's goal; rapier then resolves crowding and blocking.
//!
//! Like SC2's pathing around stationary units, a unit whose way is blocked by a unit that
//! stands still (firing, or idle) steers along that unit's edge instead of pushing into
//! it, and a melee unit heads for the nearest free spot around its target: this is
//! how melee units spread around a target. A unit that holds its ground to fire cannot be
//! shoved by moving units (rapier dominance), as in SC2. Contact, pushing and jams are
//! left to the physics.

use bevy::prelude::*;
use bevy_rapier2d::prelude::{Dominance, Velocity};

use super::components::*;
use super::episode::EpisodeState;
use super::orders::arrived;
use super::physics::edge_distance;
use super::{GAME_LOOPS_PER_SECOND, GameLoop, GameLoopSet};

pub struct MovementPlugin;

impl Plugin for MovementPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(GameLoop, steer.in_set(GameLoopSet::Movement));
    }
}

/// Rapier dominance groups: a moving unit cannot push one that holds its ground.
const HOLDING: i8 = 1;
const MOVING: i8 = 0;
/// A unit this close ahead (beyond touching) counts as in the way.
const LOOKAHEAD: f32 = 0.2;
/// Weapons shorter than this are melee: their units look for room around the target.
const MELEE_RANGE: f32 = 1.0;
/// Spots around a target that a melee unit considers.
const SPOTS: usize = 16;
/// How much a melee unit may squeeze between two others to reach a spot.
const SQUEEZE: f32 = 0.1;
/// A standing unit is in the way when its centre is this close (in units of both radii)
/// to the line of travel; farther off, contacts simply slide past it.
const IN_THE_WAY: f32 = 0.8;

#[derive(Clone, Copy)]
struct Body {
    entity: Entity,
    /// Its place in spawn order (see [`EntityIndex`]).
    rank: u32,
    position: Vec2,
    radius: f32,
    /// Where it heads this loop and the unit it chases, if any; `None`: it holds its
    /// ground (firing, or nothing to do) and others path around it.
    goal: Option<(Vec2, Option<Entity>)>,
}

impl Body {
    fn standing(&self) -> bool {
        self.goal.is_none()
    }
}

type SteerQuery<'a> = (
    Entity,
    &'a Transform,
    &'a Radius,
    &'a Speed,
    &'a Weapon,
    &'a Order,
    &'a Target,
    &'a Home,
    &'a Backswing,
    &'a mut Velocity,
    &'a mut Dominance,
);

fn steer(
    mut units: Query<SteerQuery>,
    episode: Res<EpisodeState>,
    mut bodies: Local<Vec<Body>>,
    mut entities: Local<EntityIndex>,
    mut scratch: Local<Vec<(Vec2, f32)>>,
) {
    bodies.clear();
    bodies.extend(
        units
            .iter()
            .zip(0..)
            .map(|((entity, transform, radius, ..), rank)| Body {
                entity,
                rank,
                position: transform.translation.truncate(),
                radius: radius.0,
                goal: None,
            }),
    );
    entities.rebuild(bodies.iter().map(|b| b.entity));

    // First where everyone goes (and so who stands still), then how they get there.
    for (entity, _, _, _, weapon, order, target, home, backswing, ..) in &units {
        let me = entities.get(entity).expect("every unit has a body");
        let aimed = target.0.and_then(|t| entities.get(t)).map(|t| bodies[t]);
        bodies[me].goal = match (aimed, order) {
            // Still in its last attack (SC2's backswing).
            _ if backswing.0.is_some_and(|end| episode.game_loop < end) => None,
            // In range: stand and fire (SC2 units stop to attack).
            (Some(t), _)
                if edge_distance(bodies[me].position, bodies[me].radius, t.position, t.radius)
                    <= weapon.range =>
            {
                None
            }
            (Some(t), _) => Some((t.position, Some(t.entity))),
            (None, Order::Move(p) | Order::AttackMove(p)) => Some((*p, None)),
            // A chase is over: back to where it rested.
            (None, Order::Idle) if !arrived(bodies[me].position, bodies[me].radius, home.0) => {
                Some((home.0, None))
            }
            (None, _) => None,
        };
    }

    for (entity, _, _, speed, weapon, _, _, _, _, mut velocity, mut dominance) in &mut units {
        let me = bodies[entities.get(entity).expect("every unit has a body")];
        dominance.set_if_neq(Dominance {
            groups: if me.standing() { HOLDING } else { MOVING },
        });
        let linear = match me.goal {
            None => Vec2::ZERO,
            Some((mut goal, aimed)) => {
                let aimed = aimed.and_then(|t| entities.get(t)).map(|t| bodies[t]);
                if let Some(t) = aimed.filter(|_| weapon.range < MELEE_RANGE) {
                    goal = free_spot(&bodies, &me, &t, weapon.range, &mut scratch).unwrap_or(goal);
                }
                let offset = goal - me.position;
                let distance = offset.length();
                if distance < 1e-6 {
                    Vec2::ZERO
                } else {
                    let heading = offset / distance;
                    let pass_through = aimed.filter(|t| t.position == goal).map(|t| t.entity);
                    let heading = blocker(&bodies, &me, goal, pass_through)
                        .map_or(heading, |b| around(&me, &b, heading));
                    // Never overshoot the goal within one loop.
                    heading * speed.0.min(distance * GAME_LOOPS_PER_SECOND)
                }
            }
        };
        if velocity.linear != linear {
            velocity.linear = linear;
        }
    }
}

/// The nearest standing unit right in front, closer than the goal (`except`: the unit the
/// goal is, which is to be reached, not avoided).
fn blocker(bodies: &[Body], me: &Body, goal: Vec2, except: Option<Entity>) -> Option<Body> {
    let offset = goal - me.position;
    let goal_distance = offset.length();
    let heading = offset / goal_distance.max(1e-6);
    bodies
        .iter()
        .filter(|b| b.standing() && b.entity != me.entity && Some(b.entity) != except)
        .filter_map(|b| {
            let offset = b.position - me.position;
            let ahead = offset.dot(heading);
            let reach = me.radius + b.radius;
            let lateral = heading.perp_dot(offset).abs();
            (ahead > 0.0
                && ahead < goal_distance
                && lateral < IN_THE_WAY * reach
                && offset.length() < reach + LOOKAHEAD)
                .then_some((ahead, *b))
        })
        .min_by(|(a, _), (b, _)| a.total_cmp(b))
        .map(|(_, b)| b)
}

/// The nearest spot from which `me` could hit `target` that no other unit occupies.
fn free_spot(
    bodies: &[Body],
    me: &Body,
    target: &Body,
    range: f32,
    near: &mut Vec<(Vec2, f32)>,
) -> Option<Vec2> {
    let ring = target.radius + me.radius + range * 0.5;
    // Only units near the ring can occupy a spot on it.
    near.clear();
    near.extend(
        bodies
            .iter()
            .filter(|b| {
                b.entity != me.entity
                    && b.position.distance(target.position) < ring + me.radius + b.radius
            })
            .map(|b| (b.position, b.radius)),
    );
    (0..SPOTS)
        .map(|i| {
            target.position
                + Vec2::from_angle(i as f32 * std::f32::consts::TAU / SPOTS as f32) * ring
        })
        .filter(|spot| {
            near.iter()
                .all(|(p, r)| p.distance(*spot) >= r + me.radius - SQUEEZE)
        })
        .min_by(|a, b| {
            a.distance_squared(me.position)
                .total_cmp(&b.distance_squared(me.position))
        })
}

/// The tangent of the blocker's edge on the side the goal lies (ties: by entity, so that
/// a column of units fans out both ways).
fn around(me: &Body, blocker: &Body, heading: Vec2) -> Vec2 {
    let normal = (blocker.position - me.position).normalize_or_zero();
    let side = heading.perp_dot(normal);
    let clockwise = if side.abs() > 1e-3 {
        side > 0.0
    } else {
        me.rank.is_multiple_of(2)
    };
    if clockwise {
        Vec2::new(normal.y, -normal.x)
    } else {
        Vec2::new(-normal.y, normal.x)
    }
}
