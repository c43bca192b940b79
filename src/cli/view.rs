//! `watch` and `replay`: the windowed viewer (`replay --check` runs without it).

use std::path::PathBuf;

use clap::Args;
use skirmish::recording::Recording;

use super::Context;

#[cfg(feature = "viewer")]
type PlaybackSpeed = skirmish::viewer::PlaybackSpeed;
/// Without the viewer the speed is never used; the commands only say why.
#[cfg(not(feature = "viewer"))]
type PlaybackSpeed = String;

#[derive(Args)]
pub struct WatchArgs {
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
    player: Option<skirmish::players::Scripted>,
    /// A trained model's run directory (greedy; inference on the CPU).
    #[arg(long)]
    model: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// 1, 2, 4, 8, 16 (times real time, 22.4 game loops/s) or max (as fast as possible).
    #[arg(long, default_value = "1")]
    speed: PlaybackSpeed,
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
pub struct ReplayArgs {
    /// A recording written by `watch --record` or `eval --record-dir`.
    file: PathBuf,
    #[arg(long, default_value = "1")]
    speed: PlaybackSpeed,
    #[arg(long)]
    paused: bool,
    /// Quit after this many seconds.
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Check the file headlessly and print the result, without opening a window.
    #[arg(long)]
    check: bool,
}

pub fn replay(args: ReplayArgs, context: Context) -> anyhow::Result<()> {
    if !args.check {
        return window::replay(args, context);
    }
    let recording = Recording::load(&args.file)?;
    let verified = recording.verify(&args.file, &context.unit_types)?;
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

pub fn watch(args: WatchArgs, context: Context) -> anyhow::Result<()> {
    window::watch(args, context)
}

#[cfg(feature = "viewer")]
mod window {
    use skirmish::agent::Model;
    use skirmish::recording::{Recording, ScenarioSource};
    use skirmish::viewer::driver::ReplayInfo;
    use skirmish::viewer::{Driver, DriverConfig, Pilot};

    use super::{Context, ReplayArgs, WatchArgs};

    pub fn watch(args: WatchArgs, context: Context) -> anyhow::Result<()> {
        let unit_types = context.unit_types;
        let source = ScenarioSource::load(&args.scenario, &unit_types)?;
        let pilot = match (&args.model, args.player) {
            (Some(dir), _) => {
                // bevy renders through wgpu 29 and burn's wgpu is 30: they cannot share the
                // GPU, so the policy runs on burn's CPU backend.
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
        let mut config = DriverConfig::new(source, pilot);
        config.unit_types = unit_types;
        config.seed = args.seed;
        config.speed = args.speed;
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

    pub fn replay(args: ReplayArgs, context: Context) -> anyhow::Result<()> {
        let unit_types = context.unit_types;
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
        config.speed = args.speed;
        config.paused = args.paused;
        config.max_seconds = args.max_seconds;
        config.replay = Some(ReplayInfo {
            file: args.file.clone(),
            expected: verified.episodes,
        });
        skirmish::viewer::run_window(Driver::new(config)?)
    }
}

#[cfg(not(feature = "viewer"))]
mod window {
    use super::{Context, ReplayArgs, WatchArgs};

    pub fn watch(_: WatchArgs, _: Context) -> anyhow::Result<()> {
        anyhow::bail!(
            "this build has no viewer: build with the default features (`cargo build --release`)"
        )
    }

    pub fn replay(_: ReplayArgs, _: Context) -> anyhow::Result<()> {
        anyhow::bail!(
            "this build has no viewer: build with the default features, or check the file headlessly with `skirmish replay --check FILE`"
        )
    }
}
