//! Evaluating a policy: any policy's score table row, and the greedy evaluation that
//! ends a run.

use super::options::TrainOptions;
use super::policy::{DqnPlayer, Policy};
use super::run::{self, EVAL_FILE};
use crate::eval::{self, EvalRow};
use crate::scenario::Scenario;

/// A policy's score table row on `scenario` (already at the policy's screen size): the
/// same evaluation as the scripted players get.
pub fn evaluate_policy(
    policy: &Policy,
    scenario: &Scenario,
    name: &str,
    episodes: u32,
    seed: u64,
    epsilon: f64,
    threads: usize,
) -> anyhow::Result<EvalRow> {
    let make = DqnPlayer::factory(name.to_string(), policy.clone(), epsilon);
    let progress = indicatif::ProgressBar::hidden();
    Ok(eval::evaluate(
        scenario, name, &make, episodes, seed, threads, &progress, None,
    )?)
}

/// The greedy evaluation that ends a run: on every training scenario, written to the run
/// directory (if any) as `eval.json`.
pub(super) fn evaluate_run(
    policy: &Policy,
    options: &TrainOptions,
) -> anyhow::Result<Vec<EvalRow>> {
    let mut rows = Vec::new();
    for scenario in &options.scenarios {
        let scenario = options.config.network.observe(scenario);
        rows.push(evaluate_policy(
            policy,
            &scenario,
            "trained",
            options.config.eval_episodes,
            options.seed.wrapping_add(1),
            0.0,
            options.threads,
        )?);
    }
    if let Some(dir) = &options.out {
        run::write_atomic(
            &dir.join(EVAL_FILE),
            serde_json::to_string_pretty(&rows)?.as_bytes(),
        )?;
    }
    Ok(rows)
}
