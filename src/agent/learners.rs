//! Independent learners trained side by side, the best-validated one delivered.
//!
//! At a small budget what a DQN run ends with depends on its seed more than on any
//! option tried (docs/learning: on 8m at 60k env steps one seed's greedy policy scores
//! 0.38 and the next 0.65). Several seeds trained at once, each in a run directory and a
//! process of its own (one per core costs the wall time of one run), and the one whose
//! best validation is highest delivered: model selection across restarts, as a run's
//! validation already selects across its own steps. The choice looks at validation
//! episodes only, so the delivered model is scored on episodes it was not chosen on.

use std::ffi::OsString;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use super::evaluation::{Validation, first_best};
use super::run::{
    CONFIG_FILE, LEARNERS_FILE, LOCK_FILE, METRICS_FILE, PARTIAL_SUFFIX, VALIDATION_FILE,
    write_atomic,
};
use crate::files::{read_json, read_toml_if_present};
use crate::process::{LogFile, Supervisor};
use crate::progress::Progress;

/// What a learners run records in its directory ([`LEARNERS_FILE`]): written when it
/// starts (the seeds) and again when it has delivered (the choice).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnersRecord {
    /// Learner i's seed; its run directory is [`learner_dir`]`(dir, i)`.
    pub seeds: Vec<u64>,
    /// Each learner's best validation score, once delivered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub best_validation: Vec<f64>,
    /// The delivered learner, whose run files the directory holds copies of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen: Option<usize>,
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

/// Starts a learners run in `dir`, a directory [`super::run::new_run_dir`] gave.
pub fn start_learners(dir: &Path, seeds: &[u64]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let record = LearnersRecord {
        seeds: seeds.to_vec(),
        best_validation: Vec::new(),
        chosen: None,
    };
    write_learners(dir, &record)
}

/// The learner to deliver: the one whose best validation is highest, the first on ties
/// (the rule a run's validation uses across its own steps).
pub fn best_learner(scores: &[f64]) -> Option<usize> {
    first_best(scores.iter().copied())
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

/// Chooses the learner of the run in `dir` whose best validation is highest and copies
/// its run files (model, target, configuration, checkpoint info, metrics, validations,
/// evaluation) into `dir`, which is then a run directory that `eval`, `watch` and
/// `experiment` read as any other. `config.toml` is copied last and the record after
/// it, so an interrupted delivery leaves no half a run, and delivering again (as
/// `train --resume` does) gives the same files.
pub fn deliver_best_learner(dir: &Path) -> anyhow::Result<LearnersRecord> {
    let mut record =
        read_learners(dir)?.with_context(|| format!("{} holds no learners run", dir.display()))?;
    let scores = (0..record.seeds.len())
        .map(|i| best_validation(&learner_dir(dir, i)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let chosen = best_learner(&scores).context("a learners run has at least one learner")?;
    let from = learner_dir(dir, chosen);
    let mut files = Vec::new();
    for entry in
        std::fs::read_dir(&from).with_context(|| format!("cannot read {}", from.display()))?
    {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let skipped = name == LOCK_FILE || name == CONFIG_FILE || name.ends_with(PARTIAL_SUFFIX);
        if entry.file_type()?.is_file() && !skipped {
            files.push(name);
        }
    }
    files.sort();
    files.push(CONFIG_FILE.to_string());
    for name in &files {
        let bytes = std::fs::read(from.join(name))
            .with_context(|| format!("cannot read {}", from.join(name).display()))?;
        write_atomic(&dir.join(name), &bytes)?;
    }
    record.best_validation = scores;
    record.chosen = Some(chosen);
    write_learners(dir, &record)?;
    Ok(record)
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
    fn the_best_learner_is_the_first_of_the_highest() {
        assert_eq!(best_learner(&[]), None);
        assert_eq!(best_learner(&[0.4]), Some(0));
        assert_eq!(best_learner(&[0.4, 0.6, 0.5]), Some(1));
        assert_eq!(best_learner(&[0.6, 0.6]), Some(0));
        assert_eq!(best_learner(&[0.2, 0.7, 0.7]), Some(1));
    }
}
