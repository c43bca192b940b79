//! The driver: steps the environment with the agent's actions at the chosen speed and
//! hands the display one frame per game loop (each agent step's `step_mul` loops are
//! captured as the environment plays them). Episodes follow one another on one
//! environment; every episode is recorded (in memory, and to a file with `--record`), which
//! is also how "restart episode" rebuilds the exact state before it.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime};

use bevy::math::Vec2;
use bevy::prelude::*;

use super::agent::{Agent, Decision};
use super::layout::FieldLayout;
use crate::env::{Action, Env, Observation, channels};
use crate::recording::{EpisodeRecord, Recorder, ScenarioSource, decode_action, scenario_hash};
use crate::scenario::{FeatureConfig, Scenario, UnitTypes};
use crate::sim::{GAME_LOOPS_PER_SECOND, Hit, HitLog, Outcome, Side, Simulation, UnitState};

/// Game speed: a multiple of real time (22.4 game loops/s), or as fast as possible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Speed {
    Times(u32),
    Max,
}

impl Speed {
    pub const ALL: [Speed; 6] = [
        Speed::Times(1),
        Speed::Times(2),
        Speed::Times(4),
        Speed::Times(8),
        Speed::Times(16),
        Speed::Max,
    ];

    fn index(self) -> usize {
        Self::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }

    pub fn faster(self) -> Self {
        Self::ALL[(self.index() + 1).min(Self::ALL.len() - 1)]
    }

    pub fn slower(self) -> Self {
        Self::ALL[self.index().saturating_sub(1)]
    }

    pub fn label(self) -> String {
        match self {
            Speed::Times(k) => format!("{k}x"),
            Speed::Max => "max".to_string(),
        }
    }
}

impl std::str::FromStr for Speed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim().to_ascii_lowercase();
        if s == "max" {
            return Ok(Speed::Max);
        }
        let k: u32 = s
            .trim_end_matches('x')
            .parse()
            .map_err(|_| format!("speed {s:?}: give 1, 2, 4, 8, 16 (optionally with x) or max"))?;
        Self::ALL
            .into_iter()
            .find(|sp| *sp == Speed::Times(k))
            .ok_or_else(|| format!("speed {s:?}: give 1, 2, 4, 8, 16 (optionally with x) or max"))
    }
}

/// A recording being played back, with what each episode must end as.
pub struct ReplayInfo {
    pub file: PathBuf,
    pub expected: Vec<EpisodeRecord>,
}

pub struct DriverConfig {
    pub source: ScenarioSource,
    pub unit_types: UnitTypes,
    pub seed: u64,
    pub agent: Agent,
    pub speed: Speed,
    pub paused: bool,
    /// Write the recording here after every episode.
    pub record: Option<PathBuf>,
    /// Reload the scenario file when it changes (between episodes).
    pub hot_reload: bool,
    pub replay: Option<ReplayInfo>,
    /// Quit after this many seconds / episodes, printing frame and game-loop rates.
    pub max_seconds: Option<f64>,
    pub max_episodes: Option<u32>,
    /// Play on this environment (e.g. a hand-built state) instead of a fresh one.
    pub env: Option<Env>,
}

impl DriverConfig {
    pub fn new(source: ScenarioSource, agent: Agent) -> Self {
        Self {
            source,
            unit_types: UnitTypes::shipped(),
            seed: 0,
            agent,
            speed: Speed::Times(1),
            paused: false,
            record: None,
            hot_reload: false,
            replay: None,
            max_seconds: None,
            max_episodes: None,
            env: None,
        }
    }
}

/// What the agent received and decided at the start of the agent step being shown.
pub struct StepView {
    pub observation: Arc<Observation>,
    pub features: FeatureConfig,
    /// The network input, `channels` x S x S, channel-major.
    pub input: Vec<f32>,
    pub channel_names: Vec<String>,
    pub decision: Decision,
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

/// A weapon that fired: drawn from attacker to victim for a few loops.
#[derive(Debug, Clone, Copy)]
pub struct Flash {
    pub from: Vec2,
    pub to: Vec2,
    pub from_radius: f32,
    pub to_radius: f32,
    pub side: Side,
    pub age: u32,
}

pub const FLASH_LOOPS: u32 = 3;

#[derive(Debug, Clone, Copy, Default)]
pub struct Stats {
    pub frames: u64,
    pub loops: u64,
    pub steps: u64,
    pub episodes: u64,
    pub start: Option<Instant>,
}

#[derive(Resource)]
pub struct Driver {
    source: ScenarioSource,
    unit_types: UnitTypes,
    /// The scenario as the environment plays it.
    pub played: Scenario,
    seed: u64,
    pub env: Env,
    agent: Mutex<Agent>,
    agent_name: String,
    /// The environment can be built again from the scenario and seed (restart).
    rebuildable: bool,
    pub speed: Speed,
    pub paused: bool,
    record_path: Option<PathBuf>,
    segment: u32,
    recorder: Recorder,
    replay: Option<ReplayInfo>,
    hot_reload: bool,
    watched: Option<SystemTime>,
    pending: Option<ScenarioSource>,
    pub reload_error: Option<String>,
    /// A line for the HUD, and the wall time until it shows.
    pub message: Option<(String, Instant)>,
    /// A lasting error (the player failed): shown until quit.
    pub error: Option<String>,
    pub episode: u32,
    /// Episodes shown before the current recording segment (a hot reload starts one).
    segment_offset: u32,
    pub score: [u32; 3],
    pub reward: f32,
    pub last_outcome: Option<Outcome>,
    step_in_episode: usize,
    need_reset: bool,
    frames: VecDeque<Frame>,
    pub shown: Frame,
    pub view: Option<Arc<StepView>>,
    /// Bumped whenever `view` changes (the panel redraws its images then).
    pub view_generation: u64,
    pub flashes: Vec<Flash>,
    hold: f32,
    budget: f64,
    /// Replay: every episode of the file has been shown.
    pub finished: bool,
    max_seconds: Option<f64>,
    max_episodes: Option<u32>,
    pub stats: Stats,
    pub layout: FieldLayout,
}

impl Driver {
    pub fn new(config: DriverConfig) -> anyhow::Result<Self> {
        let mut agent = config.agent;
        let played = agent.adapt(&config.source.scenario)?;
        let rebuildable = config.env.is_none();
        let env = match config.env {
            Some(env) => env,
            None => Env::new(played.clone(), config.seed),
        };
        let played = env.scenario().clone();
        let agent_name = agent.name();
        let recorder = Recorder::new(&config.source, &played, config.seed, &agent_name);
        let watched = config.source.file().and_then(modified);
        let layout = FieldLayout::new(*env.camera());
        Ok(Self {
            source: config.source,
            unit_types: config.unit_types,
            played,
            seed: config.seed,
            env,
            agent: Mutex::new(agent),
            agent_name,
            rebuildable,
            speed: config.speed,
            paused: config.paused,
            record_path: config.record,
            segment: 1,
            recorder,
            replay: config.replay,
            hot_reload: config.hot_reload,
            watched,
            pending: None,
            reload_error: None,
            message: None,
            error: None,
            episode: 0,
            segment_offset: 0,
            score: [0; 3],
            reward: 0.0,
            last_outcome: None,
            step_in_episode: 0,
            need_reset: true,
            frames: VecDeque::new(),
            shown: Frame::default(),
            view: None,
            view_generation: 0,
            flashes: Vec::new(),
            hold: 0.0,
            budget: 0.0,
            finished: false,
            max_seconds: config.max_seconds,
            max_episodes: config.max_episodes,
            stats: Stats::default(),
            layout,
        })
    }

    pub fn title(&self) -> String {
        match &self.replay {
            Some(r) => format!("replay {} ({})", r.file.display(), self.played.name),
            None => format!("{} playing {}", self.agent_name, self.played.name),
        }
    }

    pub fn agent_name(&self) -> &str {
        &self.agent_name
    }

    pub fn replay_file(&self) -> Option<&Path> {
        self.replay.as_ref().map(|r| r.file.as_path())
    }

    pub fn has_model(&self) -> bool {
        matches!(*self.agent.lock().expect("the agent"), Agent::Model { .. })
    }

    pub fn say(&mut self, line: impl Into<String>) {
        self.message = Some((
            line.into(),
            Instant::now() + std::time::Duration::from_secs(4),
        ));
    }

    /// Advances by `seconds` of wall time at the current speed.
    pub fn tick(&mut self, seconds: f32) {
        self.stats.frames += 1;
        self.stats.start.get_or_insert_with(Instant::now);
        if self.finished || self.error.is_some() || self.paused {
            return;
        }
        if self.hold > 0.0 {
            self.hold -= seconds;
            return;
        }
        match self.speed {
            Speed::Max => {
                let start = Instant::now();
                while !self.finished && self.error.is_none() && self.hold <= 0.0 {
                    self.play_step();
                    if start.elapsed().as_secs_f64() > 0.015 || self.limits_reached() {
                        break;
                    }
                }
                self.hold = 0.0;
            }
            Speed::Times(k) => {
                self.budget += seconds as f64 * k as f64 * GAME_LOOPS_PER_SECOND as f64;
                while self.budget >= 1.0
                    && self.hold <= 0.0
                    && !self.finished
                    && self.error.is_none()
                {
                    self.show_next_frame();
                    self.budget -= 1.0;
                    if self.limits_reached() {
                        break;
                    }
                }
                // After a stall (a slow frame, a hold), do not race to catch up.
                self.budget = self.budget.min(k as f64 * 2.0);
            }
        }
    }

    /// Whether `--max-seconds` / `--episodes` say to quit now.
    pub fn limits_reached(&self) -> bool {
        let elapsed = self.stats.start.map_or(0.0, |s| s.elapsed().as_secs_f64());
        self.max_seconds.is_some_and(|m| elapsed >= m)
            || self
                .max_episodes
                .is_some_and(|m| self.stats.episodes >= m as u64)
    }

    /// Frame and game-loop rates since the first frame.
    pub fn report(&self) -> String {
        let s = self.stats;
        let secs = s.start.map_or(0.0, |t| t.elapsed().as_secs_f64()).max(1e-9);
        format!(
            "{}: {} frames in {secs:.1} s = {:.1} frames/s; {} game loops = {:.0} game loops/s ({:.1}x real time); {} agent steps, {} episodes (speed {})",
            self.played.name,
            s.frames,
            s.frames as f64 / secs,
            s.loops,
            s.loops as f64 / secs,
            s.loops as f64 / secs / GAME_LOOPS_PER_SECOND as f64,
            s.steps,
            s.episodes,
            self.speed.label()
        )
    }

    /// Shows the next game loop, playing the next agent step when none is buffered.
    pub fn show_next_frame(&mut self) {
        if self.frames.is_empty() {
            self.compute_step();
        }
        if let Some(frame) = self.frames.pop_front() {
            self.apply(frame);
        }
    }

    /// Plays the rest of the current agent step (or the next one) at once: single-step.
    pub fn play_step(&mut self) {
        if self.frames.is_empty() {
            self.compute_step();
        }
        while let Some(frame) = self.frames.pop_front() {
            let end = frame.step_end;
            self.apply(frame);
            if end {
                break;
            }
        }
    }

    fn fail(&mut self, e: anyhow::Error) {
        let line = format!("{e:#}");
        eprintln!("error: {line}");
        self.error = Some(line);
    }

    fn compute_step(&mut self) {
        if self.finished || self.error.is_some() {
            return;
        }
        if self.need_reset {
            if let Err(e) = self.start_episode() {
                self.fail(e);
            }
            return;
        }
        if let Err(e) = self.agent_step() {
            self.fail(e);
        }
    }

    fn start_episode(&mut self) -> anyhow::Result<()> {
        if let Some(replay) = &self.replay
            && self.recorder.episodes().len() >= replay.expected.len()
        {
            self.finished = true;
            let line = format!(
                "replay finished: {} episode(s), each ended exactly as recorded",
                replay.expected.len()
            );
            eprintln!("{line}");
            self.say(line);
            return Ok(());
        }
        if let Some(next) = self.pending.take() {
            self.switch_scenario(next);
        }
        let step = self.env.reset();
        self.step_in_episode = 0;
        self.need_reset = false;
        self.frames.push_back(Frame {
            game_loop: step.observation.game_loop,
            units: step.observation.units.clone(),
            start: true,
            step_end: true,
            ..default()
        });
        Ok(())
    }

    /// Hot reload: the next episodes play `next` (a new recording segment with `--record`).
    fn switch_scenario(&mut self, next: ScenarioSource) {
        let played = match self.agent.lock().expect("the agent").adapt(&next.scenario) {
            Ok(p) => p,
            Err(e) => {
                self.reload_error = Some(format!("{e:#} (keeping the last good scenario)"));
                return;
            }
        };
        self.env = Env::new(played.clone(), self.seed);
        self.layout = FieldLayout::new(*self.env.camera());
        self.played = played;
        self.source = next;
        self.recorder = Recorder::new(&self.source, &self.played, self.seed, &self.agent_name);
        self.segment += 1;
        self.segment_offset = self.episode;
        self.rebuildable = true;
        let mut line = format!("reloaded {}", self.source.arg);
        if let Some(path) = self.record_file() {
            line += &format!("; recording continues in {}", path.display());
        }
        self.say(line);
    }

    fn record_file(&self) -> Option<PathBuf> {
        let path = self.record_path.as_ref()?;
        if self.segment == 1 {
            return Some(path.clone());
        }
        let stem = path
            .file_stem()
            .map_or("recording".into(), |s| s.to_string_lossy());
        let ext = path
            .extension()
            .map_or("json".into(), |s| s.to_string_lossy());
        Some(path.with_file_name(format!("{stem}-{}.{ext}", self.segment)))
    }

    fn agent_step(&mut self) -> anyhow::Result<()> {
        let obs = self.env.observation().clone();
        let loop_before = obs.game_loop;
        let episode_index = self.recorder.episodes().len();
        let decision = self.agent.lock().expect("the agent").decide(
            &obs,
            episode_index,
            self.step_in_episode,
        )?;
        let features = self.played.features.clone();
        let view = Arc::new(StepView {
            input: obs.feature_tensor(&features),
            channel_names: channel_names(&features),
            observation: obs,
            features,
            decision: decision.clone(),
        });
        let capture = self.speed != Speed::Max;
        let mut frames: Vec<Frame> = Vec::new();
        let mut hits = Vec::new();
        let step = self
            .env
            .step_observed(&decision.action, &mut |sim: &mut Simulation| {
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
                    self.agent_name,
                    decision.action
                )
            })?;
        if frames.is_empty() {
            frames.push(Frame {
                game_loop: step.observation.game_loop,
                units: step.observation.units.clone(),
                hits,
                ..default()
            });
        }
        self.stats.loops += u64::from(step.observation.game_loop.saturating_sub(loop_before));
        self.stats.steps += 1;
        self.recorder.step(&decision.action, step.reward);
        self.step_in_episode += 1;
        frames[0].view = Some(view);
        let last = frames.last_mut().expect("one frame at least");
        last.step_end = true;
        last.reward = step.reward;
        last.outcome = step.outcome;
        if let Some(outcome) = step.outcome {
            self.recorder.finish(&mut self.env, outcome);
            self.need_reset = true;
            self.end_of_episode_checks()?;
        }
        self.frames.extend(frames);
        Ok(())
    }

    fn end_of_episode_checks(&mut self) -> anyhow::Result<()> {
        let done = self.recorder.episodes().len();
        let got = self
            .recorder
            .episodes()
            .last()
            .expect("just finished")
            .clone();
        if let Some(replay) = &self.replay {
            let want = &replay.expected[done - 1];
            anyhow::ensure!(
                got.final_state == want.final_state && got.outcome == want.outcome,
                "{}: episode {done} replayed to {:?} with final state {}, the file says {:?} with {}",
                replay.file.display(),
                got.outcome,
                got.final_state,
                want.outcome,
                want.final_state
            );
            let line = format!(
                "episode {done} of {}: {:?}, final state {} as recorded",
                replay.expected.len(),
                got.outcome,
                got.final_state
            );
            self.say(line);
        }
        if let Some(path) = self.record_file() {
            self.recorder.save(&path)?;
        }
        Ok(())
    }

    fn apply(&mut self, frame: Frame) {
        if frame.start {
            self.episode += 1;
            self.reward = 0.0;
            self.last_outcome = None;
            self.flashes.clear();
        }
        for f in &mut self.flashes {
            f.age += 1;
        }
        self.flashes.retain(|f| f.age < FLASH_LOOPS);
        for hit in &frame.hits {
            let attacker = frame.units.iter().find(|u| u.entity == hit.attacker);
            let victim = frame.units.iter().find(|u| u.entity == hit.victim);
            if let Some(a) = attacker {
                self.flashes.push(Flash {
                    from: a.position,
                    to: hit.victim_position,
                    from_radius: a.radius,
                    to_radius: victim.map_or(0.3, |v| v.radius),
                    side: a.side,
                    age: 0,
                });
            }
        }
        if let Some(view) = &frame.view {
            self.view = Some(view.clone());
            self.view_generation += 1;
        }
        self.reward += frame.reward;
        if let Some(outcome) = frame.outcome {
            self.score[outcome as usize] += 1;
            self.last_outcome = Some(outcome);
            self.stats.episodes += 1;
            self.hold = match self.speed {
                Speed::Times(1) => 1.0,
                Speed::Times(_) => 0.4,
                Speed::Max => 0.0,
            };
        }
        self.shown = frame;
    }

    /// Plays the current episode again from its first step: the environment is rebuilt
    /// from the scenario and seed and the episodes before it are replayed headlessly. Between
    /// episodes, the one just finished restarts.
    pub fn restart(&mut self) {
        if !self.rebuildable {
            self.say("this state was built by hand: it cannot be restarted");
            return;
        }
        let mut keep = self.recorder.episodes().len();
        if self.need_reset && keep > 0 && self.last_outcome.is_some() {
            // Between episodes: the one just shown restarts.
            keep -= 1;
            if let Some(o) = self.last_outcome {
                self.score[o as usize] -= 1;
            }
        }
        let prefix: Vec<Vec<Action>> = self.recorder.episodes()[..keep]
            .iter()
            .map(|e| {
                e.actions
                    .iter()
                    .map(|a| decode_action(a).expect("recorded by this driver"))
                    .collect()
            })
            .collect();
        let mut env = Env::new(self.played.clone(), self.seed);
        for actions in &prefix {
            env.reset();
            for a in actions {
                env.step(a).expect("recorded actions were valid");
            }
        }
        self.env = env;
        self.recorder.truncate(keep);
        self.frames.clear();
        self.flashes.clear();
        self.need_reset = true;
        self.finished = false;
        self.error = None;
        self.hold = 0.0;
        self.episode = self.segment_offset + keep as u32;
        self.say(format!("restarted episode {}", self.episode + 1));
        self.show_next_frame();
    }

    /// Checks the scenario file for edits (call now and then): a good edit is taken at
    /// the next episode, a broken one is reported and the last good scenario kept.
    pub fn poll_scenario_file(&mut self) {
        if !self.hot_reload || self.replay.is_some() {
            return;
        }
        let Some(path) = self.source.file().map(Path::to_path_buf) else {
            return;
        };
        let now = modified(&path);
        if now == self.watched || now.is_none() {
            return;
        }
        self.watched = now;
        match ScenarioSource::load(&self.source.arg, &self.unit_types) {
            Ok(next) => {
                self.reload_error = None;
                if scenario_hash(&next.scenario) == scenario_hash(&self.source.scenario)
                    && self.pending.is_none()
                {
                    return;
                }
                self.say(format!(
                    "{} changed: the next episode plays it",
                    path.display()
                ));
                self.pending = Some(next);
            }
            Err(e) => {
                self.pending = None;
                self.reload_error = Some(format!("{e:#}"));
            }
        }
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// Names of the network input channels (see `env::features`).
pub fn channel_names(config: &FeatureConfig) -> Vec<String> {
    fn categories(what: &str, t: &[f32], out: &mut Vec<String>) {
        for i in 0..=t.len() {
            out.push(match (i.checked_sub(1).map(|j| t[j]), t.get(i)) {
                (None, Some(hi)) => format!("{what} < {hi}"),
                (Some(lo), Some(hi)) => format!("{what} {lo}-{hi}"),
                (Some(lo), None) => format!("{what} >= {lo}"),
                (None, None) => what.to_string(),
            });
        }
    }
    let mut out = vec!["self".into(), "enemy".into(), "selected".into()];
    categories("hp", &config.hp_thresholds, &mut out);
    if !config.shield_thresholds.is_empty() {
        categories("shields", &config.shield_thresholds, &mut out);
    }
    if config.buffs {
        out.push("buffs".into());
    }
    debug_assert_eq!(out.len(), channels(config));
    out
}

pub struct DriverPlugin;

impl Plugin for DriverPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            Update,
            (poll_scenario, drive).chain().in_set(ViewerSet::Drive),
        )
        .add_systems(Last, report_on_exit)
        .configure_sets(
            Update,
            (ViewerSet::Input, ViewerSet::Drive, ViewerSet::Draw).chain(),
        );
    }
}

/// The viewer's phases within a frame.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum ViewerSet {
    Input,
    Drive,
    Draw,
}

fn poll_scenario(mut driver: ResMut<Driver>, time: Res<Time>, mut last: Local<f32>) {
    if time.elapsed_secs() - *last >= 0.5 {
        *last = time.elapsed_secs();
        driver.poll_scenario_file();
    }
}

fn drive(mut driver: ResMut<Driver>, time: Res<Time>, mut exit: MessageWriter<AppExit>) {
    driver.tick(time.delta_secs());
    if driver.limits_reached() {
        exit.write(AppExit::Success);
    }
}

fn report_on_exit(driver: Res<Driver>, mut exits: MessageReader<AppExit>, mut done: Local<bool>) {
    if exits.read().next().is_some() && !*done {
        *done = true;
        println!("{}", driver.report());
    }
}
