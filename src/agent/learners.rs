//! Independent learners trained side by side, the best of their networks delivered.
//!
//! At a small budget what a DQN run ends with depends on its seed more than on any
//! option tried (docs/learning: on 8m at 60k env steps one seed's greedy policy scores
//! 0.38 and the next 0.65). Several seeds trained at once, each in a run directory and a
//! process of its own (one per core costs the wall time of one run), then model
//! selection across restarts. Each learner offers two candidates, its best-validated
//! networks and its last, and every candidate is scored on the same fresh selection
//! episodes, more of them than a validation has: a best validation is the highest of
//! many noisy scores, so it overstates its networks (on 8m at 100k env steps the
//! best-validated networks scored below the last in 4 of 6 learners over 1,000
//! episodes). The episodes come from a stream of their own, so the delivered model is
//! scored on episodes it was not chosen on.

use std::ffi::OsString;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use burn::tensor::Device;

use super::evaluation::{Validation, evaluate_policy, first_best};
use super::run::{
    CHECKPOINT_FILE, CONFIG_FILE, EVAL_FILE, LAST_MODEL_FILE, LAST_TARGET_FILE, LEARNERS_FILE,
    LOCK_FILE, METRICS_FILE, MODEL_FILE, Model, Networks, PARTIAL_SUFFIX, TARGET_FILE,
    VALIDATION_FILE, read_checkpoint, read_run_config, write_atomic,
};
use crate::eval::{EvalRow, EvalSpec, mean_score};
use crate::files::{read_json, read_toml_if_present};
use crate::process::{LogFile, Supervisor};
use crate::progress::Progress;
use crate::scenario::Scenario;

/// Greedy episodes each candidate is scored on when a learners run is delivered, unless
/// `train --selection-episodes` says otherwise: 1,000 put the binomial noise at 0.016,
/// against 0.035 for the cpu preset's 200-episode validations.
pub const SELECTION_EPISODES: u32 = 1000;

/// The selection episodes' seed is this salt of the first learner's seed: a stream apart
/// from every learner's validations (another salt) and final evaluation (seed + 1), and
/// from the tables' (seed 0 by default).
const SELECTION_SALT: u64 = 0x5E1E_C7ED_0C0D;

/// What a learners run records in its directory ([`LEARNERS_FILE`]): written when it
/// starts (the seeds) and again when it has delivered (the choice).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnersRecord {
    /// Learner i's seed; its run directory is [`learner_dir`]`(dir, i)`.
    pub seeds: Vec<u64>,
    /// Greedy episodes each candidate is scored on at delivery, and their seed
    /// (`skirmish eval --seed` with it replays them; written at delivery in runs started
    /// before there was a selection).
    #[serde(default = "selection_episodes")]
    pub selection_episodes: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection_seed: Option<u64>,
    /// Each learner's best validation score, once delivered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub best_validation: Vec<f64>,
    /// The delivered learner, whose run files the directory holds copies of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen: Option<usize>,
    /// Which of the chosen learner's networks `model.bpk` holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen_networks: Option<Networks>,
    /// Learner i's candidates' scores on the selection episodes, once delivered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub candidates: Vec<CandidateScores>,
}

fn selection_episodes() -> u32 {
    SELECTION_EPISODES
}

fn selection_seed(seeds: &[u64]) -> u64 {
    seeds.first().copied().unwrap_or(0) ^ SELECTION_SALT
}

/// A learner's two candidates, scored on the selection episodes (the mean over the
/// run's scenarios).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CandidateScores {
    /// Its best-validated networks (its `model.bpk`).
    pub validated: f64,
    /// Its last networks (its `last-model.bpk`).
    pub last: f64,
}

/// The candidate to deliver: the highest-scoring, the first on ties (a learner's
/// validated networks before its last, learner 0 before learner 1).
pub fn best_candidate(scores: &[CandidateScores]) -> Option<(usize, Networks)> {
    let flat = scores.iter().flat_map(|s| [s.validated, s.last]);
    first_best(flat).map(|i| match i % 2 {
        0 => (i / 2, Networks::Delivered),
        _ => (i / 2, Networks::Last),
    })
}

/// Where a learners run's candidates are scored: its training scenarios, with the
/// threads and device of the command that delivers it.
pub struct Scoring<'a> {
    pub scenarios: &'a [Scenario],
    pub threads: usize,
    pub device: &'a Device,
}

/// Learner i of a run of `seed` trains with seed `seed * learners + i`: each learner is
/// exactly the single run of its own seed, and with one number of learners the runs of
/// seeds 0, 1, 2, ... never share a learner.
pub fn learner_seeds(seed: u64, learners: usize) -> anyhow::Result<Vec<u64>> {
    let n = learners as u64;
    let first = seed
        .checked_mul(n)
        .filter(|first| first.checked_add(n).is_some())
        .with_context(|| format!("seed {seed} with {learners} learners: seeds beyond u64"))?;
    Ok((first..first + n).collect())
}

pub fn learner_dir(dir: &Path, learner: usize) -> PathBuf {
    dir.join(format!("learner-{learner}"))
}

/// What learner i's process writes to stdout and stderr.
pub fn learner_log(dir: &Path, learner: usize) -> PathBuf {
    dir.join(format!("learner-{learner}.log"))
}

/// A learners run's record, if `dir` holds one.
pub fn read_learners(dir: &Path) -> anyhow::Result<Option<LearnersRecord>> {
    read_toml_if_present(&dir.join(LEARNERS_FILE), "learners record")
}

fn write_learners(dir: &Path, record: &LearnersRecord) -> anyhow::Result<()> {
    write_atomic(
        &dir.join(LEARNERS_FILE),
        toml::to_string(record)?.as_bytes(),
    )
}

/// Starts a learners run in `dir`, a directory [`super::run::new_run_dir`] gave, its
/// candidates to be scored on `selection_episodes` each.
pub fn start_learners(dir: &Path, seeds: &[u64], selection_episodes: u32) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let record = LearnersRecord {
        seeds: seeds.to_vec(),
        selection_episodes,
        selection_seed: Some(selection_seed(seeds)),
        best_validation: Vec::new(),
        chosen: None,
        chosen_networks: None,
        candidates: Vec::new(),
    };
    write_learners(dir, &record)
}

/// A finished learner's best validation score.
fn best_validation(dir: &Path) -> anyhow::Result<f64> {
    let path = dir.join(VALIDATION_FILE);
    anyhow::ensure!(
        path.exists(),
        "{} is missing: learners are chosen by validation, so their configuration needs \
         validation on (validation.every > 0)",
        path.display()
    );
    let validations: Vec<Validation> = read_json(&path)?;
    let best = first_best(validations.iter().map(|v| v.score))
        .with_context(|| format!("{} lists no validation", path.display()))?;
    Ok(validations[best].score)
}

/// The greedy score table rows of a learner's `which` networks on `scenarios`.
fn candidate_rows(
    learner: &Path,
    which: Networks,
    scoring: &Scoring,
    spec: EvalSpec,
) -> anyhow::Result<Vec<EvalRow>> {
    let model = Model::load_networks(learner, which, scoring.device)?;
    scoring
        .scenarios
        .iter()
        .map(|scenario| {
            let adapted = model.adapt(scenario);
            evaluate_policy(&model.policy(&adapted), &adapted, "trained", spec, 0.0)
        })
        .collect()
}

/// Scores every learner's candidates on the selection episodes, delivers the best (see
/// [`best_candidate`]) and copies its learner's run files (model, target, configuration,
/// checkpoint info, metrics, validations, evaluation) into `dir`, which is then a run
/// directory that `eval`, `watch` and `experiment` read as any other. When the last
/// networks are chosen they become `model.bpk` and `target.bpk`, the checkpoint info
/// says so, and `eval.json` is their own final evaluation (the learner's episodes).
/// `config.toml` is copied last and the record after it, so an interrupted delivery
/// leaves no half a run, and delivering again (as `train --resume` does) gives the same
/// files.
pub fn deliver_best_learner(dir: &Path, scoring: &Scoring) -> anyhow::Result<LearnersRecord> {
    let mut record =
        read_learners(dir)?.with_context(|| format!("{} holds no learners run", dir.display()))?;
    let seed = *record
        .selection_seed
        .get_or_insert_with(|| selection_seed(&record.seeds));
    let spec = EvalSpec {
        episodes: record.selection_episodes,
        seed,
        threads: scoring.threads,
    };
    let mut best_validations = Vec::new();
    let mut scores = Vec::new();
    for i in 0..record.seeds.len() {
        let learner = learner_dir(dir, i);
        best_validations.push(best_validation(&learner)?);
        let score = |which| candidate_rows(&learner, which, scoring, spec).map(|r| mean_score(&r));
        scores.push(CandidateScores {
            validated: score(Networks::Delivered)?,
            last: score(Networks::Last)?,
        });
    }
    let (chosen, networks) =
        best_candidate(&scores).context("a learners run has at least one learner")?;
    let from = learner_dir(dir, chosen);
    let mut copies = delivered_copies(&from, networks, scoring)?;
    copies.push((CONFIG_FILE.to_string(), read_file(&from.join(CONFIG_FILE))?));
    for (name, bytes) in &copies {
        write_atomic(&dir.join(name), bytes)?;
    }
    record.best_validation = best_validations;
    record.candidates = scores;
    record.chosen = Some(chosen);
    record.chosen_networks = Some(networks);
    write_learners(dir, &record)?;
    Ok(record)
}

fn read_file(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

/// The run files a delivery of learner `from`'s `networks` writes, by name, apart from
/// its configuration: its own files, with the last networks in the model's place when
/// they are delivered.
fn delivered_copies(
    from: &Path,
    networks: Networks,
    scoring: &Scoring,
) -> anyhow::Result<Vec<(String, Vec<u8>)>> {
    let mut copies = Vec::new();
    for name in learner_files(from)? {
        let source = match (networks, name.as_str()) {
            (Networks::Last, MODEL_FILE) => LAST_MODEL_FILE,
            (Networks::Last, TARGET_FILE) => LAST_TARGET_FILE,
            _ => &name,
        };
        copies.push((name.clone(), read_file(&from.join(source))?));
    }
    if networks == Networks::Last {
        let mut info = read_checkpoint(from)?
            .with_context(|| format!("{}: no checkpoint record", from.display()))?;
        info.model_env_step = None;
        let run = read_run_config(from)?;
        let final_evaluation = EvalSpec {
            episodes: run.train.eval_episodes,
            seed: run.seed.wrapping_add(1),
            threads: scoring.threads,
        };
        let rows = candidate_rows(from, Networks::Last, scoring, final_evaluation)?;
        for (name, bytes) in [
            (CHECKPOINT_FILE, toml::to_string(&info)?.into_bytes()),
            (EVAL_FILE, serde_json::to_string_pretty(&rows)?.into_bytes()),
        ] {
            copies.retain(|(n, _)| n != name);
            copies.push((name.to_string(), bytes));
        }
    }
    Ok(copies)
}

/// A learner's run files but its configuration, lock and half-written files, sorted.
fn learner_files(from: &Path) -> anyhow::Result<Vec<String>> {
    let mut files = Vec::new();
    for entry in
        std::fs::read_dir(from).with_context(|| format!("cannot read {}", from.display()))?
    {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let skipped = name == LOCK_FILE || name == CONFIG_FILE || name.ends_with(PARTIAL_SUFFIX);
        if entry.file_type()?.is_file() && !skipped {
            files.push(name);
        }
    }
    files.sort();
    Ok(files)
}

/// Runs this program once per argument list, all at once, learner i logging to
/// [`learner_log`] (appended, so a resumed run keeps what came before); `progress`
/// follows the learners' env steps summed. The learners die with this process.
pub fn run_learners(
    dir: &Path,
    commands: &[Vec<OsString>],
    progress: &dyn Progress,
) -> anyhow::Result<()> {
    let mut learners = Supervisor::of_this_program(LEARNER_POLL)?;
    for (i, args) in commands.iter().enumerate() {
        learners.spawn(i, args, &learner_log(dir, i), LogFile::Append)?;
    }
    progress.set_message(format!("logs: {}", learner_log(dir, 0).display()));
    let watch = || {
        let done = (0..commands.len())
            .map(|i| trained_env_steps(&learner_dir(dir, i)))
            .sum();
        progress.set_position(done);
    };
    let mut failed = Vec::new();
    while let Some(ended) = learners.next_ended(watch) {
        let i = ended.key;
        match ended.status {
            Ok(status) if status.success() => {}
            Ok(status) => failed.push(format!(
                "learner {i} ({status}; its log: {})",
                learner_log(dir, i).display()
            )),
            Err(e) => failed.push(format!("learner {i} (cannot be waited for: {e})")),
        }
    }
    progress.finish();
    anyhow::ensure!(
        failed.is_empty(),
        "failed: {}; the others ran to their end, and `skirmish train --resume {}` goes on \
         from the failed ones' last checkpoints",
        failed.join(", "),
        dir.display()
    );
    Ok(())
}

/// How often running learners are looked at (and their progress read).
const LEARNER_POLL: Duration = Duration::from_secs(1);

/// How far a run has trained: the env step (the first field) of its metrics' last whole
/// row, read from the file's end.
fn trained_env_steps(dir: &Path) -> u64 {
    let Ok(mut file) = File::open(dir.join(METRICS_FILE)) else {
        return 0;
    };
    let tail = file.seek(SeekFrom::End(0)).unwrap_or(0).min(4096);
    let mut text = String::new();
    let read = file
        .seek(SeekFrom::End(-(tail as i64)))
        .and_then(|_| file.read_to_string(&mut text));
    if read.is_err() {
        return 0;
    }
    text.lines()
        .rev()
        .skip(usize::from(!text.ends_with('\n'))) // a row still being written
        .find_map(|line| line.split(',').next()?.parse().ok())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_of_different_runs_never_overlap() {
        assert_eq!(learner_seeds(0, 1).unwrap(), vec![0]);
        assert_eq!(learner_seeds(5, 1).unwrap(), vec![5]);
        assert_eq!(learner_seeds(0, 2).unwrap(), vec![0, 1]);
        assert_eq!(learner_seeds(1, 2).unwrap(), vec![2, 3]);
        assert_eq!(learner_seeds(2, 3).unwrap(), vec![6, 7, 8]);
        assert!(learner_seeds(u64::MAX / 2, 2).is_err());
    }

    #[test]
    fn the_best_candidate_is_the_first_of_the_highest() {
        let scores = |pairs: &[(f64, f64)]| -> Vec<CandidateScores> {
            pairs
                .iter()
                .map(|&(validated, last)| CandidateScores { validated, last })
                .collect()
        };
        let (validated, last) = (Networks::Delivered, Networks::Last);
        assert_eq!(best_candidate(&[]), None);
        assert_eq!(best_candidate(&scores(&[(0.4, 0.3)])), Some((0, validated)));
        assert_eq!(best_candidate(&scores(&[(0.4, 0.5)])), Some((0, last)));
        assert_eq!(
            best_candidate(&scores(&[(0.4, 0.6), (0.5, 0.2)])),
            Some((0, last))
        );
        assert_eq!(
            best_candidate(&scores(&[(0.6, 0.6), (0.6, 0.6)])),
            Some((0, validated))
        );
        assert_eq!(
            best_candidate(&scores(&[(0.2, 0.1), (0.3, 0.7)])),
            Some((1, last))
        );
    }
}
