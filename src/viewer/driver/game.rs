//! The game being played: the environment and the pilot playing it, one agent step at a
//! time, with the game loops of that step waiting to be shown.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::{Arc, Mutex};

use bevy::prelude::*;

use crate::env::{Action, Camera, Env, Observation};
use crate::scenario::{FeatureConfig, Scenario};
use crate::sim::{Hit, HitLog, Outcome, Simulation, UnitState};
use crate::viewer::pilot::{Choice, Pilot};

/// What the agent received and chose at the start of the agent step being shown.
pub struct StepView {
    pub observation: Arc<Observation>,
    pub features: FeatureConfig,
    /// The network input, `channels` x S x S, channel-major.
    pub input: Vec<f32>,
    pub channel_names: Vec<String>,
    pub choice: Choice,
}

/// The display state of one game loop.
#[derive(Clone, Default)]
pub struct Frame {
    pub game_loop: u32,
    pub units: Vec<UnitState>,
    pub hits: Vec<Hit>,
    pub view: Option<Arc<StepView>>,
    /// The first frame of an episode.
    pub start: bool,
    /// The last loop of an agent step, with the step's reward (and outcome, at the end).
    pub step_end: bool,
    pub reward: f32,
    pub outcome: Option<Outcome>,
}

impl Frame {
    fn observed(observation: &Observation) -> Self {
        Self {
            game_loop: observation.game_loop,
            units: observation.units.clone(),
            ..default()
        }
    }
}

/// One agent step played: its frames (not yet queued) and what the recording keeps.
pub(super) struct PlayedStep {
    pub frames: Vec<Frame>,
    pub action: Action,
    pub reward: f32,
    pub outcome: Option<Outcome>,
    pub game_loops: u32,
}

#[derive(Resource)]
pub struct Game {
    /// The scenario as the environment plays it.
    played: Scenario,
    seed: u64,
    env: Env,
    /// A resource must be `Sync`; a scripted player need not be.
    pilot: Mutex<Pilot>,
    pilot_name: String,
    /// The environment can be built again from the scenario and seed (restart).
    rebuildable: bool,
    step_in_episode: usize,
    need_reset: bool,
    frames: VecDeque<Frame>,
}

impl Game {
    /// Plays `scenario` as the pilot plays it, on `env` if given (a hand-built state).
    pub(super) fn new(
        mut pilot: Pilot,
        scenario: &Scenario,
        seed: u64,
        env: Option<Env>,
    ) -> anyhow::Result<Self> {
        let played = pilot.adapt(scenario)?;
        let rebuildable = env.is_none();
        let env = env.unwrap_or_else(|| Env::new(played, seed));
        Ok(Self {
            played: env.scenario().clone(),
            seed,
            env,
            pilot_name: pilot.name(),
            pilot: Mutex::new(pilot),
            rebuildable,
            step_in_episode: 0,
            need_reset: true,
            frames: VecDeque::new(),
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.played
    }

    pub(super) fn seed(&self) -> u64 {
        self.seed
    }

    pub fn pilot_name(&self) -> &str {
        &self.pilot_name
    }

    pub(super) fn camera(&self) -> &Camera {
        self.env.camera()
    }

    pub(super) fn env_mut(&mut self) -> &mut Env {
        &mut self.env
    }

    /// The window title: who plays what, or which file is replayed.
    pub(super) fn title(&self, replay: Option<&Path>) -> String {
        match replay {
            Some(file) => format!("replay {} ({})", file.display(), self.played.name),
            None => format!("{} playing {}", self.pilot_name, self.played.name),
        }
    }

    pub(super) fn rebuildable(&self) -> bool {
        self.rebuildable
    }

    /// The last episode has ended: the next step starts a new one.
    pub(super) fn between_episodes(&self) -> bool {
        self.need_reset
    }

    pub(super) fn next_frame(&mut self) -> Option<Frame> {
        self.frames.pop_front()
    }

    pub(super) fn has_frames(&self) -> bool {
        !self.frames.is_empty()
    }

    pub(super) fn queue(&mut self, frames: Vec<Frame>) {
        self.frames.extend(frames);
    }

    /// Starts an episode; its first frame is queued.
    pub(super) fn reset(&mut self) {
        let step = self.env.reset();
        self.step_in_episode = 0;
        self.need_reset = false;
        self.frames.push_back(Frame {
            start: true,
            step_end: true,
            ..Frame::observed(&step.observation)
        });
    }

    /// Plays `next` from the next episode on (hot reload), when the pilot can play it.
    pub(super) fn switch(&mut self, next: &Scenario) -> anyhow::Result<()> {
        let played = self.pilot.get_mut().expect("the pilot").adapt(next)?;
        self.env = Env::new(played.clone(), self.seed);
        self.played = played;
        self.rebuildable = true;
        Ok(())
    }

    /// A fresh environment from the scenario and seed, with `episodes` (their actions)
    /// played on it headlessly; the next step starts the episode after them.
    pub(super) fn rebuild(&mut self, episodes: &[Vec<Action>]) {
        let mut env = Env::new(self.played.clone(), self.seed);
        for actions in episodes {
            env.reset();
            for a in actions {
                env.step(a).expect("recorded actions were valid");
            }
        }
        self.env = env;
        self.frames.clear();
        self.need_reset = true;
    }

    /// Plays one agent step of episode `episode` (0-based, within the recording). Every
    /// game loop becomes a frame with `capture`, else only the last (all hits on it).
    pub(super) fn step(&mut self, episode: usize, capture: bool) -> anyhow::Result<PlayedStep> {
        let obs = self.env.observation().clone();
        let loop_before = obs.game_loop;
        let choice =
            self.pilot
                .get_mut()
                .expect("the pilot")
                .decide(&obs, episode, self.step_in_episode)?;
        let features = self.played.features.clone();
        let view = Arc::new(StepView {
            input: obs.feature_tensor(&features),
            channel_names: features.channel_names(),
            observation: obs,
            features,
            choice: choice.clone(),
        });
        let mut frames: Vec<Frame> = Vec::new();
        let mut hits = Vec::new();
        let step = self
            .env
            .step_observed(&choice.action, &mut |sim: &mut Simulation| {
                let loop_hits = sim.world().resource::<HitLog>().0.clone();
                if capture {
                    frames.push(Frame {
                        game_loop: sim.episode().game_loop,
                        units: sim.units(),
                        hits: loop_hits,
                        ..default()
                    });
                } else {
                    hits.extend(loop_hits);
                }
            })
            .map_err(|e| {
                anyhow::anyhow!(
                    "{} gave an invalid action {:?}: {e}",
                    self.pilot_name,
                    choice.action
                )
            })?;
        if frames.is_empty() {
            frames.push(Frame {
                hits,
                ..Frame::observed(&step.observation)
            });
        }
        self.step_in_episode += 1;
        frames[0].view = Some(view);
        let last = frames.last_mut().expect("one frame at least");
        last.step_end = true;
        last.reward = step.reward;
        last.outcome = step.outcome;
        self.need_reset = step.outcome.is_some();
        Ok(PlayedStep {
            frames,
            action: choice.action,
            reward: step.reward,
            outcome: step.outcome,
            game_loops: step.observation.game_loop.saturating_sub(loop_before),
        })
    }
}
