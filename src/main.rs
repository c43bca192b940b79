use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};

use skirmish::agent::{DeviceChoice, Model, Resumed, TrainConfig, TrainOptions, Trainer, device};
use skirmish::players::Scripted;
use skirmish::recording::{Recording, ScenarioSource};
use skirmish::scenario::{
    Mechanic, SHIPPED_SCENARIOS, Scenario, UnitTypes, expand_all, resolve_scenario,
};
use skirmish::sim::{EpisodeStatus, Outcome, Simulation};

/// StarCraft II-style combat micro for deep RL, without StarCraft II.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// Unit types file (default: the shipped assets/units.toml).
    #[arg(long, global = true)]
    unit_types: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Play episodes with the player's units idle against the built-in opponent.
    Simulate(SimulateArgs),
    /// Train the component-action DQN (default with no command: the cpu preset on 8m).
    Train(TrainArgs),
    /// Score table of scripted players and trained models on scenarios.
    Eval(EvalArgs),
    /// Run an experiment file: its trainings, curricula and evaluations, then its report.
    Experiment(ExperimentArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Open a window and watch a scripted player or a trained model play, episode after episode.
    Watch(WatchArgs),
    /// Play a recorded episode file back in the window, bit-exactly.
    Replay(ReplayArgs),
}

#[derive(Args)]
struct WatchArgs {
    /// Scenario file (hot-reloaded when saved) or shipped name.
    #[arg(long, default_value = "8m")]
    scenario: String,
    /// Scripted player: na, r, ra, awn.
    #[arg(
        long,
        value_enum,
        required_unless_present = "model",
        conflicts_with = "model"
    )]
    player: Option<Scripted>,
    /// A trained model's run directory (greedy; inference on the CPU).
    #[arg(long)]
    model: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// 1, 2, 4, 8, 16 (times real time, 22.4 game loops/s) or max (as fast as possible).
    #[arg(long, default_value = "1")]
    speed: String,
    /// Write the episodes to this recording file (rewritten after every episode).
    #[arg(long)]
    record: Option<PathBuf>,
    #[arg(long)]
    paused: bool,
    /// Quit after this many seconds and print the frame and game-loop rates.
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Quit after this many episodes and print the frame and game-loop rates.
    #[arg(long)]
    episodes: Option<u32>,
    /// Instead of opening a window: render offscreen after --screenshot-after agent steps
    /// and write the picture (PNG) here.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    #[arg(long, default_value_t = 10)]
    screenshot_after: u32,
}

#[derive(Args)]
struct ReplayArgs {
    /// A recording written by `watch --record` or `eval --record-dir`.
    file: PathBuf,
    #[arg(long, default_value = "1")]
    speed: String,
    #[arg(long)]
    paused: bool,
    /// Quit after this many seconds.
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Check the file headlessly and print the result, without opening a window.
    #[arg(long)]
    check: bool,
}

#[derive(Args)]
struct ExperimentArgs {
    /// The experiment file (TOML; see experiments/).
    file: PathBuf,
    /// Experiment folder (default: runs/<experiment name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Jobs run at once on this machine, each in a process of its own.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Replace every run's preset (e.g. cpu or tiny for a smoke version).
    #[arg(long)]
    preset: Option<String>,
    /// Multiply every run's and curriculum stage's steps.
    #[arg(long)]
    steps_scale: Option<f64>,
    /// Replace the episodes of every evaluation and curriculum selection.
    #[arg(long)]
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
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct TrainArgs {
    /// Scenario file(s) or shipped name(s); with several, one is drawn per episode.
    #[arg(long, value_delimiter = ',', default_value = "8m")]
    scenario: Vec<String>,
    /// Env steps (agent steps summed over all environments).
    #[arg(long, default_value_t = DEFAULT_STEPS)]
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
    #[arg(long)]
    envs: Option<usize>,
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Worker threads for the environments (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// What `cargo run --release` trains: about 10 minutes on a 2-core laptop CPU.
const DEFAULT_STEPS: u64 = 60_000;

#[derive(Args)]
struct EvalArgs {
    /// Scripted player(s): na, r, ra, awn (repeat or separate with commas).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        required_unless_present = "model"
    )]
    player: Vec<Scripted>,
    /// Trained model(s): run directories written by `train`.
    #[arg(long, value_delimiter = ',')]
    model: Vec<PathBuf>,
    /// Exploration for models (0: greedy).
    #[arg(long, default_value_t = 0.0)]
    epsilon: f64,
    /// Device for models.
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceChoice,
    /// Scenario file(s) or shipped name(s); `all`: the 16 fixed-size shipped scenarios.
    #[arg(long, value_delimiter = ',', required = true)]
    scenario: Vec<String>,
    #[arg(long, default_value_t = 1000)]
    episodes: u32,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Switch SC2 mechanics off, for ablations (in every scenario evaluated); to record
    /// such episodes, put a `[mechanics]` table in a scenario file instead.
    #[arg(long, value_enum, value_delimiter = ',', conflicts_with = "record_dir")]
    without: Vec<Mechanic>,
    /// Also write the table as JSON (a list of rows).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write the table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// A reference table to print ours beside, e.g. docs/reference/sc2-scripted-calibration.csv
    /// (CSV: `scenario` and one column per player, scores in [0, 1]); `--json` rows gain
    /// `reference` and `diff`.
    #[arg(long, value_name = "FILE.csv")]
    compare: Option<PathBuf>,
    /// Record every episode: one file per scenario, player and lane in this folder
    /// (replay one with `skirmish replay FILE`).
    #[arg(long)]
    record_dir: Option<PathBuf>,
}

#[derive(Args)]
struct SimulateArgs {
    /// Scenario file, or the name of a shipped scenario (8m, 4-32m, 16s, ...).
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[arg(long, default_value_t = 100)]
    episodes: u32,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Headless simulation speed with idle player units, against bare rapier physics.
    Sim(BenchArgs),
    /// Environment speed: full observations, the RA player.
    Env(BenchArgs),
    /// Training speed: acting and learning together, for a preset.
    Train(BenchTrainArgs),
    /// Random and malformed actions on every scenario, invariants checked after each step.
    Fuzz(BenchFuzzArgs),
    /// Resident memory over a long run (simulation + environment, or training).
    Soak(BenchSoakArgs),
    /// What a resumable checkpoint costs: its size by part, write and read time.
    Checkpoint(BenchCheckpointArgs),
}

#[derive(Args)]
struct BenchCheckpointArgs {
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[arg(long, default_value = "cpu")]
    preset: String,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchSoakArgs {
    /// `env`: one environment played by RA; `train`: training at `--preset`.
    #[arg(long, default_value = "env", value_parser = ["env", "train"])]
    mode: String,
    #[arg(long, default_value = "8m")]
    scenario: String,
    /// Env steps (1,000,000 for env, 200,000 for train is the reliability check).
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Memory samples over the run.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    samples: u64,
    #[arg(long, default_value = "cpu")]
    preset: String,
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceChoice,
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchFuzzArgs {
    /// Scenario file(s) or shipped name(s); `shipped`: every shipped scenario.
    #[arg(long, value_delimiter = ',', default_value = "shipped")]
    scenario: Vec<String>,
    /// Actions in total, split evenly over the scenarios.
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    actions: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores); one scenario per task.
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object per scenario instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchTrainArgs {
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// TOML file of values laid over the preset.
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchArgs {
    #[arg(long, default_value = "8m")]
    scenario: String,
    /// Seconds per measurement (the baseline runs as long again).
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Independent simulations, one per thread.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

impl BenchArgs {
    fn check(&self) -> anyhow::Result<()> {
        anyhow::ensure!(self.threads >= 1, "--threads must be at least 1");
        anyhow::ensure!(self.seconds > 0.0, "--seconds must be positive");
        Ok(())
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let unit_types = match &cli.unit_types {
        Some(path) => UnitTypes::load(path)?,
        None => UnitTypes::shipped(),
    };
    let load = |arg: &str| -> anyhow::Result<Scenario> { Ok(resolve_scenario(arg, &unit_types)?) };
    let scenarios = |args: &[String]| -> anyhow::Result<Vec<Scenario>> {
        expand_all(args).iter().map(|arg| load(arg)).collect()
    };
    // No command: `train` with all its defaults.
    let command = cli.command.unwrap_or_else(|| {
        Cli::parse_from(["skirmish", "train"])
            .command
            .expect("the train command")
    });
    match command {
        Command::Simulate(args) => simulate(load(&args.scenario)?, args.episodes, args.seed),
        Command::Train(args) => match &args.resume {
            Some(dir) => resume_training(dir, &args, scenarios),
            None => train(scenarios(&args.scenario)?, &args),
        },
        Command::Bench(BenchCommand::Train(args)) => {
            let scenario = load(&args.scenario)?;
            let config = TrainConfig::resolve(&args.preset, args.config.as_deref())?;
            let (device, line) = device::select(args.device)?;
            eprintln!("{line}");
            let report = skirmish::bench::bench_train(
                &scenario,
                &args.preset,
                config,
                device,
                &line,
                args.seconds,
                threads(args.threads)?,
            )?;
            if args.json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                println!(
                    "{} on {}: {:.0} env steps/s, {:.1} learner updates/s (batch {}), replay {} bytes/transition",
                    report.preset,
                    report.scenario,
                    report.env_steps_per_s,
                    report.updates_per_s,
                    report.batch_size,
                    report.bytes_per_transition
                );
            }
            Ok(())
        }
        Command::Eval(args) => {
            let sources = expand_all(&args.scenario)
                .iter()
                .map(|arg| ScenarioSource::load(arg, &unit_types))
                .map(|source| {
                    source.map(|mut source| {
                        source.scenario.mechanics = args
                            .without
                            .iter()
                            .fold(source.scenario.mechanics, |m, off| m.without(*off));
                        source
                    })
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            eval(&sources, &args)
        }
        Command::Experiment(args) => experiment(&args, cli.unit_types.clone(), &unit_types),
        Command::Replay(args) if args.check => {
            let recording = Recording::load(&args.file)?;
            let verified = recording.verify(&args.file, &unit_types)?;
            println!(
                "{}: {} episode(s) of {} (seed {}, {}) replay exactly as recorded",
                args.file.display(),
                verified.episodes.len(),
                recording.scenario_name,
                recording.seed,
                recording.player
            );
            Ok(())
        }
        Command::Watch(args) => watch(args, unit_types),
        Command::Replay(args) => replay(args, unit_types),
        Command::Bench(BenchCommand::Soak(args)) => {
            let scenario = load(&args.scenario)?;
            let report = if args.mode == "env" {
                skirmish::bench::soak_env(&scenario, args.steps, args.samples)?
            } else {
                let config = TrainConfig::resolve(&args.preset, None)?;
                let scenario = config.network.observe(&scenario);
                let (device, line) = device::select(args.device)?;
                eprintln!("{line}");
                skirmish::bench::soak_train(
                    &scenario,
                    &args.preset,
                    config,
                    device,
                    args.steps,
                    args.samples,
                    threads(args.threads)?,
                )?
            };
            if args.json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                for (steps, mib) in &report.samples {
                    println!("{steps:>10} env steps  {mib:>8.1} MiB resident");
                }
                let growth = match report.growth_after_warm_up_percent {
                    Some(percent) => format!("{percent:.1}% growth after the warm-up"),
                    None => "no sample after the warm-up".into(),
                };
                println!(
                    "{} {} on {}: {growth} ({} env steps), {:.0} s",
                    report.mode, args.steps, report.scenario, report.warm_up, report.seconds
                );
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Checkpoint(args)) => {
            let config = TrainConfig::preset(&args.preset)?;
            let report = skirmish::bench::bench_checkpoint(
                &load(&args.scenario)?,
                &args.preset,
                config,
                burn::tensor::Device::flex(),
            )?;
            if args.json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                let mb = |b: usize| b as f64 / 1e6;
                println!(
                    "{} on {}: resume folder {:.1} MB (replay memory {:.1} MB for {} transitions, \
                     networks {:.2} MB, optimizer {:.2} MB), written in {:.2} s, memory read back in {:.2} s",
                    report.preset,
                    report.scenario,
                    mb(report.memory_bytes + report.network_bytes + report.optimizer_bytes),
                    mb(report.memory_bytes),
                    report.transitions,
                    mb(report.network_bytes),
                    mb(report.optimizer_bytes),
                    report.write_s,
                    report.read_s
                );
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Fuzz(args)) => {
            let names: Vec<String> = if args.scenario == ["shipped"] {
                SHIPPED_SCENARIOS
                    .iter()
                    .map(|(n, _)| n.to_string())
                    .collect()
            } else {
                expand_all(&args.scenario)
            };
            let scenarios = names
                .iter()
                .map(|n| load(n))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let each = args.actions.div_ceil(scenarios.len() as u64);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads(args.threads)?)
                .build()?;
            let start = std::time::Instant::now();
            let reports: Vec<_> = pool.install(|| {
                use rayon::prelude::*;
                scenarios
                    .par_iter()
                    .map(|s| skirmish::fuzz::fuzz(s, each, args.seed))
                    .collect()
            });
            let seconds = start.elapsed().as_secs_f64();
            let mut total = 0;
            for report in reports {
                let report = report?;
                total += report.actions;
                if args.json {
                    println!("{}", serde_json::to_string(&report)?);
                } else {
                    println!(
                        "{}: {} actions ({} rejected), {} episodes: every invariant held",
                        report.scenario, report.actions, report.rejected, report.episodes
                    );
                }
            }
            eprintln!(
                "{total} actions in {seconds:.1} s ({:.0} actions/s), seed {}",
                total as f64 / seconds,
                args.seed
            );
            Ok(())
        }
        Command::Bench(BenchCommand::Env(args)) => {
            args.check()?;
            let report =
                skirmish::bench::bench_env(&load(&args.scenario)?, args.seconds, args.threads);
            if args.json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                println!(
                    "{}: {} thread(s), {}x{} observations, RA player: {:.0} agent steps/s",
                    report.scenario,
                    report.threads,
                    report.screen,
                    report.screen,
                    report.agent_steps_per_s
                );
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Sim(args)) => {
            args.check()?;
            let report =
                skirmish::bench::bench_sim(&load(&args.scenario)?, args.seconds, args.threads);
            if args.json {
                println!(
                    "{}",
                    serde_json::to_string(&report).context("serialising the report")?
                );
            } else {
                println!(
                    "{}: {} units, {} thread(s), step_mul {}\n  simulation:    {:>9.0} agent steps/s ({:.0} game loops/s)\n  bare physics:  {:>9.0} agent steps/s\n  cost ratio (simulation / bare physics): {:.2}",
                    report.scenario,
                    report.units,
                    report.threads,
                    report.step_mul,
                    report.agent_steps_per_s,
                    report.game_loops_per_s,
                    report.baseline_agent_steps_per_s,
                    report.cost_ratio
                );
            }
            Ok(())
        }
    }
}

fn threads(requested: Option<usize>) -> anyhow::Result<usize> {
    let threads =
        requested.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(threads >= 1, "--threads must be at least 1");
    Ok(threads)
}

fn train(scenarios: Vec<Scenario>, args: &TrainArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.steps >= 1, "--steps must be at least 1");
    let mut config = TrainConfig::resolve(&args.preset, args.config.as_deref())?;
    if let Some(envs) = args.envs {
        config.envs = envs;
    }
    let out = match &args.out {
        Some(out) => {
            anyhow::ensure!(
                !out.join(skirmish::agent::run::CONFIG_FILE).exists(),
                "{} already holds a run; choose another --out, or continue it with \
                 `skirmish train --resume {}`",
                out.display(),
                out.display()
            );
            out.clone()
        }
        None => {
            let base = format!(
                "runs/{}-{}-seed{}",
                args.scenario.join("+"),
                args.preset,
                args.seed
            );
            (1..)
                .map(|n| {
                    PathBuf::from(if n == 1 {
                        base.clone()
                    } else {
                        format!("{base}-{n}")
                    })
                })
                .find(|p| !p.exists())
                .expect("a free name")
        }
    };
    let (device, line) = device::select(args.device)?;
    eprintln!("{line}");
    eprintln!(
        "training {} on {} for {} env steps (preset {}, seed {}) -> {}",
        "component-action DQN",
        args.scenario.join(", "),
        args.steps,
        args.preset,
        args.seed,
        out.display()
    );
    let start = std::time::Instant::now();
    let trainer = Trainer::new(TrainOptions {
        scenario_names: args.scenario.clone(),
        scenarios,
        steps: args.steps,
        seed: args.seed,
        preset: args.preset.clone(),
        config,
        init_from: args.init_from.clone(),
        out: Some(out.clone()),
        threads: threads(args.threads)?,
        device: device.autodiff(),
    })?;
    let (trainer, rows) = trainer.run(&training_progress(args.steps))?;
    report_training(&trainer, &rows, &out, &args.scenario, start);
    Ok(())
}

fn training_progress(steps: u64) -> indicatif::ProgressBar {
    indicatif::ProgressBar::new(steps).with_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} env steps  {per_sec}  eta {eta}  {msg}",
        )
        .expect("a valid template"),
    )
}

fn report_training(
    trainer: &Trainer,
    rows: &[skirmish::eval::EvalRow],
    out: &std::path::Path,
    scenarios: &[String],
    start: std::time::Instant,
) {
    eprintln!(
        "{} env steps, {} episodes, {} learner updates in {:.0} s; replay memory {} bytes/transition",
        trainer.env_steps(),
        trainer.episodes(),
        trainer.updates(),
        start.elapsed().as_secs_f64(),
        trainer.memory().bytes() / trainer.memory().len().max(1)
    );
    print!("{}", skirmish::eval::markdown(rows));
    println!(
        "run directory: {} (config.toml, metrics.csv, model.bpk, eval.json)
         evaluate again with: skirmish eval --model {} --scenario {}",
        out.display(),
        out.display(),
        scenarios.join(",")
    );
}

/// `train --resume DIR`: the run's recorded configuration, continued from its checkpoint.
fn resume_training(
    dir: &std::path::Path,
    args: &TrainArgs,
    scenarios: impl Fn(&[String]) -> anyhow::Result<Vec<Scenario>>,
) -> anyhow::Result<()> {
    let run = skirmish::agent::run::read_run_config(dir)?;
    let (device, line) = device::select(args.device)?;
    eprintln!("{line}");
    let start = std::time::Instant::now();
    let progress = training_progress(run.steps);
    let options = TrainOptions {
        scenarios: scenarios(&run.scenarios)?,
        scenario_names: run.scenarios.clone(),
        steps: run.steps,
        seed: run.seed,
        preset: run.preset.clone(),
        config: run.train.clone(),
        init_from: run.init_from.clone(),
        out: Some(dir.to_path_buf()),
        threads: threads(args.threads)?,
        device: device.autodiff(),
    };
    match skirmish::agent::resume(options, &progress)? {
        Resumed::AlreadyFinished(info) => eprintln!(
            "{}: finished at {} env steps ({} episodes) and evaluated; nothing to do",
            dir.display(),
            info.env_steps,
            info.episodes
        ),
        Resumed::Completed(Some(trainer), rows) => {
            report_training(&trainer, &rows, dir, &run.scenarios, start)
        }
        Resumed::Completed(None, rows) => {
            eprintln!("{}: finished before; its evaluation ran now", dir.display());
            print!("{}", skirmish::eval::markdown(&rows));
        }
    }
    Ok(())
}

fn eval(sources: &[ScenarioSource], args: &EvalArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.episodes >= 1, "--episodes must be at least 1");
    // The reference table is checked before any episode is played.
    let reference = match &args.compare {
        Some(path) => {
            let table = skirmish::eval::ReferenceTable::load(path)?;
            let scenarios: Vec<String> = sources.iter().map(|s| s.scenario.name.clone()).collect();
            let players: Vec<String> = args
                .player
                .iter()
                .map(|p| p.name().to_string())
                .chain(args.model.iter().map(|dir| dir.display().to_string()))
                .collect();
            table.check_covers(&scenarios, &players)?;
            Some(table)
        }
        None => None,
    };
    if let Some(dir) = &args.record_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let threads = threads(args.threads)?;
    let models = if args.model.is_empty() {
        Vec::new()
    } else {
        let (device, line) = device::select(args.device)?;
        eprintln!("{line}");
        args.model
            .iter()
            .map(|dir| Model::load(dir, &device))
            .collect::<anyhow::Result<Vec<_>>>()?
    };
    let total =
        sources.len() as u64 * (args.player.len() + models.len()) as u64 * args.episodes as u64;
    let progress = indicatif::ProgressBar::new(total).with_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes  {per_sec}  eta {eta}  {msg}",
        )
        .expect("a valid template"),
    );
    let start = std::time::Instant::now();
    let mut rows = Vec::new();
    for source in sources {
        let scenario = &source.scenario;
        let record = args
            .record_dir
            .as_deref()
            .map(|dir| skirmish::eval::RecordTo { dir, source });
        for &player in &args.player {
            progress.set_message(format!("{} {}", scenario.name, player.name()));
            let row = skirmish::eval::evaluate_recorded(
                scenario,
                player.name(),
                &|seed| player.player(seed),
                args.episodes,
                args.seed,
                threads,
                &progress,
                record.as_ref(),
            )?;
            rows.push(row);
        }
        for (model, dir) in models.iter().zip(&args.model) {
            let name = dir.display().to_string();
            progress.set_message(format!("{} {name}", scenario.name));
            let adapted = model.adapt(scenario)?;
            let policy = model.policy(&adapted);
            let make = |player_seed: u64| -> Box<dyn skirmish::players::Player> {
                Box::new(skirmish::agent::policy::DqnPlayer::new(
                    name.clone(),
                    policy.clone(),
                    args.epsilon,
                    player_seed,
                ))
            };
            let row = skirmish::eval::evaluate_recorded(
                &adapted,
                &name,
                &make,
                args.episodes,
                args.seed,
                threads,
                &progress,
                record.as_ref(),
            )?;
            rows.push(row);
        }
    }
    if let Some(dir) = &args.record_dir {
        eprintln!("recordings in {}", dir.display());
    }
    progress.finish_and_clear();
    print!("{}", skirmish::eval::markdown(&rows));
    if let Some(reference) = &reference {
        let comparison = skirmish::eval::Comparison::new(&rows, reference);
        print!("\ncompared with {}:\n\n{comparison}", reference.file);
    }
    eprintln!(
        "{total} episodes in {:.1} s (seed {}, {threads} threads)",
        start.elapsed().as_secs_f64(),
        args.seed
    );
    if let Some(path) = &args.json {
        let json = match &reference {
            Some(reference) => serde_json::to_string_pretty(
                &skirmish::eval::compare::compared_rows(&rows, reference),
            )?,
            None => serde_json::to_string_pretty(&rows)?,
        };
        std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.csv {
        skirmish::eval::write_csv(&rows, path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn experiment(
    args: &ExperimentArgs,
    unit_types_file: Option<PathBuf>,
    unit_types: &UnitTypes,
) -> anyhow::Result<()> {
    use skirmish::experiment;
    if let Some(scale) = args.steps_scale {
        anyhow::ensure!(scale > 0.0, "--steps-scale must be positive");
    }
    anyhow::ensure!(args.episodes != Some(0), "--episodes must be at least 1");
    if let Some(preset) = &args.preset {
        TrainConfig::preset(preset)?;
    }
    let overrides = experiment::Overrides {
        preset: args.preset.clone(),
        steps_scale: args.steps_scale,
        episodes: args.episodes,
    };
    let plan = experiment::plan(&args.file, args.out.as_deref(), overrides)?;
    let command = experiment::JobCommand {
        unit_types: unit_types_file.map(std::path::absolute).transpose()?,
        device: args.device,
    };
    if let Some(id) = &args.job {
        let (device, line) = device::select(args.device)?;
        eprintln!("{id}: {line}");
        let context = experiment::JobContext {
            unit_types,
            device,
            threads: threads(args.threads)?,
        };
        return experiment::run_one_job(&plan, id, &context, unit_types);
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
        anyhow::ensure!(args.jobs >= 1, "--jobs must be at least 1");
        let progress = indicatif::ProgressBar::new(plan.jobs.len() as u64).with_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} jobs  {elapsed}  {msg}")
                .expect("a valid template"),
        );
        let program = std::env::current_exe().context("the path of this program")?;
        let summary =
            experiment::run_plan(&plan, &command, &program, args.jobs, unit_types, &progress)?;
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

fn simulate(scenario: Scenario, episodes: u32, seed: u64) -> anyhow::Result<()> {
    anyhow::ensure!(episodes >= 1, "--episodes must be at least 1");
    let name = scenario.name.clone();
    let mut sim = Simulation::new(scenario, seed);
    let (mut counts, mut loops, mut time_limited) = ([0u32; 3], 0u64, 0u32);
    // Folds every episode's final state: equal checksums mean identical episodes.
    let mut checksum = 0u64;
    for _ in 0..episodes {
        let outcome = loop {
            if let EpisodeStatus::Finished(outcome) = sim.advance(u32::MAX) {
                break outcome;
            }
        };
        loops += sim.episode().game_loop as u64;
        time_limited += u32::from(sim.episode().game_loop >= sim.scenario().time_limit_loops());
        counts[outcome as usize] += 1;
        checksum = checksum.rotate_left(5) ^ sim.state_hash();
    }
    let mean_s = loops as f64 / episodes as f64 / skirmish::sim::GAME_LOOPS_PER_SECOND as f64;
    println!(
        "{name}: {episodes} episodes (seed {seed}), player idle vs the built-in opponent\n  wins {}  draws {}  losses {}\n  mean episode length {:.1} game seconds ({:.0} game loops), {time_limited} reached the time limit\n  checksum {checksum:016x}",
        counts[Outcome::Win as usize],
        counts[Outcome::Draw as usize],
        counts[Outcome::Loss as usize],
        mean_s,
        loops as f64 / episodes as f64
    );
    Ok(())
}

#[cfg(feature = "viewer")]
fn watch(args: WatchArgs, unit_types: UnitTypes) -> anyhow::Result<()> {
    use skirmish::viewer::{Driver, DriverConfig, Pilot};
    let source = ScenarioSource::load(&args.scenario, &unit_types)?;
    let agent = match (&args.model, args.player) {
        (Some(dir), _) => {
            // bevy renders through wgpu 29 and burn's wgpu is 30: they cannot share the GPU,
            // so the policy runs on burn's CPU backend.
            let model = Model::load(dir, &burn::tensor::Device::flex())?;
            // The HUD has room for the run's own name (and its experiment entry), not a path.
            let parts: Vec<String> = dir
                .components()
                .rev()
                .take(2)
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            let name = parts.into_iter().rev().collect::<Vec<_>>().join("/");
            Pilot::model(name, model, &source.scenario)?
        }
        (None, Some(player)) => Pilot::Scripted(player.player(args.seed)),
        (None, None) => anyhow::bail!("give --player or --model"),
    };
    let hot_reload = source.file().is_some();
    let mut config = DriverConfig::new(source, agent);
    config.unit_types = unit_types;
    config.seed = args.seed;
    config.speed = args.speed.parse().map_err(anyhow::Error::msg)?;
    config.paused = args.paused;
    config.record = args.record;
    config.hot_reload = hot_reload;
    config.max_seconds = args.max_seconds;
    config.max_episodes = args.episodes;
    if let Some(path) = &args.screenshot {
        config.paused = true;
        config.record = None;
        let mut view = skirmish::viewer::Offscreen::new(Driver::new(config)?);
        view.driver().show_next_frame();
        for _ in 0..args.screenshot_after {
            view.driver().play_step();
        }
        let image = view.capture()?;
        skirmish::viewer::save_png(&image, path)?;
        println!(
            "{} after {} agent steps: {}",
            view.driver().title(),
            args.screenshot_after,
            path.display()
        );
        return Ok(());
    }
    skirmish::viewer::run_window(Driver::new(config)?)
}

#[cfg(feature = "viewer")]
fn replay(args: ReplayArgs, unit_types: UnitTypes) -> anyhow::Result<()> {
    use skirmish::viewer::driver::ReplayInfo;
    use skirmish::viewer::{Driver, DriverConfig, Pilot};
    let recording = Recording::load(&args.file)?;
    // Refuse a mismatched or tampered file before any window opens.
    let verified = recording.verify(&args.file, &unit_types)?;
    eprintln!(
        "{}: {} episode(s) of {} verified; opening the window",
        args.file.display(),
        verified.episodes.len(),
        recording.scenario_name
    );
    let mut source = ScenarioSource::load(&recording.scenario, &unit_types)?;
    source.scenario = verified.scenario.clone();
    let mut config = DriverConfig::new(source, Pilot::Replay(verified.actions));
    config.unit_types = unit_types;
    config.seed = recording.seed;
    config.speed = args.speed.parse().map_err(anyhow::Error::msg)?;
    config.paused = args.paused;
    config.max_seconds = args.max_seconds;
    config.replay = Some(ReplayInfo {
        file: args.file.clone(),
        expected: verified.episodes,
    });
    skirmish::viewer::run_window(Driver::new(config)?)
}

#[cfg(not(feature = "viewer"))]
fn watch(_: WatchArgs, _: UnitTypes) -> anyhow::Result<()> {
    anyhow::bail!(
        "this build has no viewer: build with the default features (`cargo build --release`)"
    )
}

#[cfg(not(feature = "viewer"))]
fn replay(_: ReplayArgs, _: UnitTypes) -> anyhow::Result<()> {
    anyhow::bail!(
        "this build has no viewer: build with the default features, or check the file headlessly with `skirmish replay --check FILE`"
    )
}
