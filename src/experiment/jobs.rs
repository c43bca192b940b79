//! Running one job of a plan, and telling whether it has already run: a training is
//! done when its run directory holds a finished run of the same configuration, an
//! evaluation or selection when its result files record the same settings.

use std::path::{Path, PathBuf};

use anyhow::Context;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::plan::{
    Donor, EvaluateJob, JobKind, Plan, SelectJob, Subject, TrainJob, scenario_label,
};
use crate::agent::run::{self, CONFIG_FILE, CheckpointInfo, EVAL_FILE, RunConfig};
use crate::agent::{Model, TrainConfig, TrainOptions, Trainer};
use crate::eval::{Contender, EvalRow, EvalSpec, mean_score};
use crate::progress::Unwatched;
use crate::scenario::{Scenario, UnitTypes, resolve_scenario};

/// Where a job's work happens and with what.
pub struct JobContext<'a> {
    pub unit_types: &'a UnitTypes,
    pub device: Device,
    pub threads: usize,
}

/// One scored (subject, scenario) pair as an evaluation file keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationRecord {
    pub scenario: String,
    pub episodes: u32,
    pub seed: u64,
    /// The model's training steps when it was scored (absent for scripted players).
    pub model_env_steps: Option<u64>,
    pub row: EvalRow,
}

/// What a curriculum selection scored and chose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectionRecord {
    pub rule: String,
    pub scenarios: Vec<String>,
    pub episodes: u32,
    pub seed: u64,
    /// (model, mean score over the scenarios), in candidate order.
    pub candidates: Vec<(PathBuf, f64)>,
    /// The next stage's starting model for each of its slots.
    pub chosen: Vec<PathBuf>,
}

pub const EVALUATIONS_DIR: &str = "evaluations";

/// Where the evaluations of a subject are kept: in a model's run directory, or beside
/// the runs for a scripted player.
pub fn subject_dir(out: &Path, subject: &Subject) -> PathBuf {
    match subject {
        Subject::Model(dir) => dir.clone(),
        Subject::Scripted(player) => out.join("scripted").join(player.name()),
    }
}

pub fn evaluation_file(dir: &Path, scenario: &str, episodes: u32, seed: u64) -> PathBuf {
    dir.join(EVALUATIONS_DIR).join(format!(
        "{}-{episodes}ep-seed{seed}.json",
        scenario_label(scenario)
    ))
}

pub use crate::files::read_json;

fn write_json<T: Serialize>(path: &Path, value: &T) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    run::write_atomic(path, serde_json::to_string_pretty(value)?.as_bytes())
}

/// A finished run's checkpoint, if the directory holds one.
pub fn finished_checkpoint(dir: &Path) -> Option<CheckpointInfo> {
    let info = run::read_checkpoint(dir).ok()??;
    (info.finished && dir.join(EVAL_FILE).exists()).then_some(info)
}

impl Plan {
    /// Whether job `index` has nothing left to do.
    pub fn is_done(&self, index: usize, unit_types: &UnitTypes) -> anyhow::Result<bool> {
        Ok(match &self.jobs[index].kind {
            JobKind::Train(job) => {
                let Some(donor) = self.donor(job)? else {
                    return Ok(false);
                };
                let expected = self
                    .train_options(job, donor, unit_types, Device::flex(), 1)?
                    .run_config();
                match existing_run(&job.dir)? {
                    Some(found) if found == expected => finished_checkpoint(&job.dir).is_some(),
                    Some(found) => anyhow::bail!(different_run(&job.dir, &found, &expected)),
                    None => false,
                }
            }
            JobKind::Select(job) => {
                let Ok(record) = read_json::<SelectionRecord>(&job.file) else {
                    return Ok(false);
                };
                record
                    .candidates
                    .iter()
                    .map(|(m, _)| m)
                    .eq(job.candidates.iter())
                    && record.episodes == job.episodes
                    && record.seed == job.seed
                    && record.scenarios == job.scenarios
            }
            JobKind::Evaluate(job) => {
                let dir = subject_dir(&self.out, &job.subject);
                job.scenarios.iter().all(|s| {
                    self.cached(&dir, &job.subject, s, job.episodes, job.seed)
                        .is_some()
                })
            }
        })
    }

    /// Runs job `index` (whatever it waits for must be done).
    pub fn run_job(&self, index: usize, context: &JobContext) -> anyhow::Result<()> {
        match &self.jobs[index].kind {
            JobKind::Train(job) => self.train(job, context),
            JobKind::Select(job) => self.select(job, context),
            JobKind::Evaluate(job) => self.evaluate(job, context).map(|_| ()),
        }
    }

    /// The run directory a training starts from; `None` while a selection has not chosen.
    fn donor(&self, job: &TrainJob) -> anyhow::Result<Option<Option<PathBuf>>> {
        Ok(match &job.donor {
            Donor::Fresh => Some(None),
            Donor::Run(dir) => Some(Some(dir.clone())),
            Donor::Selected { selection, slot } => {
                if !selection.exists() {
                    return Ok(None);
                }
                let record: SelectionRecord = read_json(selection)?;
                let chosen = record.chosen.get(*slot).with_context(|| {
                    format!("{}: no choice for slot {slot}", selection.display())
                })?;
                Some(Some(chosen.clone()))
            }
        })
    }

    fn load_scenarios(
        &self,
        args: &[String],
        features_from: Option<&str>,
        unit_types: &UnitTypes,
    ) -> anyhow::Result<Vec<Scenario>> {
        let features = features_from
            .map(|arg| resolve_scenario(arg, unit_types).map(|s| s.features))
            .transpose()?;
        args.iter()
            .map(|arg| -> anyhow::Result<Scenario> {
                let mut scenario = resolve_scenario(arg, unit_types)?;
                if let Some(f) = &features {
                    scenario.features = f.clone();
                }
                Ok(scenario)
            })
            .collect()
    }

    fn train_options(
        &self,
        job: &TrainJob,
        init_from: Option<PathBuf>,
        unit_types: &UnitTypes,
        device: Device,
        threads: usize,
    ) -> anyhow::Result<TrainOptions> {
        let training = &job.training;
        let mut config = TrainConfig::preset(&job.preset)?;
        if let Some(overrides) = &training.config {
            config = config
                .with_overrides(overrides.get_ref())
                .map_err(|(field, message)| {
                    anyhow::anyhow!("{}: config.{field}: {message}", self.file.display())
                })?;
        }
        if let Some(loss) = training.loss {
            config.learning.loss = loss;
        }
        if let Some(epsilon) = job.epsilon_start {
            config.exploration.epsilon_start = epsilon;
        }
        let scenarios = self.load_scenarios(
            &job.scenarios,
            training.features_from.as_deref(),
            unit_types,
        )?;
        let run = RunConfig::new(
            job.scenarios.clone(),
            scenarios[0].features.clone(),
            job.steps,
            job.seed,
            job.preset.clone(),
            init_from,
            config,
        );
        let out = Some(job.dir.clone());
        Ok(TrainOptions::new(&run, scenarios, out, threads, device))
    }

    fn train(&self, job: &TrainJob, context: &JobContext) -> anyhow::Result<()> {
        let donor = self.donor(job)?.with_context(|| {
            format!(
                "{}: its curriculum selection has not run yet",
                job.dir.display()
            )
        })?;
        let options = self.train_options(
            job,
            donor,
            context.unit_types,
            context.device.clone().autodiff(),
            context.threads,
        )?;
        let progress = indicatif::ProgressBar::new(job.steps);
        let expected = options.run_config();
        match existing_run(&job.dir)? {
            // Interrupted (or killed before its evaluation): it goes on where it stopped.
            Some(found) if found == expected => {
                if let crate::agent::Resumed::Completed(..) =
                    crate::agent::resume(options, &progress)?
                {
                    eprintln!("{}: resumed and finished", job.dir.display());
                }
            }
            Some(found) => anyhow::bail!(different_run(&job.dir, &found, &expected)),
            None => {
                Trainer::new(options)?.run(&progress)?;
            }
        }
        Ok(())
    }

    /// The stored score of `subject` on `scenario`, if it was evaluated with these settings
    /// (and, for a model, at its current checkpoint).
    pub(super) fn cached(
        &self,
        dir: &Path,
        subject: &Subject,
        scenario: &str,
        episodes: u32,
        seed: u64,
    ) -> Option<EvaluationRecord> {
        let record: EvaluationRecord =
            read_json(&evaluation_file(dir, scenario, episodes, seed)).ok()?;
        let steps = match subject {
            Subject::Model(model) => Some(finished_checkpoint(model)?.env_steps),
            Subject::Scripted(_) => None,
        };
        (record.scenario == scenario
            && record.episodes == episodes
            && record.seed == seed
            && record.model_env_steps == steps)
            .then_some(record)
    }

    /// Scores the subject on each scenario, reusing stored scores.
    fn evaluate(&self, job: &EvaluateJob, context: &JobContext) -> anyhow::Result<Vec<EvalRow>> {
        let dir = subject_dir(&self.out, &job.subject);
        let model = match &job.subject {
            Subject::Model(model_dir) => Some(Model::load(model_dir, &context.device)?),
            Subject::Scripted(_) => None,
        };
        let mut rows = Vec::new();
        for arg in &job.scenarios {
            if let Some(record) = self.cached(&dir, &job.subject, arg, job.episodes, job.seed) {
                rows.push(record.row);
                continue;
            }
            let scenario = resolve_scenario(arg, context.unit_types)?;
            let (contender, model_env_steps) = match (&job.subject, &model) {
                (Subject::Model(model_dir), Some(model)) => {
                    let steps = finished_checkpoint(model_dir)
                        .with_context(|| format!("{}: not a finished run", model_dir.display()))?
                        .env_steps;
                    let name = self.relative(model_dir);
                    (Contender::model(name, model, 0.0), Some(steps))
                }
                (Subject::Scripted(player), _) => (Contender::scripted(*player), None),
                (Subject::Model(_), None) => unreachable!("the model was loaded"),
            };
            let spec = EvalSpec {
                episodes: job.episodes,
                seed: job.seed,
                threads: context.threads,
            };
            let row = contender.play(&scenario, spec, &Unwatched, None)?;
            let record = EvaluationRecord {
                scenario: arg.clone(),
                episodes: job.episodes,
                seed: job.seed,
                model_env_steps,
                row: row.clone(),
            };
            write_json(&evaluation_file(&dir, arg, job.episodes, job.seed), &record)?;
            rows.push(row);
        }
        Ok(rows)
    }

    fn select(&self, job: &SelectJob, context: &JobContext) -> anyhow::Result<()> {
        let mut candidates = Vec::new();
        for model in &job.candidates {
            let rows = self.evaluate(
                &EvaluateJob {
                    evaluation: format!("selection in {}", job.curriculum),
                    subject: Subject::Model(model.clone()),
                    scenarios: job.scenarios.clone(),
                    episodes: job.episodes,
                    seed: job.seed,
                },
                context,
            )?;
            candidates.push((model.clone(), mean_score(&rows)));
        }
        // Best first; ties keep candidate order.
        let mut ranked: Vec<&(PathBuf, f64)> = candidates.iter().collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        let chosen = match job.rule {
            super::file::StageSelection::TopK => ranked
                .iter()
                .take(job.slots)
                .map(|(m, _)| m.clone())
                .collect(),
            _ => vec![ranked[0].0.clone(); job.slots],
        };
        write_json(
            &job.file,
            &SelectionRecord {
                rule: job.rule.name().to_string(),
                scenarios: job.scenarios.clone(),
                episodes: job.episodes,
                seed: job.seed,
                candidates,
                chosen,
            },
        )
    }

    /// A path as the report shows it: relative to the experiment folder.
    pub fn relative(&self, path: &Path) -> String {
        path.strip_prefix(&self.out)
            .unwrap_or(path)
            .display()
            .to_string()
    }
}

fn existing_run(dir: &Path) -> anyhow::Result<Option<RunConfig>> {
    if !dir.join(CONFIG_FILE).exists() {
        return Ok(None);
    }
    run::read_run_config(dir).map(Some)
}

fn different_run(dir: &Path, found: &RunConfig, expected: &RunConfig) -> String {
    format!(
        "{} holds a run with another configuration (the experiment file or its overrides \
         changed: {}); move it away or use another --out, nothing was overwritten",
        dir.display(),
        crate::agent::resume::differences(found, expected).join("; ")
    )
}
