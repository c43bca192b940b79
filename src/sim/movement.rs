//! Velocities toward each unit's goal; rapier then resolves crowding and blocking.

use bevy::prelude::*;
use bevy_rapier2d::prelude::Velocity;

use super::components::*;
use super::physics::edge_distance;
use super::{GameLoop, GameLoopSet, GAME_LOOPS_PER_SECOND};

pub struct MovementPlugin;

impl Plugin for MovementPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(GameLoop, steer.in_set(GameLoopSet::Movement));
    }
}

fn steer(
    mut units: Query<(&Transform, &Radius, &Speed, &Weapon, &Order, &Target, &mut Velocity)>,
    bodies: Query<(&Transform, &Radius)>,
) {
    for (transform, radius, speed, weapon, order, target, mut velocity) in &mut units {
        let position = transform.translation.truncate();
        let aimed = target.0.and_then(|t| bodies.get(t).ok());
        let goal = match (aimed, order) {
            // In range: stand and fire (SC2 units stop to attack).
            (Some((t, r)), _) if edge_distance(position, radius.0, t.translation.truncate(), r.0) <= weapon.range => None,
            (Some((t, _)), _) => Some(t.translation.truncate()),
            (None, Order::Move(p) | Order::AttackMove(p)) => Some(*p),
            (None, _) => None,
        };
        let linvel = goal.map_or(Vec2::ZERO, |goal| {
            let offset = goal - position;
            let distance = offset.length();
            // Never overshoot the goal within one loop.
            let speed = speed.0.min(distance * GAME_LOOPS_PER_SECOND);
            if distance > 1e-6 { offset / distance * speed } else { Vec2::ZERO }
        });
        if velocity.linear != linvel {
            velocity.linear = linvel;
        }
    }
}
