use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use skirmish::agent::run::{new_run_dir, read_run_config};
use skirmish::agent::{DeviceChoice, Resumed, TrainConfig, TrainOptions, Trainer, device};
use skirmish::eval::{EvalRow, markdown};

use super::{Context, at_least_one, progress_bar, threads};

/// What `cargo run --release` trains: about 10 minutes on a 2-core laptop CPU.
const DEFAULT_STEPS: u64 = 60_000;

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
    /// Network and hyperparameter preset: reference (GPU), cpu, tiny.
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
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["scenario", "steps", "seed", "preset", "config", "out", "init_from", "envs"])]
    resume: Option<PathBuf>,
    /// Environments stepped together (default: the preset's).
    #[arg(long, value_parser = at_least_one())]
    envs: Option<usize>,
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Worker threads for the environments (default: all cores).
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
}

pub fn run(args: TrainArgs, context: &Context) -> anyhow::Result<()> {
    match &args.resume {
        Some(dir) => resume(dir, &args, context),
        None => train(&args, context),
    }
}

fn train(args: &TrainArgs, context: &Context) -> anyhow::Result<()> {
    let mut config = TrainConfig::resolve(&args.preset, args.config.as_deref())?;
    if let Some(envs) = args.envs {
        config.envs = envs;
    }
    let run = Recipe {
        scenarios: args.scenario.clone(),
        steps: args.steps,
        seed: args.seed,
        preset: args.preset.clone(),
        init_from: args.init_from.clone(),
        config,
    };
    let out = new_run_dir(args.out.as_deref(), &run.scenarios, &run.preset, run.seed)?;
    let options = options(&run, &out, args, context)?;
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
    let recorded = read_run_config(dir)?;
    let run = Recipe {
        scenarios: recorded.scenarios,
        steps: recorded.steps,
        seed: recorded.seed,
        preset: recorded.preset,
        init_from: recorded.init_from,
        config: recorded.train,
    };
    let options = options(&run, dir, args, context)?;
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

/// What a run trains: the command line's choice, or what a run directory recorded.
struct Recipe {
    scenarios: Vec<String>,
    steps: u64,
    seed: u64,
    preset: String,
    init_from: Option<PathBuf>,
    config: TrainConfig,
}

/// The options a run trains with, on the device `--device` picks.
fn options(
    run: &Recipe,
    out: &Path,
    args: &TrainArgs,
    context: &Context,
) -> anyhow::Result<TrainOptions> {
    let scenarios = context.scenarios(&run.scenarios)?;
    let (device, line) = device::select(args.device)?;
    eprintln!("{line}");
    Ok(TrainOptions {
        scenarios,
        scenario_names: run.scenarios.clone(),
        steps: run.steps,
        seed: run.seed,
        preset: run.preset.clone(),
        config: run.config.clone(),
        init_from: run.init_from.clone(),
        out: Some(out.to_path_buf()),
        threads: threads(args.threads),
        device: device.autodiff(),
    })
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
        "run directory: {} (config.toml, metrics.csv, model.bpk, eval.json)
         evaluate again with: skirmish eval --model {} --scenario {}",
        out.display(),
        out.display(),
        scenarios.join(",")
    );
}
