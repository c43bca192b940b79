//! `bench sim`: simulation speed, and in the same run a bare-physics baseline, to show what
//! the game logic costs on top of rapier.
//!
//! The baseline spawns the same bodies as the simulation (same layouts, same physics
//! settings), steers each army toward the other and halts it at weapon range, and re-spawns
//! every mean episode length of the simulation run. No orders, targets, weapons or deaths:
//! bodies never die, so late in an episode it moves more bodies than the simulation does.

use std::fmt;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use serde::Serialize;

use crate::scenario::Scenario;
use crate::sim::spawn::{self, Layout};
use crate::sim::{
    ActiveScenario, EpisodeStart, GameLoop, GameLoopPlugin, GameLoopRunner, GameLoopSet,
    PhysicsPlugin, SimRng, Simulation, despawn_all, start_headless,
};

#[derive(Debug, Clone, Serialize)]
pub struct SimBenchReport {
    pub scenario: String,
    /// Summed over threads; one agent step = `step_mul` game loops.
    pub agent_steps_per_s: f64,
    pub game_loops_per_s: f64,
    pub baseline_agent_steps_per_s: f64,
    /// Simulation cost per loop divided by bare-physics cost per loop.
    pub cost_ratio: f64,
    /// Units on the field at the start of an episode (both sides).
    pub units: u32,
    pub threads: usize,
    pub step_mul: u32,
}

/// Runs `threads` independent simulations for `seconds`, then the baseline for as long.
pub fn bench_sim(scenario: &Scenario, seconds: f64, threads: usize) -> SimBenchReport {
    let duration = Duration::from_secs_f64(seconds);
    let step_mul = scenario.step_mul;
    let (sim_loops, episodes) = on_threads(threads, |i| {
        let mut sim = Simulation::new(scenario.clone(), i as u64);
        let loops = count_loops(duration, step_mul, || {
            sim.advance(step_mul);
        });
        (loops, sim.episode().index as u64)
    });
    let episode_loops = (sim_loops / episodes.max(1)).max(1) as u32;
    let (baseline_loops, _) = on_threads(threads, |i| {
        let mut baseline = BarePhysics::new(scenario, i as u64, episode_loops);
        (
            count_loops(duration, step_mul, || baseline.advance(step_mul)),
            0,
        )
    });
    let game_loops_per_s = sim_loops as f64 / seconds;
    let baseline_loops_per_s = baseline_loops as f64 / seconds;
    SimBenchReport {
        scenario: scenario.name.clone(),
        agent_steps_per_s: game_loops_per_s / step_mul as f64,
        game_loops_per_s,
        baseline_agent_steps_per_s: baseline_loops_per_s / step_mul as f64,
        cost_ratio: baseline_loops_per_s / game_loops_per_s,
        units: scenario.player.count.max() + scenario.enemy.count.max(),
        threads,
        step_mul,
    }
}

/// Runs `work(i)` on `threads` OS threads (each builds its own `App`, which is not `Send`)
/// and sums the results.
impl fmt::Display for SimBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} units, {} thread(s), step_mul {}\n  simulation:    {:>9.0} agent steps/s ({:.0} game loops/s)\n  bare physics:  {:>9.0} agent steps/s\n  cost ratio (simulation / bare physics): {:.2}",
            self.scenario,
            self.units,
            self.threads,
            self.step_mul,
            self.agent_steps_per_s,
            self.game_loops_per_s,
            self.baseline_agent_steps_per_s,
            self.cost_ratio
        )
    }
}

fn on_threads(threads: usize, work: impl Fn(usize) -> (u64, u64) + Sync) -> (u64, u64) {
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|i| {
                let work = &work;
                s.spawn(move || work(i))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("bench thread panicked"))
            .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    })
}

fn count_loops(duration: Duration, step_mul: u32, mut agent_step: impl FnMut()) -> u64 {
    let start = Instant::now();
    let mut loops = 0u64;
    while start.elapsed() < duration {
        agent_step();
        loops += step_mul as u64;
    }
    loops
}

struct BarePhysics {
    app: App,
    game_loop: GameLoopRunner,
    scenario: Arc<Scenario>,
    loops: u32,
    episode_loops: u32,
}

#[derive(Component)]
struct BareBody {
    /// The other army's centre.
    goal: Vec2,
    /// Halts this far from the goal.
    reach: f32,
    speed: f32,
}

impl BarePhysics {
    fn new(scenario: &Scenario, seed: u64, episode_loops: u32) -> Self {
        let scenario = Arc::new(scenario.clone());
        let mut app = App::new();
        app.insert_resource(ActiveScenario(scenario.clone()))
            .insert_resource(SimRng::new(seed))
            .add_plugins((GameLoopPlugin, PhysicsPlugin))
            .add_systems(GameLoop, steer_bare.in_set(GameLoopSet::Movement));
        start_headless(&mut app);
        let game_loop = GameLoopRunner::take(app.world_mut());
        let mut bare = Self {
            app,
            game_loop,
            scenario,
            loops: 0,
            episode_loops,
        };
        bare.respawn();
        bare
    }

    fn respawn(&mut self) {
        let world = self.app.world_mut();
        world.run_schedule(EpisodeStart); // map edges
        despawn_all::<With<BareBody>>(world);
        let Layout { player, enemy, .. } =
            spawn::layout(&self.scenario, &mut world.resource_mut::<SimRng>().0);
        let centre = |points: &[Vec2]| points.iter().copied().sum::<Vec2>() / points.len() as f32;
        let (player_centre, enemy_centre) = (centre(&player), centre(&enemy));
        for (points, unit, goal) in [
            (&player, &self.scenario.player.unit, enemy_centre),
            (&enemy, &self.scenario.enemy.unit, player_centre),
        ] {
            for p in points {
                world.spawn((
                    BareBody {
                        goal,
                        reach: unit.weapon.range + unit.radius,
                        speed: unit.speed,
                    },
                    Transform::from_xyz(p.x, p.y, 0.0),
                    RigidBody::Dynamic,
                    Collider::ball(unit.radius),
                    LockedAxes::ROTATION_LOCKED,
                    Velocity::zero(),
                    Friction {
                        coefficient: 0.0,
                        combine_rule: CoefficientCombineRule::Min,
                    },
                    Restitution::coefficient(0.0),
                ));
            }
        }
    }

    fn advance(&mut self, loops: u32) {
        for _ in 0..loops {
            self.game_loop.run(self.app.world_mut());
            self.loops += 1;
            if self.loops.is_multiple_of(self.episode_loops) {
                self.respawn();
            }
        }
    }
}

fn steer_bare(mut bodies: Query<(&Transform, &BareBody, &mut Velocity)>) {
    for (transform, body, mut velocity) in &mut bodies {
        let offset = body.goal - transform.translation.truncate();
        let distance = offset.length();
        let linvel = if distance > body.reach {
            offset / distance * body.speed
        } else {
            Vec2::ZERO
        };
        if velocity.linear != linvel {
            velocity.linear = linvel;
        }
    }
}
