//! rapier2d setup: no gravity, one fixed step per game loop, solid map edges.
//! Unit bodies themselves are spawned with the unit (see `episode.rs`).

use bevy::math::Vec2;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use bevy_rapier2d::rapier::geometry::{BroadPhaseBvh, BvhOptimizationStrategy};

use super::episode::ActiveScenario;
use super::{EpisodeStart, EpisodeStartSet, GameLoop, LOOP_SECONDS};

/// Rapier solver substeps per game loop (rapier defaults to 4).
pub const SOLVER_ITERATIONS: usize = 1;

pub struct PhysicsPlugin;

impl Plugin for PhysicsPlugin {
    fn build(&self, app: &mut App) {
        // rapier's step system reads `Time` even in fixed-step mode.
        app.init_resource::<Time>();
        app.insert_resource(TimestepMode::Fixed {
            dt: LOOP_SECONDS,
            substeps: 1,
        });
        app.add_plugins(
            RapierPhysicsPlugin::<NoUserData>::default()
                .with_custom_initialization(
                    RapierContextInitialization::InitializeDefaultRapierContext {
                        integration_parameters:
                            bevy_rapier2d::rapier::dynamics::IntegrationParameters {
                                num_solver_iterations: SOLVER_ITERATIONS,
                                ..Default::default()
                            },
                        rapier_configuration: RapierConfiguration {
                            gravity: Vec2::ZERO,
                            ..RapierConfiguration::new(1.0)
                        },
                    },
                )
                .in_schedule(GameLoop),
        );
        app.add_systems(EpisodeStart, set_up_world.in_set(EpisodeStartSet::Spawn));
    }
}

#[derive(Component)]
pub struct MapEdge;

/// Once per simulation: tunes the rapier world and puts four fixed boxes just outside
/// the map.
fn set_up_world(
    mut commands: Commands,
    scenario: Res<ActiveScenario>,
    edges: Query<(), With<MapEdge>>,
    mut contexts: Query<&mut RapierContextSimulation>,
) {
    if !edges.is_empty() {
        return;
    }
    for mut context in &mut contexts {
        // A few dozen small bodies: the incremental BVH optimiser costs more than it saves,
        // and size-relative change margins spare tree updates for slow units.
        context.broad_phase =
            BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        context.broad_phase.adaptive_change_detection_margin = true;
    }
    let (w, h) = (scenario.0.map_width, scenario.0.map_height);
    let t = 1.0; // half thickness
    for (x, y, hx, hy) in [
        (w / 2.0, -t, w / 2.0 + 2.0 * t, t),
        (w / 2.0, h + t, w / 2.0 + 2.0 * t, t),
        (-t, h / 2.0, t, h / 2.0 + 2.0 * t),
        (w + t, h / 2.0, t, h / 2.0 + 2.0 * t),
    ] {
        commands.spawn((
            MapEdge,
            RigidBody::Fixed,
            Collider::cuboid(hx, hy),
            Friction::coefficient(0.0),
            Transform::from_xyz(x, y, 0.0),
        ));
    }
}

/// Distance between two circles' edges: what weapon ranges are measured against.
pub fn edge_distance(a: Vec2, radius_a: f32, b: Vec2, radius_b: f32) -> f32 {
    a.distance(b) - radius_a - radius_b
}
