use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, Parser as _};
use skirmish::agent::learners::{
    LearnersRecord, SELECTION_EPISODES, Scoring, deliver_best_learner, learner_dir, learner_seeds,
    read_learners, run_learners, start_learners,
};
use skirmish::agent::run::{
    EVAL_FILE, Networks, RunConfig, lock_run_dir, new_run_dir, read_run_config,
};
use skirmish::agent::{DeviceChoice, Resumed, TrainConfig, TrainOptions, Trainer, device};
use skirmish::eval::{EvalRow, markdown};
use skirmish::files::read_json;
use skirmish::scenario::Scenario;

use super::{Context, at_least_one, progress_bar, threads};

/// What `cargo run --release` trains: about 8 minutes on the 2-core machine.
const DEFAULT_STEPS: u64 = 100_000;

/// `cargo run --release` trains this many learners side by side: one per core of the
/// 2-core machine it is sized for, in the wall time of one.
const DEFAULT_RUN_LEARNERS: usize = 2;

#[derive(Args)]
pub struct TrainArgs {
    /// Scenario file(s) or shipped name(s); with several, one is drawn per episode.
    #[arg(long, value_delimiter = ',', default_value = "8m")]
    scenario: Vec<String>,
    /// Env steps (agent steps summed over all environments).
    #[arg(long, default_value_t = DEFAULT_STEPS, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Network and hyperparameter preset: reference (GPU), cpu (12x12), cpu84 (84x84), tiny.
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// TOML file of values laid over the preset (any key of a run's config.toml `train`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory (default: runs/<scenarios>-<preset>-seed<seed>, numbered if taken).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Start from this run's weights, with a fresh replay memory and epsilon schedule.
    #[arg(long)]
    init_from: Option<PathBuf>,
    /// Continue the interrupted run in this directory where its last checkpoint left it,
    /// with its recorded configuration (a finished run says so and does nothing).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["scenario", "steps", "seed", "preset", "config", "out", "init_from", "envs", "learners"])]
    resume: Option<PathBuf>,
    /// Environments stepped together (default: the preset's).
    #[arg(long, value_parser = at_least_one())]
    envs: Option<usize>,
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Worker threads for the environments (default: all cores; with several learners,
    /// shared out among them).
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
    /// Independent learners, trained side by side with seeds seed*N .. seed*N+N-1, each
    /// in a process and run directory of its own (RUN_DIR/learner-<i>); then each
    /// learner's best-validated and last networks are scored on fresh greedy episodes and
    /// the best is delivered into RUN_DIR. Needs validation on.
    #[arg(long, default_value_t = 1, value_parser = at_least_one())]
    learners: usize,
    /// With --learners: the greedy episodes each learner's networks are scored on.
    #[arg(long, default_value_t = SELECTION_EPISODES, value_parser = clap::value_parser!(u32).range(1..), conflicts_with = "resume")]
    selection_episodes: u32,
}

impl TrainArgs {
    /// `train` with every default, its learners one per core.
    pub fn default_run() -> Self {
        let Some(super::Command::Train(mut args)) =
            super::Cli::parse_from(["skirmish", "train"]).command
        else {
            unreachable!("`skirmish train` parses as the train command")
        };
        args.learners = DEFAULT_RUN_LEARNERS;
        args
    }
}

pub fn run(args: TrainArgs, context: &Context) -> anyhow::Result<()> {
    match &args.resume {
        Some(dir) => match read_learners(dir)? {
            Some(record) => resume_learners(dir, &record, &args, context),
            None => resume(dir, &args, context),
        },
        None if args.learners > 1 => train_learners(&args, context),
        None => train(&args, context),
    }
}

/// The run the command line asks for, with its scenarios loaded.
fn requested_run(
    args: &TrainArgs,
    context: &Context,
) -> anyhow::Result<(RunConfig, Vec<Scenario>)> {
    let mut config = TrainConfig::resolve(&args.preset, args.config.as_deref())?;
    if let Some(envs) = args.envs {
        config.envs = envs;
    }
    let scenarios = context.scenarios(&args.scenario)?;
    let first = scenarios.first().context("no scenario to train on")?;
    let run = RunConfig::new(
        args.scenario.clone(),
        first.features.clone(),
        args.steps,
        args.seed,
        args.preset.clone(),
        args.init_from.clone(),
        config,
    );
    Ok((run, scenarios))
}

fn train(args: &TrainArgs, context: &Context) -> anyhow::Result<()> {
    let (run, scenarios) = requested_run(args, context)?;
    let out = new_run_dir(args.out.as_deref(), &run.scenarios, &run.preset, run.seed)?;
    let options = options(&run, scenarios, &out, args)?;
    eprintln!(
        "training component-action DQN on {} for {} env steps (preset {}, seed {}) -> {}",
        run.scenarios.join(", "),
        run.steps,
        run.preset,
        run.seed,
        out.display()
    );
    let start = Instant::now();
    let (trainer, rows) = Trainer::new(options)?.run(&progress_bar(run.steps, "env steps"))?;
    report(&trainer, &rows, &out, &run.scenarios, start);
    Ok(())
}

/// `train --resume DIR`: the run's recorded configuration, continued from its checkpoint.
fn resume(dir: &Path, args: &TrainArgs, context: &Context) -> anyhow::Result<()> {
    let run = read_run_config(dir)?;
    let options = options(&run, context.scenarios(&run.scenarios)?, dir, args)?;
    let start = Instant::now();
    match skirmish::agent::resume(options, &progress_bar(run.steps, "env steps"))? {
        Resumed::AlreadyFinished(info) => eprintln!(
            "{}: finished at {} env steps ({} episodes) and evaluated; nothing to do",
            dir.display(),
            info.env_steps,
            info.episodes
        ),
        Resumed::Completed(Some(trainer), rows) => {
            report(&trainer, &rows, dir, &run.scenarios, start)
        }
        Resumed::Completed(None, rows) => {
            eprintln!("{}: finished before; its evaluation ran now", dir.display());
            print!("{}", markdown(&rows));
        }
    }
    Ok(())
}

/// `train --learners N`: N runs of their own seeds, each this program in a process of its
/// own (one training per process keeps each run the same as when trained alone), then
/// the best of their networks on the selection episodes delivered.
fn train_learners(args: &TrainArgs, context: &Context) -> anyhow::Result<()> {
    let (run, _) = requested_run(args, context)?;
    anyhow::ensure!(
        run.train.validation.every > 0,
        "--learners {}: learners are chosen by their validations, and this configuration \
         has validation off (set `[validation] every` above 0 with --config)",
        args.learners
    );
    // What the learners would fail on, before anything is written.
    if let Some(from) = &run.init_from {
        read_run_config(from)?;
    }
    let seeds = learner_seeds(run.seed, args.learners)?;
    let out = new_run_dir(args.out.as_deref(), &run.scenarios, &run.preset, run.seed)?;
    start_learners(&out, &seeds, args.selection_episodes)?;
    let _lock = lock_run_dir(&out)?;
    let threads = learner_threads(args, seeds.len());
    let commands: Vec<Vec<OsString>> = seeds
        .iter()
        .enumerate()
        .map(|(i, seed)| {
            let mut command = learner_command(context, args.device, threads);
            command.extend(["--scenario".into(), run.scenarios.join(",").into()]);
            command.extend(["--steps".into(), run.steps.to_string().into()]);
            command.extend(["--seed".into(), seed.to_string().into()]);
            command.extend(["--preset".into(), run.preset.clone().into()]);
            let paths = [("--config", &args.config), ("--init-from", &args.init_from)];
            for (flag, path) in paths {
                if let Some(path) = path {
                    command.extend([flag.into(), path.clone().into_os_string()]);
                }
            }
            if let Some(envs) = args.envs {
                command.extend(["--envs".into(), envs.to_string().into()]);
            }
            command.extend(["--out".into(), learner_dir(&out, i).into_os_string()]);
            command
        })
        .collect();
    eprintln!(
        "training {} learners side by side on {} for {} env steps each (preset {}, seeds {:?}) -> {}",
        seeds.len(),
        run.scenarios.join(", "),
        run.steps,
        run.preset,
        seeds,
        out.display()
    );
    let start = Instant::now();
    run_learners(
        &out,
        &commands,
        &progress_bar(run.steps * seeds.len() as u64, "env steps"),
    )?;
    report_learners(&out, &run.scenarios, args, context, start)
}

/// `train --resume DIR` of a learners run: each learner resumed (a finished one does
/// nothing), then the delivery made again.
fn resume_learners(
    dir: &Path,
    record: &LearnersRecord,
    args: &TrainArgs,
    context: &Context,
) -> anyhow::Result<()> {
    let _lock = lock_run_dir(dir)?;
    let threads = learner_threads(args, record.seeds.len());
    let mut steps = 0;
    let mut scenarios = Vec::new();
    let mut commands = Vec::new();
    for i in 0..record.seeds.len() {
        let learner = learner_dir(dir, i);
        let recorded = read_run_config(&learner).with_context(|| {
            format!(
                "learner {i} of {} never started, so there is nothing to resume; remove \
                 the directory and train the run again",
                dir.display()
            )
        })?;
        steps += recorded.steps;
        scenarios = recorded.scenarios;
        let mut command = learner_command(context, args.device, threads);
        command.extend(["--resume".into(), learner.into_os_string()]);
        commands.push(command);
    }
    let start = Instant::now();
    run_learners(dir, &commands, &progress_bar(steps, "env steps"))?;
    report_learners(dir, &scenarios, args, context, start)
}

/// Each learner's share of `--threads` (the environments' worker threads; burn's CPU
/// backend spreads each learner's tensor work over rayon's pool, as in any one run).
fn learner_threads(args: &TrainArgs, learners: usize) -> usize {
    (threads(args.threads) / learners).max(1)
}

/// The arguments of a learner's `train`, up to its run's own.
fn learner_command(context: &Context, device: DeviceChoice, threads: usize) -> Vec<OsString> {
    let mut command: Vec<OsString> = Vec::new();
    if let Some(file) = &context.unit_types_file {
        command.extend(["--unit-types".into(), file.clone().into_os_string()]);
    }
    command.extend(["train".into(), "--device".into(), device.name().into()]);
    command.extend(["--threads".into(), threads.to_string().into()]);
    command
}

/// The delivery: every learner's candidates scored, the best delivered, and its
/// evaluation.
fn report_learners(
    dir: &Path,
    scenarios: &[String],
    args: &TrainArgs,
    context: &Context,
    start: Instant,
) -> anyhow::Result<()> {
    let trained = start.elapsed().as_secs_f64();
    let (device, _) = device::select(args.device)?;
    let loaded = context.scenarios(scenarios)?;
    let scoring = Scoring {
        scenarios: &loaded,
        threads: threads(args.threads),
        device: &device,
    };
    let record = deliver_best_learner(dir, &scoring)?;
    let chosen = record.chosen.expect("delivered");
    let networks = match record.chosen_networks {
        Some(Networks::Last) => "last",
        _ => "best-validated",
    };
    eprintln!(
        "{} learners in {trained:.0} s; scores on {} selection episodes (best-validated / \
         last networks): {}; delivered learner {chosen}'s {networks} networks (seed {}); \
         the selection took {:.0} s",
        record.seeds.len(),
        record.selection_episodes,
        record
            .candidates
            .iter()
            .zip(&record.seeds)
            .map(|(s, seed)| format!("{:.3} / {:.3} (seed {seed})", s.validated, s.last))
            .collect::<Vec<_>>()
            .join(", "),
        record.seeds[chosen],
        start.elapsed().as_secs_f64() - trained,
    );
    let rows: Vec<EvalRow> = read_json(&dir.join(EVAL_FILE))?;
    print!("{}", markdown(&rows));
    println!(
        "run directory: {} (the delivered learner's files; every learner's in learner-<i>/)\n\
         evaluate again with: skirmish eval --model {} --scenario {}",
        dir.display(),
        dir.display(),
        scenarios.join(",")
    );
    Ok(())
}

/// The options `run` trains with on `scenarios` (its own, loaded), on the device
/// `--device` picks.
fn options(
    run: &RunConfig,
    scenarios: Vec<Scenario>,
    out: &Path,
    args: &TrainArgs,
) -> anyhow::Result<TrainOptions> {
    let (device, line) = device::select(args.device)?;
    eprintln!("{line}");
    let out = Some(out.to_path_buf());
    Ok(TrainOptions::new(
        run,
        scenarios,
        out,
        threads(args.threads),
        device.autodiff(),
    ))
}

fn report(trainer: &Trainer, rows: &[EvalRow], out: &Path, scenarios: &[String], start: Instant) {
    eprintln!(
        "{} env steps, {} episodes, {} learner updates in {:.0} s; replay memory {} bytes/transition",
        trainer.env_steps(),
        trainer.episodes(),
        trainer.updates(),
        start.elapsed().as_secs_f64(),
        trainer.memory().bytes() / trainer.memory().len().max(1)
    );
    print!("{}", markdown(rows));
    println!(
        "run directory: {} (config.toml, metrics.csv, model.bpk, eval.json)\n\
         evaluate again with: skirmish eval --model {} --scenario {}",
        out.display(),
        out.display(),
        scenarios.join(",")
    );
}
