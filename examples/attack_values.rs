//! Where a trained model's attack_screen head puts the enemy: for every greedy attack
//! click in `EPISODES` greedy episodes of `SCENARIO`, how far the click lands from the
//! nearest enemy pixel and from the nearest own pixel, and how the best enemy pixel's
//! value compares with the click's (the head's maximum).
//!
//! A policy that picks targets clicks on enemies; one that attack-moves clicks on the
//! ground. Whether its values told the two apart, or nearly tied them, is what a learner
//! change has to move (docs/learning, "Where the greedy attack clicks land").
//!
//! ```sh
//! cargo run --release --example attack_values -- 4m 100 RUN_DIR [RUN_DIR ...]
//! ```
//! Episodes are seeded 0, 1, ... apart from `eval`'s; the model plays greedily on its own
//! screen size with the networks its run delivers.

use std::path::Path;

use anyhow::Context as _;
use skirmish::agent::action::{SCREEN, available_bits, screen_head};
use skirmish::agent::{DeviceChoice, Model, device};
use skirmish::env::{Env, FunctionId, Layer, Observation, PLAYER_ENEMY, PLAYER_SELF, SparseState};
use skirmish::scenario::{UnitTypes, resolve_scenario};

/// What one greedy attack click looked like to the model.
struct Click {
    /// Chebyshev distance in pixels from the click to the nearest enemy / own pixel.
    to_enemy: usize,
    to_own: Option<usize>,
    /// (click's value - best enemy pixel's) / (head's max - head's min).
    gap: f32,
    /// Pixels valued above the best enemy pixel.
    rank: usize,
}

fn pixels_of(observation: &Observation, player: u16) -> Vec<(usize, usize)> {
    let size = observation.size;
    (0..size * size)
        .map(|i| (i % size, i / size))
        .filter(|&(x, y)| observation.at(Layer::PlayerRelative, x, y) == player)
        .collect()
}

fn distance(from: (usize, usize), to: &[(usize, usize)]) -> Option<usize> {
    to.iter()
        .map(|&(x, y)| x.abs_diff(from.0).max(y.abs_diff(from.1)))
        .min()
}

fn clicks_of(dir: &Path, scenario: &str, episodes: u64) -> anyhow::Result<(u64, Vec<Click>)> {
    let (device, _) = device::select(DeviceChoice::Cpu)?;
    let model = Model::load(dir, &device)?;
    let scenario = model.adapt(&resolve_scenario(scenario, &UnitTypes::shipped())?);
    let policy = model.policy(&scenario);
    let size = scenario.screen_size as usize;
    let (mut steps, mut clicks) = (0, Vec::new());
    for seed in 0..episodes {
        let mut env = Env::new(scenario.clone(), seed);
        let mut step = env.reset();
        while step.outcome.is_none() {
            let observation = &step.observation;
            let state = SparseState::from_compact(&observation.compact(&policy.input.features));
            let bits = available_bits(&observation.available_actions);
            let (greedy, q) = policy.greedy(&[&state], &[bits]).remove(0);
            let action = greedy.action;
            let enemies = pixels_of(observation, PLAYER_ENEMY);
            steps += 1;
            if action.function_id() == FunctionId::AttackScreen && !enemies.is_empty() {
                let head = screen_head(action.function, policy.rule.heads);
                let values = &q[SCREEN][head * size * size..(head + 1) * size * size];
                let clicked = values[action.screen as usize];
                let lowest = values.iter().copied().fold(f32::INFINITY, f32::min);
                let best_enemy = (enemies.iter().map(|&(x, y)| values[y * size + x]))
                    .fold(f32::NEG_INFINITY, f32::max);
                let point = action.screen_point(size);
                let at = (point.x as usize, point.y as usize);
                clicks.push(Click {
                    to_enemy: distance(at, &enemies).expect("an enemy is on screen"),
                    to_own: distance(at, &pixels_of(observation, PLAYER_SELF)),
                    gap: (clicked - best_enemy) / (clicked - lowest).max(f32::MIN_POSITIVE),
                    rank: values.iter().filter(|&&v| v > best_enemy).count(),
                });
            }
            step = env.step(&action.to_action(size))?;
        }
    }
    Ok((steps, clicks))
}

fn median<T: Copy + PartialOrd>(mut values: Vec<T>) -> Option<T> {
    values.sort_by(|a, b| a.partial_cmp(b).expect("no NaN"));
    values.get(values.len() / 2).copied()
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, episodes, dirs @ ..] = args.as_slice() else {
        anyhow::bail!("usage: attack_values SCENARIO EPISODES RUN_DIR [RUN_DIR ...]");
    };
    let episodes: u64 = episodes.parse().context("EPISODES: a number")?;
    println!(
        "| model | greedy steps | attack clicks | on an enemy | within 4 px | median px to enemy / own | median gap | gap < 0.1 | median rank of best enemy pixel |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for dir in dirs {
        let (steps, clicks) = clicks_of(Path::new(dir), scenario, episodes)?;
        let n = clicks.len().max(1) as f32;
        let share =
            |keep: &dyn Fn(&Click) -> bool| clicks.iter().filter(|c| keep(c)).count() as f32 / n;
        let shown = |v: Option<String>| v.unwrap_or_else(|| "–".into());
        println!(
            "| {dir} | {steps} | {} | {:.3} | {:.3} | {} / {} | {} | {:.3} | {} |",
            clicks.len(),
            share(&|c| c.to_enemy == 0),
            share(&|c| c.to_enemy <= 4),
            shown(median(clicks.iter().map(|c| c.to_enemy).collect()).map(|d| d.to_string())),
            shown(median(clicks.iter().filter_map(|c| c.to_own).collect()).map(|d| d.to_string())),
            shown(median(clicks.iter().map(|c| c.gap).collect()).map(|g| format!("{g:.3}"))),
            share(&|c| c.gap < 0.1),
            shown(median(clicks.iter().map(|c| c.rank).collect()).map(|r| r.to_string())),
        );
    }
    Ok(())
}
