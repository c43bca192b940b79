//! The command line: one module per subcommand, each with its clap `Args` and a `run`.
//! The work itself is in the library; these modules parse, call it, and print.

mod bench;
mod eval;
mod experiment;
mod simulate;
mod train;
mod view;

use std::path::PathBuf;

use clap::builder::RangedU64ValueParser;
use clap::{Parser, Subcommand};
use serde::Serialize;
use skirmish::scenario::{Scenario, UnitTypes, expand_all, resolve_scenario};

/// StarCraft II-style combat micro for deep RL, without StarCraft II.
#[derive(Parser)]
#[command(version, about)]
pub struct Cli {
    /// Unit types file (default: the shipped assets/units.toml).
    #[arg(long, global = true)]
    unit_types: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Play episodes with the player's units idle against the built-in opponent.
    Simulate(simulate::SimulateArgs),
    /// Train the component-action DQN (default with no command: the cpu preset on 8m, two
    /// learners).
    Train(train::TrainArgs),
    /// Score table of scripted players and trained models on scenarios.
    Eval(eval::EvalArgs),
    /// Run an experiment file: its trainings, curricula and evaluations, then its report.
    Experiment(experiment::ExperimentArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Open a window and watch a scripted player or a trained model play, episode after episode.
    Watch(view::WatchArgs),
    /// Play a recorded episode file back in the window, bit-exactly.
    Replay(view::ReplayArgs),
}

/// What every subcommand may need: the unit types, and scenarios resolved with them.
pub struct Context {
    /// As given with `--unit-types` (experiment jobs pass it on).
    unit_types_file: Option<PathBuf>,
    unit_types: UnitTypes,
}

impl Context {
    fn scenario(&self, arg: &str) -> anyhow::Result<Scenario> {
        Ok(resolve_scenario(arg, &self.unit_types)?)
    }

    /// Each argument a scenario file or shipped name; `all` expands to the fixed-size ones.
    fn scenarios(&self, args: &[String]) -> anyhow::Result<Vec<Scenario>> {
        expand_all(args)
            .iter()
            .map(|arg| self.scenario(arg))
            .collect()
    }
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    let unit_types = match &cli.unit_types {
        Some(path) => UnitTypes::load(path)?,
        None => UnitTypes::shipped(),
    };
    let context = Context {
        unit_types_file: cli.unit_types,
        unit_types,
    };
    // No command: `train` with all its defaults, its learners one per core.
    let command = cli
        .command
        .unwrap_or_else(|| Command::Train(train::TrainArgs::default_run()));
    match command {
        Command::Simulate(args) => simulate::run(args, &context),
        Command::Train(args) => train::run(args, &context),
        Command::Eval(args) => eval::run(args, &context),
        Command::Experiment(args) => experiment::run(args, &context),
        Command::Bench(command) => bench::run(command, &context),
        Command::Watch(args) => view::watch(args, context),
        Command::Replay(args) => view::replay(args, context),
    }
}

/// Worker threads: as asked, or one per core.
fn threads(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// For counts that must be at least 1 (`--jobs`, `--threads`, `--envs`).
fn at_least_one() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::new().range(1..)
}

/// For durations and scales that must be above 0.
fn positive(arg: &str) -> Result<f64, String> {
    match arg.parse::<f64>() {
        Ok(value) if value > 0.0 && value.is_finite() => Ok(value),
        _ => Err(format!("{arg:?} is not a positive number")),
    }
}

/// The one progress bar style: `unit` names what is counted (episodes, env steps, jobs).
fn progress_bar(len: u64, unit: &str) -> indicatif::ProgressBar {
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}  {{per_sec}}  eta {{eta}}  {{msg}}");
    indicatif::ProgressBar::new(len)
        .with_style(indicatif::ProgressStyle::with_template(&template).expect("a valid template"))
}

/// A report as a line of JSON, or as its text.
fn print_report(report: &(impl std::fmt::Display + Serialize), json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string(report)?);
    } else {
        println!("{report}");
    }
    Ok(())
}
