use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use skirmish::agent::run::Networks;
use skirmish::agent::{DeviceChoice, Model, device};
use skirmish::eval::{
    Comparison, Contender, EvalSpec, ReferenceTable, compare, markdown, score_table,
};
use skirmish::players::Scripted;
use skirmish::recording::ScenarioSource;
use skirmish::scenario::{Mechanic, expand_all};

use super::{Context, at_least_one, progress_bar, threads};

#[derive(Args)]
pub struct EvalArgs {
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
    /// Score validated runs' last networks instead of the best-validated ones they deliver.
    #[arg(long, requires = "model")]
    last: bool,
    /// Exploration for models (0: greedy).
    #[arg(long, default_value_t = 0.0)]
    epsilon: f64,
    /// Device for models.
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceChoice,
    /// Scenario file(s) or shipped name(s); `all`: the 16 fixed-size shipped scenarios.
    #[arg(long, value_delimiter = ',', required = true)]
    scenario: Vec<String>,
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = at_least_one())]
    threads: Option<usize>,
    /// Switch SC2 mechanics off, for ablations (in every scenario evaluated); to record
    /// such episodes, put a `[mechanics]` table in a scenario file instead.
    #[arg(long, value_enum, value_delimiter = ',', conflicts_with = "record_dir")]
    without: Vec<Mechanic>,
    /// Scripted players act on an N x N screen instead of the scenario's: at a preset's
    /// screen_size they act through the agent's action space (a model always plays at its
    /// own).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(8..=1024), conflicts_with = "record_dir")]
    screen_size: Option<u32>,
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

pub fn run(args: EvalArgs, context: &Context) -> anyhow::Result<()> {
    let sources = expand_all(&args.scenario)
        .iter()
        .map(|arg| {
            let mut source = ScenarioSource::load(arg, &context.unit_types)?;
            let mechanics = &mut source.scenario.mechanics;
            *mechanics = args
                .without
                .iter()
                .fold(*mechanics, |m, off| m.without(*off));
            if let Some(size) = args.screen_size {
                source.scenario.screen_size = size;
            }
            Ok(source)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // The reference table is checked before any episode is played.
    let reference = match &args.compare {
        Some(path) => {
            let table = ReferenceTable::load(path)?;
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
    let threads = threads(args.threads);
    let models = if args.model.is_empty() {
        Vec::new()
    } else {
        let (device, line) = device::select(args.device)?;
        eprintln!("{line}");
        args.model
            .iter()
            .map(|dir| {
                let which = match args.last {
                    true => Networks::Last,
                    false => Networks::Delivered,
                };
                Model::load_networks(dir, which, &device)
            })
            .collect::<anyhow::Result<Vec<_>>>()?
    };
    let contenders: Vec<Contender> = args
        .player
        .iter()
        .map(|&player| Contender::scripted(player))
        .chain(models.iter().zip(&args.model).map(|(model, dir)| {
            let name = match args.last {
                true => format!("{} (last)", dir.display()),
                false => dir.display().to_string(),
            };
            Contender::model(name, model, args.epsilon)
        }))
        .collect();
    let total = (sources.len() * contenders.len()) as u64 * args.episodes as u64;
    let progress = progress_bar(total, "episodes");
    let start = Instant::now();
    let rows = score_table(
        &sources,
        &contenders,
        EvalSpec {
            episodes: args.episodes,
            seed: args.seed,
            threads,
        },
        &progress,
        args.record_dir.as_deref(),
    )?;
    if let Some(dir) = &args.record_dir {
        eprintln!("recordings in {}", dir.display());
    }
    progress.finish_and_clear();
    print!("{}", markdown(&rows));
    if let Some(reference) = &reference {
        let comparison = Comparison::new(&rows, reference);
        print!("\ncompared with {}:\n\n{comparison}", reference.file);
    }
    eprintln!(
        "{total} episodes in {:.1} s (seed {}, {threads} threads)",
        start.elapsed().as_secs_f64(),
        args.seed
    );
    if let Some(path) = &args.json {
        let json = match &reference {
            Some(reference) => {
                serde_json::to_string_pretty(&compare::compared_rows(&rows, reference))?
            }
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
