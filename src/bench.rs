//! `bench sim`: simulation speed, and in the same run a bare-physics baseline, to show what
//! the game logic costs on top of rapier.
//!
//! The baseline spawns the same bodies as the simulation (same layouts, same physics
//! settings), steers each army toward the other and halts it at weapon range, and re-spawns
//! every mean episode length of the simulation run. No orders, targets, weapons or deaths:
//! bodies never die, so late in an episode it moves more bodies than the simulation does.

use std::sync::Arc;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use serde::Serialize;

use crate::scenario::Scenario;
use crate::sim::spawn::{self, Layout};
use crate::sim::{
    ActiveScenario, EpisodeStart, GameLoop, GameLoopPlugin, GameLoopSet, PhysicsPlugin, SimRng,
    Simulation, despawn_all, run_game_loop, start_headless,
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
        let mut bare = Self {
            app,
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
            run_game_loop(self.app.world_mut());
            self.loops += 1;
            if self.loops % self.episode_loops == 0 {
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

#[derive(Debug, Clone, Serialize)]
pub struct EnvBenchReport {
    pub scenario: String,
    /// Summed over threads, with full observations and the RA player.
    pub agent_steps_per_s: f64,
    pub threads: usize,
    pub screen: u32,
}

/// `threads` environments, one per thread, each stepped by its own RA player.
pub fn bench_env(scenario: &Scenario, seconds: f64, threads: usize) -> EnvBenchReport {
    let duration = Duration::from_secs_f64(seconds);
    let mut envs = crate::env::VecEnv::new(scenario, threads, 0, threads);
    let steps: u64 = envs
        .run(|i, env| {
            let mut player = crate::players::Scripted::Ra.player(i as u64);
            let mut step = env.reset();
            let (start, mut steps) = (Instant::now(), 0u64);
            while start.elapsed() < duration {
                let action = crate::players::Player::act(player.as_mut(), &step.observation);
                step = env.step(&action).expect("the RA player acts validly");
                steps += 1;
            }
            steps
        })
        .into_iter()
        .sum();
    EnvBenchReport {
        scenario: scenario.name.clone(),
        agent_steps_per_s: steps as f64 / seconds,
        threads,
        screen: scenario.screen_size,
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchReport {
    pub preset: String,
    pub scenario: String,
    pub device: String,
    pub env_steps_per_s: f64,
    pub updates_per_s: f64,
    pub batch_size: usize,
    pub envs: usize,
    pub bytes_per_transition: usize,
}

/// Full training (acting, storing, learning every `train_every` steps) for `seconds`,
/// after a warm-up that fills the replay memory past a few batches. Nothing is written.
pub fn bench_train(
    scenario: &Scenario,
    preset: &str,
    mut config: crate::agent::TrainConfig,
    device: burn::tensor::Device,
    device_line: &str,
    seconds: f64,
    threads: usize,
) -> anyhow::Result<TrainBenchReport> {
    let warm_up = (config.learning.batch_size * 4) as u64;
    config.learning.learning_starts = warm_up;
    // Act greedily as late training does (the network runs for ~95% of the envs).
    config.exploration.epsilon_start = config.exploration.epsilon_end;
    let steps = 1 << 40;
    let mut trainer = unrecorded_trainer(scenario, preset, config.clone(), device, steps, threads)?;
    while trainer.env_steps() < warm_up + config.envs as u64 {
        trainer.step()?;
    }
    let (steps0, updates0) = (trainer.env_steps(), trainer.updates());
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        trainer.step()?;
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok(TrainBenchReport {
        preset: preset.to_string(),
        scenario: scenario.name.clone(),
        device: device_line.to_string(),
        env_steps_per_s: (trainer.env_steps() - steps0) as f64 / elapsed,
        updates_per_s: (trainer.updates() - updates0) as f64 / elapsed,
        batch_size: config.learning.batch_size,
        envs: config.envs,
        bytes_per_transition: trainer.memory().bytes() / trainer.memory().len().max(1),
    })
}

/// A seed-0 trainer on one scenario that writes no run directory (for benchmarks).
fn unrecorded_trainer(
    scenario: &Scenario,
    preset: &str,
    config: crate::agent::TrainConfig,
    device: burn::tensor::Device,
    steps: u64,
    threads: usize,
) -> anyhow::Result<crate::agent::Trainer> {
    crate::agent::Trainer::new(crate::agent::TrainOptions {
        scenario_names: vec![scenario.name.clone()],
        scenarios: vec![scenario.clone()],
        steps,
        seed: 0,
        preset: preset.to_string(),
        config,
        init_from: None,
        out: None,
        threads,
        device: device.autodiff(),
    })
}

/// Resident memory over a long run, sampled at even intervals.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    pub scenario: String,
    /// `env` (simulation + environment, the RA player) or `train` (a preset's training).
    pub mode: String,
    /// (env steps so far, resident MiB).
    pub samples: Vec<(u64, f64)>,
    /// Env steps after which memory should be flat (for training: the replay memory full).
    pub warm_up: u64,
    /// Growth from the first sample at or after the warm-up to the last, in percent
    /// (`None` when the run ended before its warm-up).
    pub growth_after_warm_up_percent: Option<f64>,
    pub seconds: f64,
}

/// This process's resident memory in MiB (Linux: /proc/self/statm).
pub fn resident_mib() -> anyhow::Result<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm")?;
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("/proc/self/statm: no resident field"))?
        .parse()?;
    Ok(pages * 4096.0 / (1024.0 * 1024.0))
}

impl SoakReport {
    fn new(
        scenario: &Scenario,
        mode: &str,
        samples: Vec<(u64, f64)>,
        warm_up: u64,
        start: Instant,
    ) -> Self {
        let after = samples.iter().find(|(s, _)| *s >= warm_up).map(|s| s.1);
        let last = samples.last().map(|s| s.1);
        Self {
            scenario: scenario.name.clone(),
            mode: mode.into(),
            growth_after_warm_up_percent: match (after, last) {
                (Some(a), Some(l)) if a > 0.0 => Some(100.0 * (l - a) / a),
                _ => None,
            },
            samples,
            warm_up,
            seconds: start.elapsed().as_secs_f64(),
        }
    }
}

/// `steps` steps of one environment played by RA, memory sampled `samples` times; the
/// first tenth is the warm-up.
pub fn soak_env(scenario: &Scenario, steps: u64, samples: u64) -> anyhow::Result<SoakReport> {
    let start = Instant::now();
    let mut env = crate::env::Env::new(scenario.clone(), 0);
    let mut player = crate::players::Scripted::Ra.player(0);
    let mut step = env.reset();
    let every = (steps / samples.max(1)).max(1);
    let mut memory = Vec::new();
    for done in 1..=steps {
        let action = crate::players::Player::act(player.as_mut(), &step.observation);
        step = env.step(&action)?;
        if done % every == 0 {
            memory.push((done, resident_mib()?));
        }
    }
    Ok(SoakReport::new(scenario, "env", memory, steps / 10, start))
}

/// `steps` env steps of training at `config`, memory sampled `samples` times; the
/// warm-up ends when the replay memory is full.
pub fn soak_train(
    scenario: &Scenario,
    preset: &str,
    config: crate::agent::TrainConfig,
    device: burn::tensor::Device,
    steps: u64,
    samples: u64,
    threads: usize,
) -> anyhow::Result<SoakReport> {
    let start = Instant::now();
    let warm_up = config.replay.capacity as u64;
    let mut trainer = unrecorded_trainer(scenario, preset, config, device, steps, threads)?;
    let every = (steps / samples.max(1)).max(1);
    let mut memory = Vec::new();
    while trainer.env_steps() < steps {
        let before = trainer.env_steps();
        trainer.step()?;
        if trainer.env_steps() / every > before / every {
            memory.push((trainer.env_steps(), resident_mib()?));
        }
    }
    Ok(SoakReport::new(scenario, "train", memory, warm_up, start))
}

/// What a resumable checkpoint costs at a preset: its folder's size by part, and the time
/// to write it and read it back.
#[derive(Debug, Clone, Serialize)]
pub struct CheckpointReport {
    pub preset: String,
    pub scenario: String,
    pub transitions: usize,
    pub memory_bytes: usize,
    /// Online and target networks together.
    pub network_bytes: usize,
    pub optimizer_bytes: usize,
    pub write_s: f64,
    pub read_s: f64,
}

/// Fills a replay memory of the preset's capacity with random play on `scenario`, takes
/// one learning step (so that Adam has its moments), then writes the resume folder a
/// checkpoint writes into a temporary run directory and reads the memory back.
pub fn bench_checkpoint(
    scenario: &Scenario,
    preset: &str,
    config: crate::agent::TrainConfig,
    device: burn::tensor::Device,
) -> anyhow::Result<CheckpointReport> {
    use crate::agent::action::available_bits;
    use crate::agent::learner::Learner;
    use crate::agent::network::QNetwork;
    use crate::agent::policy::{InputSpec, random_action};
    use crate::agent::replay::{NStepBuffer, ReplayMemory, Transition};
    use crate::agent::{resume, run};
    use crate::env::{Env, SparseState};
    use rand::SeedableRng;

    let scenario = config.network.observe(scenario);
    let size = scenario.screen_size as usize;
    let input = InputSpec {
        channels: crate::env::channels(&scenario.features),
        features: scenario.features.clone(),
        size,
    };
    let capacity = config.replay.capacity;
    let mut memory = ReplayMemory::new(capacity, config.replay.priorities());
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let mut env = Env::new(scenario.clone(), 0);
    let sparse = |o: &crate::env::Observation| {
        Arc::new(SparseState::from_compact(&o.compact(&input.features)))
    };
    let mut observation = env.reset().observation;
    let mut state = sparse(&observation);
    let mut pending = NStepBuffer::new(1, config.learning.discount);
    while memory.len() < capacity {
        let action = random_action(
            available_bits(&observation.available_actions),
            size,
            &mut rng,
        );
        let step = env.step(&action.to_action(size))?;
        let next = sparse(&step.observation);
        let last = step.last();
        for t in pending.push(
            state,
            action,
            step.reward,
            &next,
            available_bits(&step.observation.available_actions),
            last,
        ) {
            memory.push(t);
        }
        (observation, state) = match last {
            true => {
                let first = env.reset().observation;
                let s = sparse(&first);
                (first, s)
            }
            false => (step.observation, next),
        };
    }
    let network = QNetwork::new(
        &config.network,
        input.channels,
        &device.clone().autodiff(),
        0,
    );
    let mut learner = Learner::new(
        network,
        config.learning.clone(),
        config.network.screen_heads,
        device.autodiff(),
        input,
    );
    let batch: Vec<&Transition> = (0..config.learning.batch_size)
        .map(|i| memory.get(i))
        .collect();
    learner.learn(&batch, &vec![1.0; batch.len()]);

    let dir =
        std::env::temp_dir().join(format!("skirmish-bench-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let start = Instant::now();
    let files = resume::ResumeFiles {
        state: resume::TrainerState {
            format: resume::FORMAT,
            version: resume::VERSION.into(),
            scenario_hashes: vec![crate::recording::scenario_hash(&scenario)],
            env_steps: capacity as u64,
            episodes: 0,
            updates: 1,
            envs_made: 1,
            rng: rng.clone(),
            recent_scores: Vec::new(),
            lanes: Vec::new(),
        },
        online: run::network_bytes(&learner.online)?,
        target: run::network_bytes(&learner.target)?,
        optimizer: learner.optimizer_bytes()?,
        memory: memory.to_bytes()?,
    };
    let name = resume::write(&dir, &files)?;
    let write_s = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let bytes = std::fs::read(dir.join(&name).join(resume::MEMORY_FILE))?;
    let read = ReplayMemory::from_bytes(&bytes, capacity, config.replay.priorities())?;
    let read_s = start.elapsed().as_secs_f64();
    anyhow::ensure!(read.len() == memory.len(), "the memory read back differs");
    std::fs::remove_dir_all(&dir)?;
    Ok(CheckpointReport {
        preset: preset.to_string(),
        scenario: scenario.name.clone(),
        transitions: memory.len(),
        memory_bytes: files.memory.len(),
        network_bytes: files.online.len() + files.target.len(),
        optimizer_bytes: files.optimizer.len(),
        write_s,
        read_s,
    })
}
