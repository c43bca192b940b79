//! The curves of a group of replicates (PNG).

use std::path::PathBuf;

use super::super::plan::{Group, Plan};
use super::super::plots::{Line, line_chart};
use super::facts::*;
use super::*;

/// The reward curves of a group's replicates; the best one's action-function shares,
/// greedy shares and value diagnostics.
pub(super) fn plot_group(
    plan: &Plan,
    group: &Group,
    facts: &[RunFacts],
) -> anyhow::Result<[PathBuf; 4]> {
    let lines: Vec<Line> = group
        .models
        .iter()
        .zip(&group.seeds)
        .zip(facts)
        .map(|((_, seed), f)| Line {
            label: format!("seed {seed}"),
            points: smoothed(&f.episodes, |e| e.reward / e.units.max(1) as f64),
        })
        .collect();
    let best = facts
        .iter()
        .enumerate()
        .filter_map(|(i, f)| f.final_reward().map(|r| (i, r)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    let plots = plan.out.join(PLOTS_DIR);
    let reward = plots.join(format!("{}-reward.png", file_name(&group.name)));
    line_chart(
        &reward,
        &format!("{}: episode reward per unit (100-episode mean)", group.name),
        "reward / units",
        &lines,
        best,
    )?;
    let best = best.unwrap_or(0);
    let episodes = &facts[best].episodes;
    let shares: [(&str, fn(&Episode) -> f64); 5] = [
        ("no_op", |e| e.no_op),
        ("select_rect", |e| e.select_rect),
        ("select_army", |e| e.select_army),
        ("attack_screen", |e| e.attack_screen),
        ("move_screen", |e| e.move_screen),
    ];
    let lines: Vec<Line> = shares
        .iter()
        .map(|(name, share)| Line {
            label: name.to_string(),
            points: smoothed(episodes, share),
        })
        .collect();
    let functions = plots.join(format!("{}-functions.png", file_name(&group.name)));
    let seed = group.seeds[best];
    line_chart(
        &functions,
        &format!(
            "{} seed {seed}: action functions (share of steps)",
            group.name
        ),
        "share of agent steps",
        &lines,
        None,
    )?;
    type Diagnostic = fn(&Episode) -> Option<f64>;
    let chart = |suffix: &str, title: &str, axis: &str, series: &[(&str, Diagnostic)]| {
        let lines: Vec<Line> = series
            .iter()
            .map(|(name, value)| Line {
                label: name.to_string(),
                points: smoothed_where(episodes, value),
            })
            .collect();
        let path = plots.join(format!("{}-{suffix}.png", file_name(&group.name)));
        line_chart(
            &path,
            &format!("{} seed {seed}: {title}", group.name),
            axis,
            &lines,
            None,
        )
        .map(|()| path)
    };
    let greedy = chart(
        "greedy",
        "greedy action's function, attacks on enemies",
        "share",
        &[
            ("greedy no_op", |e| e.greedy_no_op),
            ("greedy select_rect", |e| e.greedy_select_rect),
            ("greedy select_army", |e| e.greedy_select_army),
            ("greedy attack_screen", |e| e.greedy_attack_screen),
            ("greedy move_screen", |e| e.greedy_move_screen),
            ("attack clicks on an enemy", |e| e.attack_on_enemy),
        ],
    )?;
    let values = chart(
        "values",
        "first-state score gap, screen Q spread",
        "Q",
        &[
            ("select_army - no_op (first state)", |e| e.select_army_gap),
            ("screen head spread", |e| e.screen_spread),
        ],
    )?;
    Ok([reward, functions, greedy, values])
}

/// The validation scores of a group's validated replicates, if any were validated.
pub(super) fn plot_validation(
    plan: &Plan,
    group: &Group,
    facts: &[RunFacts],
) -> anyhow::Result<Option<PathBuf>> {
    if facts.iter().all(|f| f.validations.is_empty()) {
        return Ok(None);
    }
    let lines: Vec<Line> = group
        .seeds
        .iter()
        .zip(facts)
        .map(|(seed, f)| Line {
            label: format!("seed {seed}"),
            points: f
                .validations
                .iter()
                .map(|v| (v.env_step as f64, v.score))
                .collect(),
        })
        .collect();
    let path = plan
        .out
        .join(PLOTS_DIR)
        .join(format!("{}-validation.png", file_name(&group.name)));
    line_chart(
        &path,
        &format!("{}: greedy validation score", group.name),
        "score (win + draw / 2)",
        &lines,
        None,
    )?;
    Ok(Some(path))
}
