//! Evaluation: players on scenarios, N episodes each, as a score table (recorded episode
//! by episode when asked, `eval --record-dir`); [`compare`] sets it beside a
//! [`reference`](mod@reference) table.

pub mod compare;
pub mod reference;

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use crate::env::{Action, ActionError, Env, FunctionId, Observation, VecEnv, env_seed};
use crate::players::{Player, Scripted};
use crate::progress::Progress;
use crate::recording::{Recorder, ScenarioSource};
use crate::scenario::Scenario;
use crate::sim::{Outcome, OutcomeCounts};

pub use compare::Comparison;
pub use reference::ReferenceTable;

/// Episodes of one evaluation are spread over this many environments, env i playing
/// episodes i, i + LANES, ...: a fixed split, so results do not depend on threads.
pub const LANES: usize = 16;

/// Players get seeds of their own, apart from the environments'.
const PLAYER_SALT: u64 = 0x05EE_D0F9_A7E5;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub scenario: String,
    pub player: String,
    pub episodes: u32,
    pub wins: u32,
    pub draws: u32,
    pub losses: u32,
    /// (wins + draws / 2) / episodes.
    pub score: f64,
    /// The player's attack_screen clicks, and those on a pixel showing an enemy: whether
    /// it picks targets or attack-moves (0 in rows scored before they were counted).
    #[serde(default)]
    pub attack_clicks: u64,
    #[serde(default)]
    pub attack_clicks_on_enemy: u64,
}

impl EvalRow {
    pub fn new(scenario: &str, player: &str, counts: OutcomeCounts, clicks: AttackClicks) -> Self {
        Self {
            scenario: scenario.to_string(),
            player: player.to_string(),
            episodes: counts.episodes(),
            wins: counts.wins,
            draws: counts.draws,
            losses: counts.losses,
            score: counts.score(),
            attack_clicks: clicks.clicks,
            attack_clicks_on_enemy: clicks.on_enemy,
        }
    }

    /// The share of attack clicks on an enemy (none without attack clicks).
    pub fn attack_on_enemy(&self) -> Option<f64> {
        (self.attack_clicks > 0)
            .then(|| self.attack_clicks_on_enemy as f64 / self.attack_clicks as f64)
    }
}

/// A player's attack_screen clicks, and those on an enemy in the observation it chose
/// them on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AttackClicks {
    pub clicks: u64,
    pub on_enemy: u64,
}

impl AttackClicks {
    pub fn count(&mut self, action: &Action, observation: &Observation) {
        if let (FunctionId::AttackScreen, Some(point)) = (action.function, action.points[0]) {
            self.clicks += 1;
            self.on_enemy += u64::from(observation.shows_enemy_at(point));
        }
    }
}

impl std::ops::AddAssign for AttackClicks {
    fn add_assign(&mut self, other: Self) {
        self.clicks += other.clicks;
        self.on_enemy += other.on_enemy;
    }
}

/// The mean of `rows`' scores: one number for a policy scored on several scenarios.
pub fn mean_score(rows: &[EvalRow]) -> f64 {
    rows.iter().map(|r| r.score).sum::<f64>() / rows.len() as f64
}

/// How an evaluation is played: its episode count, the seed its episodes are drawn from,
/// and the worker threads (which do not change the results).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSpec {
    pub episodes: u32,
    pub seed: u64,
    pub threads: usize,
}

/// Where [`evaluate`] writes its recordings: one file per lane,
/// `DIR/<scenario>-<player>-lane<NN>.json`, holding that lane's episodes in order.
pub struct RecordTo<'a> {
    pub dir: &'a Path,
    pub source: &'a ScenarioSource,
}

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Action(#[from] ActionError),
    #[error("{0:#}")]
    Record(anyhow::Error),
}

/// Plays `spec.episodes` episodes of `scenario`, each lane with its own player from
/// `make_player(seed)`, and counts the outcomes; records every episode when `record` is
/// given (the results are the same).
pub fn evaluate(
    scenario: &Scenario,
    player_name: &str,
    make_player: &(dyn Fn(u64) -> Box<dyn Player> + Sync),
    spec: EvalSpec,
    progress: &dyn Progress,
    record: Option<&RecordTo>,
) -> Result<EvalRow, EvalError> {
    let EvalSpec {
        episodes,
        seed,
        threads,
    } = spec;
    let lanes = LANES.min(episodes as usize).max(1);
    let mut envs = VecEnv::new(scenario, lanes, seed, threads);
    let agent_steps = AtomicU64::new(0);
    let counts = envs.run(|lane, env| {
        let mut player = make_player(env_seed(seed ^ PLAYER_SALT, lane as u64));
        let mine = (episodes as usize).saturating_sub(lane).div_ceil(lanes);
        let mut recorder = record
            .map(|r| Recorder::new(r.source, scenario, env_seed(seed, lane as u64), player_name));
        let (mut counts, mut clicks) = (OutcomeCounts::default(), AttackClicks::default());
        for _ in 0..mine {
            let episode =
                play_episode_recorded(env, player.as_mut(), &agent_steps, recorder.as_mut())?;
            counts.record(episode.outcome);
            clicks += episode.clicks;
            progress.inc(1);
        }
        if let (Some(recorder), Some(to)) = (recorder, record) {
            let file = to.dir.join(format!(
                "{}-{}-lane{lane:02}.json",
                file_safe(&scenario.name),
                file_safe(player_name)
            ));
            recorder.save(&file).map_err(EvalError::Record)?;
        }
        Ok::<_, EvalError>((counts, clicks))
    });
    let (mut total, mut all_clicks) = (OutcomeCounts::default(), AttackClicks::default());
    for lane in counts {
        let (counts, clicks) = lane?;
        total += counts;
        all_clicks += clicks;
    }
    Ok(EvalRow::new(&scenario.name, player_name, total, all_clicks))
}

/// A player for each environment lane, from the lane's seed.
pub type PlayerFactory<'a> = Box<dyn Fn(u64) -> Box<dyn Player> + Sync + 'a>;

/// Something a score table has rows for: a scripted player, a trained model.
pub struct Contender<'a> {
    pub name: String,
    /// The scenario as this contender plays it (a model sees its own screen size), and
    /// its players.
    prepare: Box<dyn Fn(&Scenario) -> anyhow::Result<(Scenario, PlayerFactory<'a>)> + 'a>,
}

impl<'a> Contender<'a> {
    pub fn new(
        name: String,
        prepare: impl Fn(&Scenario) -> anyhow::Result<(Scenario, PlayerFactory<'a>)> + 'a,
    ) -> Self {
        Self {
            name,
            prepare: Box::new(prepare),
        }
    }

    pub fn scripted(player: Scripted) -> Self {
        Self::new(player.name().to_string(), move |scenario| {
            Ok((scenario.clone(), Box::new(move |seed| player.player(seed))))
        })
    }

    /// This contender's score table row on `scenario`.
    pub fn play(
        &self,
        scenario: &Scenario,
        spec: EvalSpec,
        progress: &dyn Progress,
        record: Option<&RecordTo>,
    ) -> anyhow::Result<EvalRow> {
        let (scenario, players) = (self.prepare)(scenario)?;
        Ok(evaluate(
            &scenario, &self.name, &players, spec, progress, record,
        )?)
    }
}

/// Every contender on every scenario, `spec.episodes` each, in that order (the scenario
/// the outer loop); recordings go to `record_dir` when given.
pub fn score_table(
    sources: &[ScenarioSource],
    contenders: &[Contender],
    spec: EvalSpec,
    progress: &dyn Progress,
    record_dir: Option<&Path>,
) -> anyhow::Result<Vec<EvalRow>> {
    let mut rows = Vec::new();
    for source in sources {
        let record = record_dir.map(|dir| RecordTo { dir, source });
        for contender in contenders {
            progress.set_message(format!("{} {}", source.scenario.name, contender.name));
            rows.push(contender.play(&source.scenario, spec, progress, record.as_ref())?);
        }
    }
    Ok(rows)
}

/// What one whole episode came to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayedEpisode {
    pub outcome: Outcome,
    pub clicks: AttackClicks,
}

/// One whole episode.
pub fn play_episode(
    env: &mut Env,
    player: &mut dyn Player,
    agent_steps: &AtomicU64,
) -> Result<PlayedEpisode, ActionError> {
    play_episode_recorded(env, player, agent_steps, None)
}

/// [`play_episode`], adding the episode to `recorder` when given.
pub fn play_episode_recorded(
    env: &mut Env,
    player: &mut dyn Player,
    agent_steps: &AtomicU64,
    mut recorder: Option<&mut Recorder>,
) -> Result<PlayedEpisode, ActionError> {
    let mut step = env.reset();
    let mut clicks = AttackClicks::default();
    loop {
        let action = player.act(&step.observation);
        clicks.count(&action, &step.observation);
        step = env.step(&action)?;
        if let Some(r) = recorder.as_deref_mut() {
            r.step(&action, step.reward);
        }
        agent_steps.fetch_add(1, Ordering::Relaxed);
        if let Some(outcome) = step.outcome {
            if let Some(r) = recorder {
                r.finish(env, outcome);
            }
            return Ok(PlayedEpisode { outcome, clicks });
        }
    }
}

/// A name made safe for a file name (a model's run directory, say).
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect::<String>()
        .trim_matches(['_', '.'])
        .to_string()
}

/// The score table as Markdown.
pub fn markdown(rows: &[EvalRow]) -> String {
    let mut out = String::from(
        "| scenario | player | episodes | wins | draws | losses | score | attack clicks on an enemy |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let on_enemy = r
            .attack_on_enemy()
            .map_or("–".into(), |share| format!("{share:.3}"));
        out += &format!(
            "| {} | {} | {} | {} | {} | {} | {:.3} | {on_enemy} |\n",
            r.scenario, r.player, r.episodes, r.wins, r.draws, r.losses, r.score
        );
    }
    out
}

pub fn write_csv(rows: &[EvalRow], path: &std::path::Path) -> anyhow::Result<()> {
    let mut writer = csv::Writer::from_path(path)?;
    for r in rows {
        writer.serialize(r)?;
    }
    writer.flush()?;
    Ok(())
}
