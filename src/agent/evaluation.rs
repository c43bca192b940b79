//! Evaluating a policy: any policy's score table row, the greedy validation during a
//! run, and the greedy evaluation that ends it.

use serde::{Deserialize, Serialize};

use super::options::TrainOptions;
use super::policy::{DqnPlayer, Policy};
use super::run::{self, EVAL_FILE, Model};
use crate::eval::{self, Contender, EvalRow, EvalSpec};
use crate::progress::Unwatched;
use crate::scenario::Scenario;

/// Validation episodes come from this salt of the run's seed: a random stream apart from
/// the final evaluation's (seed + 1) and an experiment's tables (their own seed, 0 by
/// default), so the model chosen on them is scored on episodes it was not chosen on.
const VALIDATION_SALT: u64 = 0x7A11_DA7E_5EED;

/// One validation of the greedy policy during a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    pub env_step: u64,
    /// Mean of the rows' scores: what the best model is chosen by.
    pub score: f64,
    pub rows: Vec<EvalRow>,
}

/// The greedy policy's validation at `env_step`, on every training scenario of `options`.
pub fn validate_policy(
    policy: &Policy,
    options: &TrainOptions,
    env_step: u64,
) -> anyhow::Result<Validation> {
    let episodes = options.config.validation.episodes;
    let rows = greedy_rows(policy, options, episodes, options.seed ^ VALIDATION_SALT)?;
    Ok(Validation {
        env_step,
        score: eval::mean_score(&rows),
        rows,
    })
}

/// Whether a validation `score` takes the best model's place from `best`: only by
/// scoring more, so the earliest of equal scores stays.
pub(super) fn is_better(score: f64, best: Option<f64>) -> bool {
    best.is_none_or(|best| score > best)
}

/// The position of the first highest of `scores`, by [`is_better`]'s rule.
pub(super) fn first_best(scores: impl IntoIterator<Item = f64>) -> Option<usize> {
    scores
        .into_iter()
        .enumerate()
        .fold(
            None,
            |best: Option<(usize, f64)>, (i, score)| match is_better(score, best.map(|(_, b)| b)) {
                true => Some((i, score)),
                false => best,
            },
        )
        .map(|(i, _)| i)
}

/// The greedy policy's score table rows on every training scenario of `options`.
fn greedy_rows(
    policy: &Policy,
    options: &TrainOptions,
    episodes: u32,
    seed: u64,
) -> anyhow::Result<Vec<EvalRow>> {
    options
        .scenarios
        .iter()
        .map(|scenario| {
            let scenario = options.config.network.observe(scenario);
            let spec = EvalSpec {
                episodes,
                seed,
                threads: options.threads,
            };
            evaluate_policy(policy, &scenario, "trained", spec, 0.0)
        })
        .collect()
}

/// A policy's score table row on `scenario` (already at the policy's screen size): the
/// same evaluation as the scripted players get.
pub fn evaluate_policy(
    policy: &Policy,
    scenario: &Scenario,
    name: &str,
    spec: EvalSpec,
    epsilon: f64,
) -> anyhow::Result<EvalRow> {
    let make = DqnPlayer::factory(name.to_string(), policy.clone(), epsilon);
    Ok(eval::evaluate(
        scenario, name, &make, spec, &Unwatched, None,
    )?)
}

impl<'a> Contender<'a> {
    /// A trained model as a score table's contender, acting epsilon-greedily.
    pub fn model(name: String, model: &'a Model, epsilon: f64) -> Self {
        Contender::new(name.clone(), move |scenario| {
            let adapted = model.adapt(scenario);
            let players = DqnPlayer::factory(name.clone(), model.policy(&adapted), epsilon);
            Ok((adapted, Box::new(players)))
        })
    }
}

/// The greedy evaluation that ends a run: on every training scenario, written to the run
/// directory (if any) as `eval.json`.
pub(super) fn evaluate_run(
    policy: &Policy,
    options: &TrainOptions,
) -> anyhow::Result<Vec<EvalRow>> {
    let (episodes, seed) = (options.config.eval_episodes, options.seed.wrapping_add(1));
    let rows = greedy_rows(policy, options, episodes, seed)?;
    if let Some(dir) = &options.out {
        run::write_atomic(
            &dir.join(EVAL_FILE),
            serde_json::to_string_pretty(&rows)?.as_bytes(),
        )?;
    }
    Ok(rows)
}
