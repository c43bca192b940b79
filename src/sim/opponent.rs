//! SC2's built-in opponent for these battles: at the start of each episode every enemy unit
//! attack-moves to the player's side; after that only the order rules drive it.

use bevy::prelude::*;

use super::components::*;
use super::{EpisodeStart, EpisodeStartSet};

pub struct BuiltInOpponentPlugin;

impl Plugin for BuiltInOpponentPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            EpisodeStart,
            attack_move_to_player.in_set(EpisodeStartSet::Opening),
        );
    }
}

fn attack_move_to_player(mut units: Query<(&Side, &Transform, &mut Order)>) {
    let (sum, count) = units
        .iter()
        .filter(|(side, ..)| **side == Side::Player)
        .fold((Vec2::ZERO, 0u32), |(sum, n), (_, t, _)| {
            (sum + t.translation.truncate(), n + 1)
        });
    if count == 0 {
        return;
    }
    let player_centre = sum / count as f32;
    for (side, _, mut order) in &mut units {
        if *side == Side::Enemy {
            *order = Order::AttackMove(player_centre);
        }
    }
}
