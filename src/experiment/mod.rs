//! Experiments (docs/experiments.md): one declarative file of runs, curricula and evaluations, run
//! here (each job in a process of its own) or emitted as job lines for a cluster, and
//! summed up in `report.md` with score matrices and training curves.
//!
//! - [`file`](mod@file): the experiment file and its checks.
//! - [`plan`](mod@plan): the file expanded into jobs with folders and dependencies.
//! - [`jobs`]: running one job, and whether it has already run (resumability).
//! - [`runner`]: running a plan locally, or writing it out for SLURM / GNU parallel.
//! - [`report`] and [`plots`]: the report, its tables and its PNG curves.

pub mod file;
pub mod jobs;
pub mod plan;
pub mod plots;
pub mod report;
pub mod runner;

use std::path::{Path, PathBuf};

pub use file::{ExperimentFile, StageSelection};
pub use jobs::JobContext;
pub use plan::{Job, JobKind, Overrides, Plan};
pub use report::{REPORT_FILE, write_report};
pub use runner::{JobCommand, RunSummary, emit_jobs, run_plan};

use crate::scenario::UnitTypes;

/// Loads an experiment file and plans it into `out` (default `runs/NAME`). Paths become
/// absolute, so that job lines run from any folder.
pub fn plan(file: &Path, out: Option<&Path>, overrides: Overrides) -> anyhow::Result<Plan> {
    let experiment = ExperimentFile::load(file)?;
    let out = match out {
        Some(out) => out.to_path_buf(),
        None => PathBuf::from("runs").join(experiment.name.get_ref()),
    };
    Ok(Plan::new(
        experiment,
        std::path::absolute(file)?,
        std::path::absolute(out)?,
        overrides,
    ))
}

/// Runs the job `id` of `plan` in this process; what it waits for must be done.
pub fn run_one_job(
    plan: &Plan,
    id: &str,
    context: &JobContext,
    unit_types: &UnitTypes,
) -> anyhow::Result<()> {
    let index = plan.jobs.iter().position(|j| j.id == id).ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no job {id:?} (list them with --emit-jobs)",
            plan.file.display()
        )
    })?;
    for &before in &plan.jobs[index].after {
        anyhow::ensure!(
            plan.is_done(before, unit_types)?,
            "job {id} waits for {}, which is not done",
            plan.jobs[before].id
        );
    }
    if plan.is_done(index, unit_types)? {
        eprintln!("{id}: already done");
        return Ok(());
    }
    plan.run_job(index, context)
}
