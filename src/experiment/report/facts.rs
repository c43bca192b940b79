//! What a run directory's files say about its model: the training curve and scores.

use std::path::Path;

use anyhow::Context;
use serde::Deserialize;

use super::super::jobs::{finished_checkpoint, read_json};
use crate::agent::Validation;
use crate::agent::run::{EVAL_FILE, METRICS_FILE, VALIDATION_FILE};
use crate::eval::EvalRow;
use crate::sim::Outcome;

/// Episodes in the moving average of the training curves (and the training score).
pub(super) const WINDOW: usize = 100;

/// The columns of `metrics.csv` the report reads.
#[derive(Debug, Clone, Deserialize)]
pub(super) struct Episode {
    pub(super) env_step: u64,
    pub(super) reward: f64,
    pub(super) outcome: Outcome,
    pub(super) units: u32,
    pub(super) no_op: f64,
    pub(super) select_rect: f64,
    pub(super) select_army: f64,
    pub(super) attack_screen: f64,
    pub(super) move_screen: f64,
    /// Diagnostics; absent from the metrics of runs made before they existed.
    #[serde(default)]
    pub(super) attack_on_enemy: Option<f64>,
    #[serde(default)]
    pub(super) select_army_gap: Option<f64>,
    #[serde(default)]
    pub(super) screen_spread: Option<f64>,
    #[serde(default)]
    pub(super) greedy_no_op: Option<f64>,
    #[serde(default)]
    pub(super) greedy_select_rect: Option<f64>,
    #[serde(default)]
    pub(super) greedy_select_army: Option<f64>,
    #[serde(default)]
    pub(super) greedy_attack_screen: Option<f64>,
    #[serde(default)]
    pub(super) greedy_move_screen: Option<f64>,
}

pub(super) fn read_metrics(dir: &Path) -> anyhow::Result<Vec<Episode>> {
    let path = dir.join(METRICS_FILE);
    let mut reader =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    reader
        .deserialize()
        .collect::<Result<Vec<Episode>, _>>()
        .with_context(|| format!("{}: malformed", path.display()))
}

/// Trailing means over up to `WINDOW` episodes, at each episode's env step.
pub(super) fn smoothed(episodes: &[Episode], value: impl Fn(&Episode) -> f64) -> Vec<(f64, f64)> {
    let mut sum = 0.0;
    let mut out = Vec::with_capacity(episodes.len());
    for (i, e) in episodes.iter().enumerate() {
        sum += value(e);
        if i >= WINDOW {
            sum -= value(&episodes[i - WINDOW]);
        }
        out.push((e.env_step as f64, sum / (i + 1).min(WINDOW) as f64));
    }
    out
}

/// What one model's run directory says about it.
pub(super) struct RunFacts {
    pub(super) episodes: Vec<Episode>,
    pub(super) env_steps: Option<u64>,
    /// The validation step whose networks the run delivers (none: its last).
    pub(super) model_env_step: Option<u64>,
    pub(super) greedy: Vec<EvalRow>,
    pub(super) validations: Vec<Validation>,
}

impl RunFacts {
    pub(super) fn read(dir: &Path) -> Self {
        let checkpoint = finished_checkpoint(dir);
        Self {
            episodes: read_metrics(dir).unwrap_or_default(),
            env_steps: checkpoint.as_ref().map(|c| c.env_steps),
            model_env_step: checkpoint.and_then(|c| c.model_env_step),
            greedy: read_json(&dir.join(EVAL_FILE)).unwrap_or_default(),
            validations: read_json(&dir.join(VALIDATION_FILE)).unwrap_or_default(),
        }
    }

    pub(super) fn training_score(&self) -> Option<f64> {
        let last = &self.episodes[self.episodes.len().saturating_sub(WINDOW)..];
        (!last.is_empty())
            .then(|| last.iter().map(|e| e.outcome.score()).sum::<f64>() / last.len() as f64)
    }

    /// Which networks the run delivers: its last, or a validation's (with its score).
    pub(super) fn delivered(&self) -> String {
        let Some(step) = self.model_env_step else {
            return "last".into();
        };
        match self.validations.iter().find(|v| v.env_step == step) {
            Some(v) => format!("step {step} (validation {:.3})", v.score),
            None => format!("step {step}"),
        }
    }

    pub(super) fn final_reward(&self) -> Option<f64> {
        smoothed(&self.episodes, |e| e.reward / e.units.max(1) as f64)
            .last()
            .map(|p| p.1)
    }
}

/// Trailing means of a diagnostic over the episodes that have it.
pub(super) fn smoothed_where(
    episodes: &[Episode],
    value: impl Fn(&Episode) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let with: Vec<Episode> = episodes
        .iter()
        .filter(|e| value(e).is_some())
        .cloned()
        .collect();
    smoothed(&with, |e| value(e).expect("filtered"))
}
