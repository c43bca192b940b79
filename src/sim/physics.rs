//! rapier2d setup: no gravity, one fixed step per game loop, solid map edges.
//! Unit bodies themselves are spawned with the unit (see `episode.rs`).

use bevy::math::Vec2;
use bevy::prelude::*;
use bevy_rapier2d::plugin::systems as rapier_systems;
use bevy_rapier2d::plugin::{PhysicsSet, SimulationToRenderTime};
use bevy_rapier2d::prelude::*;
use bevy_rapier2d::rapier::dynamics::{CCDSolver, IslandManager};
use bevy_rapier2d::rapier::geometry::{BroadPhaseBvh, BvhOptimizationStrategy, NarrowPhase};
use bevy_rapier2d::rapier::pipeline::PhysicsPipeline;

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
                .in_schedule(GameLoop)
                .with_default_system_setup(false),
        );
        // bevy_rapier's generic sync (every transform, scale, mass and property change of
        // every body, in both directions) cost more than a third of a game loop here.
        // Units only ever change their velocity and dominance, and only their position
        // comes back: a lean two-way sync around the step does that, bevy_rapier creates
        // and removes bodies.
        app.add_systems(
            GameLoop,
            (
                (
                    rapier_systems::sync_removals,
                    // Bodies are created at an episode's start (or with a hand-placed
                    // unit): the systems that create them run only then, which spares
                    // every other loop their command flushes.
                    (
                        place_new_bodies,
                        rapier_systems::init_rigid_bodies,
                        rapier_systems::init_colliders,
                    )
                        .chain()
                        .run_if(bodies_to_create),
                )
                    .chain()
                    .in_set(PhysicsSet::SyncBackend),
                step_physics.in_set(PhysicsSet::StepSimulation),
            ),
        );
        app.add_systems(
            EpisodeStart,
            fresh_physics_world.in_set(EpisodeStartSet::Physics),
        );
    }
}

#[derive(Component)]
pub struct MapEdge;

/// Every episode starts in a new rapier world holding only four fixed boxes just outside
/// the map. Rapier's handles, broad-phase tree and contact graph would otherwise carry the
/// episodes before (which bodies came and went, in what order) into the solver's order,
/// and an episode would play differently in a new simulation than in one that had played
/// others: a resumed training run restores its episodes in flight in new simulations.
fn fresh_physics_world(
    mut commands: Commands,
    scenario: Res<ActiveScenario>,
    edges: Query<Entity, With<MapEdge>>,
    mut contexts: Query<(
        &mut RapierContextSimulation,
        &mut RapierContextColliders,
        &mut RapierRigidBodySet,
        &mut RapierContextJoints,
    )>,
) {
    for edge in &edges {
        commands.entity(edge).despawn();
    }
    for (mut simulation, mut colliders, mut bodies, mut joints) in &mut contexts {
        *colliders = RapierContextColliders::default();
        *bodies = RapierRigidBodySet::default();
        *joints = RapierContextJoints::default();
        simulation.islands = IslandManager::new();
        simulation.narrow_phase = NarrowPhase::new();
        simulation.ccd_solver = CCDSolver::new();
        simulation.pipeline = PhysicsPipeline::new();
        // A few dozen small bodies: the incremental BVH optimiser costs more than it saves,
        // and size-relative change margins spare tree updates for slow units.
        simulation.broad_phase =
            BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        simulation.broad_phase.adaptive_change_detection_margin = true;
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

/// A body or collider that rapier does not have yet.
fn bodies_to_create(
    new: Query<
        (),
        Or<(
            (With<RigidBody>, Without<RapierRigidBodyHandle>),
            (With<Collider>, Without<RapierColliderHandle>),
        )>,
    >,
) -> bool {
    !new.is_empty()
}

/// rapier creates a body where its `GlobalTransform` says; nothing else here reads it.
fn place_new_bodies(mut bodies: Query<(&Transform, &mut GlobalTransform), Added<RigidBody>>) {
    for (transform, mut global) in &mut bodies {
        *global = GlobalTransform::from(*transform);
    }
}

type RapierContext<'a> = (
    &'a mut RapierContextSimulation,
    &'a mut RapierContextColliders,
    &'a mut RapierContextJoints,
    &'a mut RapierRigidBodySet,
    &'a RapierConfiguration,
    &'a mut SimulationToRenderTime,
);

/// One rapier step with the units' wishes pushed before and their positions pulled
/// after, in one system (three systems cost a loop more than the sync itself).
///
/// Pushed: the velocity a unit wants (set by the movement phase) and whether it holds
/// its ground, every loop, because contacts change a body's velocity during a step and
/// the wish stands. Pulled: positions, written only where they changed (so that change
/// detection means something). A unit's centre never leaves the map: a crowd pressing
/// into an edge can squeeze a body deeper into the wall than one solver iteration undoes
/// (the action fuzzer found a Stalker's centre 0.11 beyond the edge on 32s), so it is put
/// back on it. The map's edges are bodies too, centred just outside it, and stay where they
/// are.
fn step_physics(
    context: Single<RapierContext>,
    timestep_mode: Res<TimestepMode>,
    time: Res<Time>,
    scenario: Res<ActiveScenario>,
    wishes: Query<(&RapierRigidBodyHandle, &Velocity, Option<Ref<Dominance>>)>,
    mut units: Query<(&RapierRigidBodyHandle, &mut Transform), Without<MapEdge>>,
) {
    let (mut simulation, mut colliders, mut joints, mut rigid_bodies, config, mut render_time) =
        context.into_inner();
    for (handle, velocity, dominance) in &wishes {
        // `get_mut` marks a body modified, and rapier then revisits it before the step:
        // only bodies that change are taken mutably.
        let Some(body) = rigid_bodies.bodies.get(handle.0) else {
            continue;
        };
        let new_velocity = body.linvel() != velocity.linear;
        let new_dominance = dominance.filter(|d| d.is_changed());
        if !new_velocity && new_dominance.is_none() {
            continue;
        }
        let body = rigid_bodies
            .bodies
            .get_mut(handle.0)
            .expect("the body was just read");
        if new_velocity {
            body.set_linvel(velocity.linear, true);
        }
        if let Some(dominance) = new_dominance {
            body.set_dominance_group(dominance.groups);
        }
    }

    // What bevy_rapier's step system does, without its event queue (no collider asks
    // for events) and with no physics hooks (no collider asks for them either).
    simulation.step_simulation(
        &mut colliders,
        &mut joints,
        &mut rigid_bodies,
        config.gravity,
        *timestep_mode,
        None,
        &(),
        &time,
        &mut render_time,
        None,
    );

    let map = Vec2::new(scenario.0.map_width, scenario.0.map_height);
    for (handle, mut transform) in &mut units {
        let Some(body) = rigid_bodies.bodies.get(handle.0) else {
            continue;
        };
        let mut position = body.translation();
        if !(position.cmpge(Vec2::ZERO).all() && position.cmple(map).all()) {
            position = position.clamp(Vec2::ZERO, map);
            if let Some(body) = rigid_bodies.bodies.get_mut(handle.0) {
                body.set_translation(position, true);
            }
        }
        if transform.translation.truncate() != position {
            transform.translation.x = position.x;
            transform.translation.y = position.y;
        }
    }
}

/// Distance between two circles' edges: what weapon ranges are measured against.
pub fn edge_distance(a: Vec2, radius_a: f32, b: Vec2, radius_b: f32) -> f32 {
    a.distance(b) - radius_a - radius_b
}
