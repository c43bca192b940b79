use std::path::PathBuf;

use clap::{Args, Subcommand};
use skirmish::agent::{DeviceChoice, TrainConfig, device};
use skirmish::bench;
use skirmish::scenario::{SHIPPED_SCENARIOS, expand_all};

use super::{Context, at_least_one, positive, print_report, threads};

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Headless simulation speed with idle player units, against bare rapier physics.
    Sim(SpeedArgs),
    /// Environment speed: full observations, the RA player.
    Env(EnvArgs),
    /// SMAC env steps per second: random available actions, obs and state every step.
    Smac(SmacArgs),
    /// Training speed: acting and learning together, for a preset.
    Train(TrainArgs),
    /// Random and malformed actions on every scenario, invariants checked after each step.
    Fuzz(FuzzArgs),
    /// Resident memory over a long run (simulation + environment, or training).
    Soak(SoakArgs),
    /// What a resumable checkpoint costs: its size by part, write and read time.
    Checkpoint(CheckpointArgs),
}

/// The arguments every training benchmark shares.
#[derive(Args)]
pub struct PresetArgs {
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// How long, on how many threads, and how a rate benchmark reports.
#[derive(Args)]
pub struct RateArgs {
    /// Seconds per measurement (`bench sim`'s baseline runs as long again).
    #[arg(long, default_value_t = 5.0, value_parser = positive)]
    seconds: f64,
    /// Independent simulations or environments, one per thread.
    #[arg(long, default_value_t = 1, value_parser = at_least_one())]
    threads: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SpeedArgs {
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[command(flatten)]
    rate: RateArgs,
}

#[derive(Args)]
pub struct EnvArgs {
    #[command(flatten)]
    speed: SpeedArgs,
    /// Envs each thread steps in turn (a `VecEnv` with more envs than threads); above 1,
    /// one env a thread is measured too, interleaved, and the ratio reported.
    #[arg(long, default_value_t = 1, value_parser = at_least_one())]
    envs_per_thread: usize,
}

#[derive(Args)]
pub struct SmacArgs {
    /// One of SMAC's maps shipped here (3m, 8m, 27m_vs_30m, ...).
    #[arg(long, default_value = "8m")]
    map: String,
    #[command(flatten)]
    rate: RateArgs,
}

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    common: PresetArgs,
    /// TOML file of values laid over the preset.
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value_t = 20.0, value_parser = positive)]
    seconds: f64,
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
}

#[derive(Args)]
pub struct FuzzArgs {
    /// Scenario file(s) or shipped name(s); `shipped`: every shipped scenario.
    #[arg(long, value_delimiter = ',', default_value = "shipped")]
    scenario: Vec<String>,
    /// Actions in total, split evenly over the scenarios.
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    actions: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores); one scenario per task.
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
    /// Print one JSON object per scenario instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SoakArgs {
    #[command(flatten)]
    common: PresetArgs,
    /// `env`: one environment played by RA; `train`: training at `--preset`.
    #[arg(long, default_value = "env", value_parser = ["env", "train"])]
    mode: String,
    /// Env steps (1,000,000 for env, 200,000 for train is the reliability check).
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Memory samples over the run.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    samples: u64,
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceChoice,
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
}

#[derive(Args)]
pub struct CheckpointArgs {
    #[command(flatten)]
    common: PresetArgs,
}

pub fn run(command: BenchCommand, context: &Context) -> anyhow::Result<()> {
    match command {
        BenchCommand::Sim(args) => {
            let scenario = context.scenario(&args.scenario)?;
            let report = bench::bench_sim(&scenario, args.rate.seconds, args.rate.threads);
            print_report(&report, args.rate.json)
        }
        BenchCommand::Env(EnvArgs {
            speed: args,
            envs_per_thread,
        }) => {
            let scenario = context.scenario(&args.scenario)?;
            let (seconds, threads) = (args.rate.seconds, args.rate.threads);
            let report = bench::bench_env(&scenario, seconds, threads, envs_per_thread);
            print_report(&report, args.rate.json)
        }
        BenchCommand::Smac(args) => {
            let map = skirmish::smac::SmacMap::named(&args.map).map_err(anyhow::Error::msg)?;
            let report = bench::bench_smac(map, args.rate.seconds, args.rate.threads);
            print_report(&report, args.rate.json)
        }
        BenchCommand::Train(args) => {
            let PresetArgs { preset, json, .. } = &args.common;
            let scenario = context.scenario(&args.common.scenario)?;
            let config = TrainConfig::resolve(preset, args.config.as_deref())?;
            let (device, line) = device::select(args.device)?;
            eprintln!("{line}");
            let report = bench::bench_train(
                &scenario,
                preset,
                config,
                device,
                &line,
                args.seconds,
                threads(args.threads),
            )?;
            print_report(&report, *json)
        }
        BenchCommand::Fuzz(args) => {
            let names: Vec<String> = if args.scenario == ["shipped"] {
                SHIPPED_SCENARIOS
                    .iter()
                    .map(|(n, _)| n.to_string())
                    .collect()
            } else {
                expand_all(&args.scenario)
            };
            let scenarios = context.scenarios(&names)?;
            let start = std::time::Instant::now();
            let reports = skirmish::fuzz::fuzz_all(
                &scenarios,
                args.actions,
                args.seed,
                threads(args.threads),
            )?;
            let seconds = start.elapsed().as_secs_f64();
            for report in &reports {
                print_report(report, args.json)?;
            }
            let total: u64 = reports.iter().map(|r| r.actions).sum();
            eprintln!(
                "{total} actions in {seconds:.1} s ({:.0} actions/s), seed {}",
                total as f64 / seconds,
                args.seed
            );
            Ok(())
        }
        BenchCommand::Soak(args) => {
            let PresetArgs { preset, json, .. } = &args.common;
            let scenario = context.scenario(&args.common.scenario)?;
            let report = if args.mode == "env" {
                bench::soak_env(&scenario, args.steps, args.samples)?
            } else {
                let config = TrainConfig::resolve(preset, None)?;
                let scenario = config.network.observe(&scenario);
                let (device, line) = device::select(args.device)?;
                eprintln!("{line}");
                bench::soak_train(
                    &scenario,
                    preset,
                    config,
                    device,
                    args.steps,
                    args.samples,
                    threads(args.threads),
                )?
            };
            print_report(&report, *json)
        }
        BenchCommand::Checkpoint(args) => {
            let PresetArgs { preset, json, .. } = &args.common;
            let report = bench::bench_checkpoint(
                &context.scenario(&args.common.scenario)?,
                preset,
                TrainConfig::preset(preset)?,
                burn::tensor::Device::flex(),
            )?;
            print_report(&report, *json)
        }
    }
}
