use clap::Args;

use super::Context;

#[derive(Args)]
pub struct SimulateArgs {
    /// Scenario file, or the name of a shipped scenario (8m, 4-32m, 16s, ...).
    #[arg(long, default_value = "8m")]
    scenario: String,
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(args: SimulateArgs, context: &Context) -> anyhow::Result<()> {
    let scenario = context.scenario(&args.scenario)?;
    println!(
        "{}",
        skirmish::sim::play_idle(scenario, args.episodes, args.seed)
    );
    Ok(())
}
