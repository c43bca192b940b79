use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use skirmish::agent::{DeviceChoice, TrainConfig, device};
use skirmish::experiment::{self, JobCommand, JobContext, Overrides};

use super::{Context, at_least_one, positive, progress_bar, threads};

#[derive(Args)]
pub struct ExperimentArgs {
    /// The experiment file (TOML; see experiments/).
    file: PathBuf,
    /// Experiment folder (default: runs/<experiment name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Jobs run at once on this machine, each in a process of its own.
    #[arg(long, default_value_t = 1, value_parser = at_least_one())]
    jobs: usize,
    /// Replace every run's preset (e.g. cpu or tiny for a smoke version).
    #[arg(long)]
    preset: Option<String>,
    /// Multiply every run's and curriculum stage's steps.
    #[arg(long, value_parser = positive)]
    steps_scale: Option<f64>,
    /// Replace the episodes of every evaluation and curriculum selection.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: Option<u32>,
    /// Device for training and evaluating models.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Write the jobs as command lines (plus SLURM and GNU parallel scripts) into DIR
    /// instead of running them.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["collect", "job"])]
    emit_jobs: Option<PathBuf>,
    /// Only build the report from the run directories already there.
    #[arg(long, conflicts_with = "job")]
    collect: bool,
    /// Run this one job (an id from the emitted job lines) in this process.
    #[arg(long)]
    job: Option<String>,
    /// Worker threads per job (default: all cores).
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
}

pub fn run(args: ExperimentArgs, context: &Context) -> anyhow::Result<()> {
    if let Some(preset) = &args.preset {
        TrainConfig::preset(preset)?;
    }
    let overrides = Overrides {
        preset: args.preset.clone(),
        steps_scale: args.steps_scale,
        episodes: args.episodes,
    };
    let plan = experiment::plan(&args.file, args.out.as_deref(), overrides)?;
    let command = JobCommand {
        unit_types: context
            .unit_types_file
            .clone()
            .map(std::path::absolute)
            .transpose()?,
        device: args.device,
    };
    if let Some(id) = &args.job {
        let (device, line) = device::select(args.device)?;
        eprintln!("{id}: {line}");
        let job_context = JobContext {
            unit_types: &context.unit_types,
            device,
            threads: threads(args.threads),
        };
        return experiment::run_one_job(&plan, id, &job_context, &context.unit_types);
    }
    if let Some(dir) = &args.emit_jobs {
        let files = experiment::emit_jobs(&plan, &command, dir)?;
        println!(
            "{} jobs in {} waves; written: {}",
            plan.jobs.len(),
            plan.jobs.iter().map(|j| j.wave + 1).max().unwrap_or(0),
            files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "run them in order (e.g. `bash {0}/jobs.txt`, `bash {0}/parallel.sh`, `bash {0}/slurm.sh`), then:\n  \
             skirmish experiment {1} --out {2} --collect",
            dir.display(),
            args.file.display(),
            plan.out.display()
        );
        return Ok(());
    }
    // The report says how to run this again.
    let again = command.line(&plan, None);
    let start = std::time::Instant::now();
    let mut failure = None;
    if !args.collect {
        let progress = progress_bar(plan.jobs.len() as u64, "jobs");
        let program = std::env::current_exe().context("the path of this program")?;
        let summary = experiment::run_plan(
            &plan,
            &command,
            &program,
            args.jobs,
            &context.unit_types,
            &progress,
        )?;
        progress.finish_and_clear();
        eprintln!(
            "{}: {} jobs ran, {} were already done, {} failed, {} blocked ({:.0} s)",
            plan.experiment.name.get_ref(),
            summary.ran,
            summary.skipped,
            summary.failed.len(),
            summary.blocked,
            start.elapsed().as_secs_f64()
        );
        if !summary.failed.is_empty() {
            failure = Some(anyhow::anyhow!(
                "failed jobs (see their logs): {}",
                summary
                    .failed
                    .iter()
                    .map(|(id, log)| format!("{id} ({})", log.display()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let (report, missing) = experiment::write_report(&plan, &again)?;
    println!("report: {} ({missing} jobs not done)", report.display());
    failure.map_or(Ok(()), Err)
}
