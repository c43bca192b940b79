//! SC2's built-in opponent for these battles, as the reference maps' trigger gives it: at
//! the start of each episode the enemy army gets one group attack-move, to the centre of
//! the player's spawn box (`UnitGroupIssueOrder(player2Units, OrderTargetingPoint(
//! AbilityCommand("attack", 0), lv_centerPointPlayer1), c_orderQueueReplace)`) or the
//! scenario's point; with [`Mechanics::opening_order`](crate::scenario::Mechanics) off, to
//! the point reflection of its own centre. SC2's group-order rule then decides whether it
//! keeps formation (a compact army) or converges on the point (a scattered one). After
//! that only the order rules drive it.

use bevy::prelude::*;

use super::components::*;
use super::episode::{ActiveScenario, EpisodeState, SimRng};
use super::orders::group_goals_on_map;
use super::spawn;
use super::{EpisodeStart, EpisodeStartSet};
use crate::scenario::OpeningTarget;

pub struct BuiltInOpponentPlugin;

impl Plugin for BuiltInOpponentPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            EpisodeStart,
            open_the_attack.in_set(EpisodeStartSet::Opening),
        );
    }
}

fn open_the_attack(
    scenario: Res<ActiveScenario>,
    episode: Res<EpisodeState>,
    mut rng: ResMut<SimRng>,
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
    let goal = match scenario.opening.attack_move_to {
        _ if !scenario.mechanics.opening_order => {
            let centre = army.iter().map(|(_, p, _)| *p).sum::<Vec2>() / army.len() as f32;
            Vec2::new(scenario.map_width, scenario.map_height) - centre
        }
        OpeningTarget::PlayerSpawnCentre => episode.player_spawn_centre,
        OpeningTarget::Point(p) => p.into(),
        OpeningTarget::Between(a, b) => {
            let (lo, hi) = (Vec2::from(a).min(b.into()), Vec2::from(a).max(b.into()));
            Vec2::new(
                spawn::uniform(&mut rng.0, lo.x, hi.x),
                spawn::uniform(&mut rng.0, lo.y, hi.y),
            )
        }
    };
    let circles: Vec<(Vec2, f32)> = army.iter().map(|(_, p, r)| (*p, *r)).collect();
    for ((entity, ..), goal) in army
        .iter()
        .zip(group_goals_on_map(&circles, goal, scenario))
    {
        if let Ok((.., mut order)) = units.get_mut(*entity) {
            *order = Order::AttackMove(goal);
        }
    }
}
