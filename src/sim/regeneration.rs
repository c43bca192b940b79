//! Shields regenerate after a quiet spell; zerg health regenerates always.

use bevy::prelude::*;

use super::components::*;
use super::episode::EpisodeState;
use super::{GameLoop, GameLoopSet};

pub struct RegenerationPlugin;

impl Plugin for RegenerationPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(GameLoop, regenerate.in_set(GameLoopSet::Regeneration));
    }
}

fn regenerate(
    episode: Res<EpisodeState>,
    mut units: Query<(&Regeneration, &LastDamaged, &mut Health, &mut Shields)>,
) {
    let now = episode.game_loop;
    for (regen, last_damaged, mut health, mut shields) in &mut units {
        if regen.health_per_loop > 0.0 && health.current > 0.0 && health.current < health.max {
            health.current = (health.current + regen.health_per_loop).min(health.max);
        }
        let quiet = last_damaged
            .0
            .is_none_or(|at| now.saturating_sub(at) >= regen.shield_delay_loops);
        if regen.shields_per_loop > 0.0 && quiet && shields.current < shields.max {
            shields.current = (shields.current + regen.shields_per_loop).min(shields.max);
        }
    }
}
