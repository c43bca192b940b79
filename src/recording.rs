//! Episode recordings: compact JSON files holding what it takes to play episodes again
//! bit-exactly (the simulation is deterministic): the scenario (its argument, its text and a
//! hash of the resolved scenario, unit statistics included), the environment seed, and per
//! episode the action sequence, the outcome and a hash of the final state.
//!
//! A file holds the episodes played one after another on one environment
//! (`Env::new(scenario, seed)`, then `reset` + steps per episode), since an episode's layout
//! depends on the episodes before it. [`Recording::verify`] plays a file headlessly and
//! refuses it, naming the file and what differs, when the scenario changed since it was
//! recorded, the file was edited, or the replay does not end as recorded.

use std::path::Path;

use anyhow::{Context, bail, ensure};
use serde::{Deserialize, Serialize};

use crate::env::{Action, Env, FunctionId, Point, StepType};
use crate::scenario::{SHIPPED_SCENARIOS, Scenario, UnitTypes, resolve_scenario};
use crate::sim::Outcome;
use crate::stable_hash::fnv1a;

/// Version 4: the reference maps' game (spawn boxes, opening order, game-time limits, the
/// camera offset, the within-loop attack order, damage points, backswing, scan slots).
/// Version 3: state and scenario hashes are FNV-1a of defined bytes (version 2's state hash
/// was `DefaultHasher`'s, its scenario hash of the `Debug` text). Version 2: episodes start
/// in a new physics world and ties go by spawn order.
pub const FORMAT: &str = "skirmish-recording/4";

/// A hash of everything that decides how a scenario plays (map, armies with their full unit
/// statistics, rules, screen): not where it was loaded from.
pub fn scenario_hash(scenario: &Scenario) -> String {
    let mut s = scenario.clone();
    s.origin = String::new();
    // postcard's encoding is specified (little-endian floats, varint integers).
    let bytes = postcard::to_stdvec(&s).expect("a scenario serialises");
    format!("{:016x}", fnv1a(&bytes))
}

/// A scenario together with the text it was parsed from.
#[derive(Debug, Clone)]
pub struct ScenarioSource {
    /// As given on the command line: a file path or a shipped scenario's name.
    pub arg: String,
    pub text: String,
    pub scenario: Scenario,
}

impl ScenarioSource {
    pub fn load(arg: &str, unit_types: &UnitTypes) -> anyhow::Result<Self> {
        let scenario = resolve_scenario(arg, unit_types)?;
        let text = if Path::new(arg).exists() {
            std::fs::read_to_string(arg).with_context(|| format!("cannot read {arg}"))?
        } else {
            SHIPPED_SCENARIOS
                .iter()
                .find(|(name, _)| *name == arg)
                .map(|(_, text)| text.to_string())
                .unwrap_or_default()
        };
        Ok(Self {
            arg: arg.to_string(),
            text,
            scenario,
        })
    }

    /// The file to watch for edits, when the scenario came from one.
    pub fn file(&self) -> Option<&Path> {
        let path = Path::new(&self.arg);
        path.is_file().then_some(path)
    }
}

/// One episode: `reset`, then these actions, ending as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Per agent step `[function id, x, y, x2, y2]`, as many points as the function takes.
    pub actions: Vec<Vec<u32>>,
    pub outcome: Outcome,
    pub reward: f32,
    pub game_loops: u32,
    /// `Simulation::state_hash` after the last step, hex.
    pub final_state: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    pub format: String,
    /// The scenario argument as given (a file path or a shipped name); replay resolves it.
    pub scenario: String,
    pub scenario_name: String,
    /// The screen size played (a model plays at its network's size).
    pub screen_size: u32,
    /// [`scenario_hash`] of the scenario as played.
    pub scenario_hash: String,
    /// The scenario file's text when recorded, to say what changed since.
    pub scenario_text: String,
    pub seed: u64,
    pub player: String,
    pub episodes: Vec<EpisodeRecord>,
    /// FNV-1a of all the fields above, hex: a file edited by hand is refused.
    pub checksum: String,
}

pub fn encode_action(action: &Action) -> Vec<u32> {
    let mut out = vec![action.function.id() as u32];
    for p in action.points.iter().flatten() {
        out.extend([p.x, p.y]);
    }
    out
}

pub fn decode_action(code: &[u32]) -> Result<Action, String> {
    let (&id, rest) = code.split_first().ok_or("an empty action")?;
    let function = u16::try_from(id)
        .ok()
        .and_then(FunctionId::from_id)
        .ok_or_else(|| format!("unknown function id {id}"))?;
    if rest.len() != 2 * function.points() {
        return Err(format!(
            "function {} takes {} screen point(s), the file gives {} number(s)",
            function.name(),
            function.points(),
            rest.len()
        ));
    }
    let mut points = [None, None];
    for (i, xy) in rest.chunks(2).enumerate() {
        points[i] = Some(Point::new(xy[0], xy[1]));
    }
    Ok(Action { function, points })
}

/// Collects the episodes played on one environment.
#[derive(Debug, Clone)]
pub struct Recorder {
    recording: Recording,
    current: Vec<Vec<u32>>,
    reward: f32,
}

impl Recorder {
    /// `played` is the scenario as the environment plays it (e.g. adapted to a model).
    pub fn new(source: &ScenarioSource, played: &Scenario, seed: u64, player: &str) -> Self {
        Self {
            recording: Recording {
                format: FORMAT.to_string(),
                scenario: source.arg.clone(),
                scenario_name: played.name.clone(),
                screen_size: played.screen_size,
                scenario_hash: scenario_hash(played),
                scenario_text: source.text.clone(),
                seed,
                player: player.to_string(),
                episodes: Vec::new(),
                checksum: String::new(),
            },
            current: Vec::new(),
            reward: 0.0,
        }
    }

    /// An action the environment accepted, and the reward its step gave.
    pub fn step(&mut self, action: &Action, reward: f32) {
        self.current.push(encode_action(action));
        self.reward += reward;
    }

    /// Ends the episode: call right after its last step, before any reset.
    pub fn finish(&mut self, env: &mut Env, outcome: Outcome) {
        let sim = env.simulation();
        let record = EpisodeRecord {
            actions: std::mem::take(&mut self.current),
            outcome,
            reward: self.reward,
            game_loops: sim.episode().game_loop,
            final_state: format!("{:016x}", sim.state_hash()),
        };
        self.reward = 0.0;
        self.recording.episodes.push(record);
    }

    /// Drops the episode in progress (the viewer restarts it).
    pub fn abandon(&mut self) {
        self.current.clear();
        self.reward = 0.0;
    }

    /// Keeps the first `n` finished episodes (the viewer restarts episode `n + 1`).
    pub fn truncate(&mut self, n: usize) {
        self.recording.episodes.truncate(n);
        self.abandon();
    }

    pub fn episodes(&self) -> &[EpisodeRecord] {
        &self.recording.episodes
    }

    /// The recording so far (finished episodes only), sealed with its checksum.
    pub fn recording(&self) -> Recording {
        let mut r = self.recording.clone();
        r.seal();
        r
    }

    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        self.recording().save(path)
    }
}

/// What [`Recording::verify`] checked.
#[derive(Debug, Clone)]
pub struct Verified {
    pub scenario: Scenario,
    pub episodes: Vec<EpisodeRecord>,
    pub actions: Vec<Vec<Action>>,
}

impl Recording {
    fn compute_checksum(&self) -> String {
        let mut unsealed = self.clone();
        unsealed.checksum = String::new();
        let json = serde_json::to_string(&unsealed).expect("a recording serialises");
        format!("{:016x}", fnv1a(json.as_bytes()))
    }

    /// Sets the checksum to match the content.
    pub fn seal(&mut self) {
        self.checksum = self.compute_checksum();
    }

    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let json = serde_json::to_string(self)?;
        crate::files::write_atomic(path, json.as_bytes())
            .with_context(|| format!("writing the recording {}", path.display()))
    }

    /// Reads a file, refusing anything that is not an unmodified recording.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let name = path.display();
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {name}"))?;
        let recording: Recording = serde_json::from_str(&text)
            .with_context(|| format!("{name}: not a skirmish recording"))?;
        if recording.format != FORMAT {
            let version = |f: &str| f.strip_prefix("skirmish-recording/")?.parse::<u32>().ok();
            let which = match (version(&recording.format), version(FORMAT)) {
                (Some(found), Some(ours)) if found < ours => "an older format",
                _ => "a format this build does not know",
            };
            bail!(
                "{name}: recorded by {which} ({:?}); this build reads {FORMAT:?}: record the episodes again",
                recording.format
            );
        }
        let expected = recording.compute_checksum();
        ensure!(
            recording.checksum == expected,
            "{name}: refused: the checksum does not match the content (stored {}, computed {expected}): the file was modified after it was recorded",
            recording.checksum
        );
        Ok(recording)
    }

    /// The scenario as recorded, resolved again from its argument, or why it no longer
    /// matches (naming the file and the first line that changed).
    pub fn scenario(&self, path: &Path, unit_types: &UnitTypes) -> anyhow::Result<Scenario> {
        let name = path.display();
        let source = ScenarioSource::load(&self.scenario, unit_types)
            .with_context(|| format!("{name}: cannot load its scenario {:?}", self.scenario))?;
        let mut scenario = source.scenario.clone();
        scenario.screen_size = self.screen_size;
        let hash = scenario_hash(&scenario);
        if hash != self.scenario_hash {
            let what = first_difference(&self.scenario_text, &source.text).unwrap_or_else(|| {
                "the scenario text is the same, so the unit types differ".to_string()
            });
            bail!(
                "{name}: refused: recorded on a different version of scenario {:?} ({}): recorded hash {}, now {hash}; {what}",
                self.scenario,
                scenario.origin,
                self.scenario_hash
            );
        }
        Ok(scenario)
    }

    /// Plays every episode headlessly and checks that each ends exactly as recorded.
    pub fn verify(&self, path: &Path, unit_types: &UnitTypes) -> anyhow::Result<Verified> {
        let name = path.display();
        let scenario = self.scenario(path, unit_types)?;
        let mut actions = Vec::new();
        for (e, episode) in self.episodes.iter().enumerate() {
            let decoded = episode
                .actions
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    decode_action(a).map_err(|m| format!("episode {} step {}: {m}", e + 1, i + 1))
                })
                .collect::<Result<Vec<_>, _>>()
                .map_err(|m| anyhow::anyhow!("{name}: {m}"))?;
            actions.push(decoded);
        }
        let mut env = Env::new(scenario.clone(), self.seed);
        for (e, (episode, actions)) in self.episodes.iter().zip(&actions).enumerate() {
            let n = e + 1;
            env.reset();
            let mut outcome = None;
            for (i, action) in actions.iter().enumerate() {
                ensure!(
                    outcome.is_none(),
                    "{name}: refused: episode {n} ended after {i} steps, the file goes on to {}",
                    actions.len()
                );
                let step = env.step(action).map_err(|err| {
                    anyhow::anyhow!("{name}: refused: episode {n} step {}: {err}", i + 1)
                })?;
                debug_assert_ne!(step.step_type, StepType::First);
                outcome = step.outcome;
            }
            let outcome = outcome.with_context(|| {
                format!(
                    "{name}: refused: episode {n} has not ended after its {} recorded steps",
                    actions.len()
                )
            })?;
            ensure!(
                outcome == episode.outcome,
                "{name}: refused: episode {n} replays to a {outcome:?}, the file says {:?}",
                episode.outcome
            );
            let sim = env.simulation();
            let state = format!("{:016x}", sim.state_hash());
            ensure!(
                state == episode.final_state && sim.episode().game_loop == episode.game_loops,
                "{name}: refused: episode {n} replays to final state {state} at game loop {}, the file says {} at {}",
                sim.episode().game_loop,
                episode.final_state,
                episode.game_loops
            );
        }
        Ok(Verified {
            scenario,
            episodes: self.episodes.clone(),
            actions,
        })
    }
}

/// The first line that differs between two texts, as a message.
fn first_difference(recorded: &str, now: &str) -> Option<String> {
    let (a, b): (Vec<&str>, Vec<&str>) = (recorded.lines().collect(), now.lines().collect());
    (0..a.len().max(b.len())).find_map(|i| {
        let (x, y) = (a.get(i).copied(), b.get(i).copied());
        (x != y).then(|| {
            format!(
                "line {} was {:?}, is now {:?}",
                i + 1,
                x.unwrap_or("<end of file>"),
                y.unwrap_or("<end of file>")
            )
        })
    })
}
