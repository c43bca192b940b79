//! rapier2d setup: no gravity, one fixed step per game loop, solid map edges.
//! Unit bodies themselves are spawned with the unit (see `episode.rs`).

use bevy::math::Vec2;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;

use super::episode::ActiveScenario;
use super::{EpisodeStart, EpisodeStartSet, GameLoop, LOOP_SECONDS};

pub struct PhysicsPlugin;

impl Plugin for PhysicsPlugin {
    fn build(&self, app: &mut App) {
        // rapier's step system reads `Time` even in fixed-step mode.
        app.init_resource::<Time>();
        app.insert_resource(TimestepMode::Fixed { dt: LOOP_SECONDS, substeps: 1 });
        app.add_plugins(
            RapierPhysicsPlugin::<NoUserData>::default()
                .with_custom_initialization(RapierContextInitialization::InitializeDefaultRapierContext {
                    integration_parameters: bevy_rapier2d::rapier::dynamics::IntegrationParameters::default(),
                    rapier_configuration: RapierConfiguration { gravity: Vec2::ZERO, ..RapierConfiguration::new(1.0) },
                })
                .in_schedule(GameLoop),
        );
        app.add_systems(EpisodeStart, spawn_map_edges.in_set(EpisodeStartSet::Spawn));
    }
}

#[derive(Component)]
pub struct MapEdge;

/// Four fixed boxes just outside the map, once per simulation.
fn spawn_map_edges(mut commands: Commands, scenario: Res<ActiveScenario>, edges: Query<(), With<MapEdge>>) {
    if !edges.is_empty() {
        return;
    }
    let (w, h) = (scenario.0.map_width, scenario.0.map_height);
    let t = 1.0; // half thickness
    for (x, y, hx, hy) in [
        (w / 2.0, -t, w / 2.0 + 2.0 * t, t),
        (w / 2.0, h + t, w / 2.0 + 2.0 * t, t),
        (-t, h / 2.0, t, h / 2.0 + 2.0 * t),
        (w + t, h / 2.0, t, h / 2.0 + 2.0 * t),
    ] {
        commands.spawn((MapEdge, RigidBody::Fixed, Collider::cuboid(hx, hy), Friction::coefficient(0.0), Transform::from_xyz(x, y, 0.0)));
    }
}

/// Distance between two circles' edges: what weapon ranges are measured against.
pub fn edge_distance(a: Vec2, radius_a: f32, b: Vec2, radius_b: f32) -> f32 {
    a.distance(b) - radius_a - radius_b
}
