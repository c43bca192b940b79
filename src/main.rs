use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};

use skirmish::players::Scripted;
use skirmish::scenario::{SHIPPED_SCENARIOS, Scenario, UnitTypes, resolve_scenario};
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
    /// Score table of scripted players on scenarios.
    Eval(EvalArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Args)]
struct EvalArgs {
    /// Scripted player(s): na, r, ra, awn (repeat or separate with commas).
    #[arg(long, value_enum, value_delimiter = ',', required = true)]
    player: Vec<Scripted>,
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
    /// Also write the table as JSON (a list of rows).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write the table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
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
        let mut out = Vec::new();
        for arg in args {
            if arg == "all" {
                for (name, _) in SHIPPED_SCENARIOS
                    .iter()
                    .filter(|(name, _)| *name != "4-32m")
                {
                    out.push(load(name)?);
                }
            } else {
                out.push(load(arg)?);
            }
        }
        Ok(out)
    };
    match cli.command.unwrap_or(Command::Simulate(SimulateArgs {
        scenario: "8m".into(),
        episodes: 100,
        seed: 0,
    })) {
        Command::Simulate(args) => simulate(load(&args.scenario)?, args.episodes, args.seed),
        Command::Eval(args) => eval(&scenarios(&args.scenario)?, &args),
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

fn eval(scenarios: &[Scenario], args: &EvalArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.episodes >= 1, "--episodes must be at least 1");
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(threads >= 1, "--threads must be at least 1");
    let total = scenarios.len() as u64 * args.player.len() as u64 * args.episodes as u64;
    let progress = indicatif::ProgressBar::new(total).with_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes  {per_sec}  eta {eta}  {msg}",
        )
        .expect("a valid template"),
    );
    let start = std::time::Instant::now();
    let mut rows = Vec::new();
    for scenario in scenarios {
        for &player in &args.player {
            progress.set_message(format!("{} {}", scenario.name, player.name()));
            let row = skirmish::eval::evaluate(
                scenario,
                player.name(),
                &|seed| player.player(seed),
                args.episodes,
                args.seed,
                threads,
                &progress,
            )?;
            rows.push(row);
        }
    }
    progress.finish_and_clear();
    print!("{}", skirmish::eval::markdown(&rows));
    eprintln!(
        "{total} episodes in {:.1} s (seed {}, {threads} threads)",
        start.elapsed().as_secs_f64(),
        args.seed
    );
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.csv {
        skirmish::eval::write_csv(&rows, path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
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
