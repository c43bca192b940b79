//! What a checkpoint keeps beside the model so that `train --resume` continues the run
//! exactly where it stopped: both networks, the optimizer, the replay memory with its
//! priorities, the counters, every random stream and each environment's episode in
//! flight (its start and its actions so far: the simulation plays it again bit-exactly).
//!
//! A checkpoint's state is a folder `resume-<env step>` in the run directory, written
//! whole or not at all (a temporary folder, each file synced, then renamed).
//! `checkpoint.toml`, written after it, names the folder to resume from; older folders
//! and leftovers of an interrupted write are removed once it does.

use std::path::{Path, PathBuf};

use anyhow::Context;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::action::ComponentAction;
use super::evaluation::Validation;
use super::metrics::EpisodeTally;
use super::run::{PARTIAL_SUFFIX, read, sync_folder, write_synced};

/// Bumped whenever what a resume folder holds changes meaning (2: scenario hashes of
/// defined bytes, not of `Debug` text).
pub const FORMAT: u32 = 2;
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub const STATE_FILE: &str = "trainer.json";
pub const ONLINE_FILE: &str = "online.bpk";
pub const TARGET_FILE: &str = "target.bpk";
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
pub const MEMORY_FILE: &str = "memory.bin";
/// The best validation's networks, in a validated run once it has validated.
pub const BEST_ONLINE_FILE: &str = "best-online.bpk";
pub const BEST_TARGET_FILE: &str = "best-target.bpk";
/// The online network's moving average, in a run with `learning.ema_decay > 0`.
pub const AVERAGED_FILE: &str = "averaged.bpk";
const FOLDER_PREFIX: &str = "resume-";

/// The trainer's counters and random streams at a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    pub format: u32,
    /// The skirmish version that wrote it.
    pub version: String,
    /// Each training scenario's hash as resolved (unit statistics included): a scenario
    /// file edited since the run started is refused.
    pub scenario_hashes: Vec<String>,
    pub env_steps: u64,
    pub episodes: u64,
    pub updates: u64,
    pub envs_made: u64,
    pub rng: Pcg64Mcg,
    pub recent_scores: Vec<f32>,
    /// Every validation so far (none in a run without validation).
    #[serde(default)]
    pub validations: Vec<Validation>,
    pub lanes: Vec<LaneState>,
}

/// One environment's episode in flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneState {
    pub scenario: usize,
    pub units: u32,
    /// The simulation's random stream when the episode started.
    pub episode_rng: Pcg64Mcg,
    pub actions: Vec<ComponentAction>,
    pub tally: EpisodeTally,
    /// FNV-1a of the current state's cells and codes: the replay must arrive there.
    pub state_hash: u64,
}

/// The serialised parts of a checkpoint's state.
pub struct ResumeFiles {
    pub state: TrainerState,
    pub online: Vec<u8>,
    pub target: Vec<u8>,
    pub optimizer: Vec<u8>,
    pub memory: Vec<u8>,
    pub averaged: Option<Vec<u8>>,
    pub best: Option<BestFiles>,
}

/// The best validation's networks, serialised.
pub struct BestFiles {
    pub online: Vec<u8>,
    pub target: Vec<u8>,
}

/// Writes the folder for `files` in `run_dir`; returns its name.
pub fn write(run_dir: &Path, files: &ResumeFiles) -> anyhow::Result<String> {
    let name = format!("{FOLDER_PREFIX}{}", files.state.env_steps);
    let partial = run_dir.join(format!(".{name}{PARTIAL_SUFFIX}"));
    let folder = run_dir.join(&name);
    let _ = std::fs::remove_dir_all(&partial);
    std::fs::create_dir(&partial)
        .with_context(|| format!("cannot create {}", partial.display()))?;
    let state = serde_json::to_vec(&files.state)?;
    for (file, bytes) in [
        (STATE_FILE, &state),
        (ONLINE_FILE, &files.online),
        (TARGET_FILE, &files.target),
        (OPTIMIZER_FILE, &files.optimizer),
        (MEMORY_FILE, &files.memory),
    ] {
        write_synced(&partial.join(file), bytes)?;
    }
    if let Some(averaged) = &files.averaged {
        write_synced(&partial.join(AVERAGED_FILE), averaged)?;
    }
    if let Some(best) = &files.best {
        write_synced(&partial.join(BEST_ONLINE_FILE), &best.online)?;
        write_synced(&partial.join(BEST_TARGET_FILE), &best.target)?;
    }
    sync_folder(&partial);
    // A folder of this name is left from a write whose checkpoint record never followed
    // (the run was then resumed from the checkpoint before): nothing refers to it.
    if folder.exists() {
        std::fs::remove_dir_all(&folder)
            .with_context(|| format!("cannot replace {}", folder.display()))?;
    }
    std::fs::rename(&partial, &folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    sync_folder(run_dir);
    Ok(name)
}

/// The trainer state in folder `name`, refused (naming both) when another format or
/// version of skirmish wrote it.
pub fn read_state(run_dir: &Path, name: &str) -> anyhow::Result<(PathBuf, TrainerState)> {
    let folder = run_dir.join(name);
    let path = folder.join(STATE_FILE);
    let state: TrainerState = serde_json::from_slice(&read(&path)?).with_context(|| {
        format!(
            "{}: not a trainer state this version reads (format {FORMAT})",
            path.display()
        )
    })?;
    anyhow::ensure!(
        state.format == FORMAT && state.version == VERSION,
        "{}: written by skirmish {} (resume format {}), this is skirmish {VERSION} (format \
         {FORMAT}); finish the run with that version",
        run_dir.display(),
        state.version,
        state.format
    );
    Ok((folder, state))
}

/// Removes every resume folder but `keep`, and whatever an interrupted write left.
pub fn prune(run_dir: &Path, keep: Option<&str>) -> anyhow::Result<()> {
    let entries =
        std::fs::read_dir(run_dir).with_context(|| format!("cannot list {}", run_dir.display()))?;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let stale_state = name.starts_with(FOLDER_PREFIX) && Some(name.as_str()) != keep;
        let leftover = name.starts_with('.') && name.ends_with(PARTIAL_SUFFIX);
        if !(stale_state || leftover) {
            continue;
        }
        let path = entry.path();
        let removed = if entry.file_type()?.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.with_context(|| format!("cannot remove {}", path.display()))?;
    }
    Ok(())
}

/// `metrics.csv` as it stood at a checkpoint that had recorded `rows` episodes (rows
/// written after it are cut off), opened to append.
pub fn reopen_metrics(path: &Path, rows: u64) -> anyhow::Result<csv::Writer<std::fs::File>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    reader.byte_headers()?;
    let mut end = reader.position().byte();
    let mut record = csv::ByteRecord::new();
    let mut kept = 0;
    while kept < rows
        && reader
            .read_byte_record(&mut record)
            .with_context(|| format!("{}: malformed", path.display()))?
    {
        kept += 1;
        end = reader.position().byte();
    }
    anyhow::ensure!(
        kept == rows,
        "{} holds {kept} episodes, its checkpoint records {rows}",
        path.display()
    );
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    file.set_len(end)?;
    file.sync_all()?;
    let file = std::fs::OpenOptions::new().append(true).open(path)?;
    Ok(csv::WriterBuilder::new()
        .has_headers(end == 0)
        .from_writer(file))
}

/// Where two values differ, as `path: recorded -> here` lines (their JSON form compared
/// field by field): what a refusal to resume under another configuration names.
pub fn differences(recorded: &impl Serialize, here: &impl Serialize) -> Vec<String> {
    fn walk(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        use serde_json::Value::Object;
        match (a, b) {
            (Object(a), Object(b)) => {
                let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
                let null = serde_json::Value::Null;
                for key in keys {
                    let child = if path.is_empty() {
                        key.clone()
                    } else {
                        format!("{path}.{key}")
                    };
                    walk(
                        &child,
                        a.get(key).unwrap_or(&null),
                        b.get(key).unwrap_or(&null),
                        out,
                    );
                }
            }
            _ if a != b => out.push(format!("{path}: {a} in the run directory, {b} here")),
            _ => {}
        }
    }
    let mut out = Vec::new();
    match (serde_json::to_value(recorded), serde_json::to_value(here)) {
        (Ok(a), Ok(b)) => walk("", &a, &b, &mut out),
        _ => out.push("(not comparable)".into()),
    }
    out
}

/// FNV-1a of a state's occupied cells and their codes.
pub fn state_hash(state: &crate::env::SparseState) -> u64 {
    let cells: Vec<u8> = state.cells.iter().flat_map(|c| c.to_le_bytes()).collect();
    crate::stable_hash::fnv1a(&[cells.as_slice(), &state.codes].concat())
}
