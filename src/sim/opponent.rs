//! SC2's built-in opponent for these battles: at the start of each episode the enemy army
//! gets one group attack-move to the other side of the map (the point reflection of its
//! own centre), so a compact army keeps its formation and arrives as a front; after that
//! only the order rules drive it.

use bevy::prelude::*;

use super::components::*;
use super::episode::ActiveScenario;
use super::orders::group_goals_on_map;
use super::{EpisodeStart, EpisodeStartSet};

pub struct BuiltInOpponentPlugin;

impl Plugin for BuiltInOpponentPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            EpisodeStart,
            attack_move_across.in_set(EpisodeStartSet::Opening),
        );
    }
}

fn attack_move_across(
    scenario: Res<ActiveScenario>,
    mut units: Query<(Entity, &Side, &Transform, &Radius, &mut Order)>,
) {
    let army: Vec<(Entity, Vec2, f32)> = units
        .iter()
        .filter(|(_, side, ..)| **side == Side::Enemy)
        .map(|(entity, _, transform, radius, _)| {
            (entity, transform.translation.truncate(), radius.0)
        })
        .collect();
    if army.is_empty() {
        return;
    }
    // In query order, which is spawn order: entity ids are recycled from the episodes
    // before, and an episode must not depend on them.
    let scenario = &scenario.0;
    let centre = army.iter().map(|(_, p, _)| *p).sum::<Vec2>() / army.len() as f32;
    let across = Vec2::new(scenario.map_width, scenario.map_height) - centre;
    let circles: Vec<(Vec2, f32)> = army.iter().map(|(_, p, r)| (*p, *r)).collect();
    for ((entity, ..), goal) in army
        .iter()
        .zip(group_goals_on_map(&circles, across, scenario))
    {
        if let Ok((.., mut order)) = units.get_mut(*entity) {
            *order = Order::AttackMove(goal);
        }
    }
}
