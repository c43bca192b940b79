//! An experiment file expanded into jobs: trainings, curriculum selections and
//! evaluations, each with a stable id, its folder and the jobs it waits for.

use std::path::{Path, PathBuf};

use super::file::{
    CurriculumSpec, EvaluationSpec, ExperimentFile, RunSpec, StageSelection, Training,
};
use crate::players::Scripted;
use crate::scenario::expand_all;

/// Command-line values that override the file, for quick smoke versions of an experiment.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Replaces every run's and curriculum's preset.
    pub preset: Option<String>,
    /// Multiplies every run's and stage's steps.
    pub steps_scale: Option<f64>,
    /// Replaces the episodes of every evaluation and selection.
    pub episodes: Option<u32>,
}

#[derive(Debug, Clone)]
pub struct Plan {
    pub experiment: ExperimentFile,
    pub file: PathBuf,
    pub out: PathBuf,
    pub overrides: Overrides,
    /// In dependency order: every job comes after the jobs it waits for.
    pub jobs: Vec<Job>,
    /// Models of each run and curriculum stage, for the report.
    pub groups: Vec<Group>,
}

#[derive(Debug, Clone)]
pub struct Job {
    /// Stable and shell-safe: `train/RUN/seedS`, `select/CURRICULUM/stageJ`, `eval/...`.
    pub id: String,
    /// Indices of the jobs this one waits for.
    pub after: Vec<usize>,
    /// 0 for jobs that wait for nothing, else one more than the latest job waited for.
    pub wave: usize,
    pub kind: JobKind,
}

#[derive(Debug, Clone)]
pub enum JobKind {
    Train(TrainJob),
    Select(SelectJob),
    Evaluate(EvaluateJob),
}

#[derive(Debug, Clone)]
pub struct TrainJob {
    pub dir: PathBuf,
    pub scenarios: Vec<String>,
    pub steps: u64,
    pub seed: u64,
    pub preset: String,
    pub training: Training,
    pub epsilon_start: Option<f64>,
    pub donor: Donor,
}

/// Where a training's starting weights come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Donor {
    Fresh,
    Run(PathBuf),
    /// Slot `slot` of a curriculum selection's choice (known once the selection ran).
    Selected {
        selection: PathBuf,
        slot: usize,
    },
}

#[derive(Debug, Clone)]
pub struct SelectJob {
    pub curriculum: String,
    pub rule: StageSelection,
    pub candidates: Vec<PathBuf>,
    /// The candidates are scored (mean over these) on ...
    pub scenarios: Vec<String>,
    pub episodes: u32,
    pub seed: u64,
    /// Models the next stage trains, each from a chosen candidate.
    pub slots: usize,
    pub file: PathBuf,
}

#[derive(Debug, Clone)]
pub struct EvaluateJob {
    pub evaluation: String,
    pub subject: Subject,
    pub scenarios: Vec<String>,
    pub episodes: u32,
    pub seed: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Subject {
    Model(PathBuf),
    Scripted(Scripted),
}

/// The replicates of one run, or the models of one curriculum stage.
#[derive(Debug, Clone)]
pub struct Group {
    pub name: String,
    pub models: Vec<PathBuf>,
    pub seeds: Vec<u64>,
}

pub const SELECTION_FILE: &str = "selection.json";

/// A folder-safe label for a scenario argument: a shipped name as it is, a file by its stem.
pub fn scenario_label(arg: &str) -> String {
    Path::new(arg)
        .file_stem()
        .map_or(arg.to_string(), |s| s.to_string_lossy().to_string())
}

impl Plan {
    pub fn new(
        experiment: ExperimentFile,
        file: PathBuf,
        out: PathBuf,
        overrides: Overrides,
    ) -> Self {
        let mut plan = Plan {
            experiment,
            file,
            out,
            overrides,
            jobs: Vec::new(),
            groups: Vec::new(),
        };
        let experiment = plan.experiment.clone();
        for run in &experiment.runs {
            plan.add_run(run);
        }
        for curriculum in &experiment.curricula {
            plan.add_curriculum(curriculum);
        }
        for evaluation in &experiment.evaluations {
            plan.add_evaluation(evaluation);
        }
        plan.sort_jobs();
        plan
    }

    /// A run's replicates, each a training job.
    fn add_run(&mut self, run: &RunSpec) {
        let name = run.name.get_ref();
        let donor = run.init_from.as_ref().map(|from| {
            self.group(from.get_ref())
                .expect("checked: declared above")
                .clone()
        });
        let mut group = Group {
            name: name.clone(),
            models: Vec::new(),
            seeds: Vec::new(),
        };
        for r in 0..run.replicates as usize {
            let seed = self.experiment.seed + r as u64;
            let dir = self.out.join(name).join(format!("seed{seed}"));
            let (donor, after) = match &donor {
                None => (Donor::Fresh, vec![]),
                Some(g) => {
                    let model = g.models[if g.models.len() == 1 { 0 } else { r }].clone();
                    let after = self.train_job_of(&model).into_iter().collect();
                    (Donor::Run(model), after)
                }
            };
            let job = TrainJob {
                dir,
                scenarios: run.scenarios.clone(),
                steps: self.scaled(run.steps),
                seed,
                preset: self.preset(&run.training()),
                training: run.training(),
                epsilon_start: run.epsilon_start,
                donor,
            };
            self.add_training(&mut group, format!("train/{name}/seed{seed}"), job, after);
        }
        self.groups.push(group);
    }

    /// An evaluation's jobs: one per scripted player, one per model.
    fn add_evaluation(&mut self, evaluation: &EvaluationSpec) {
        let name = evaluation.name.get_ref();
        let scenarios = expand_all(&evaluation.scenarios);
        let episodes = self.overrides.episodes.unwrap_or(evaluation.episodes);
        let models: Vec<String> = if evaluation.models.is_empty() {
            self.experiment
                .model_names()
                .into_iter()
                .map(str::to_string)
                .collect()
        } else {
            evaluation
                .models
                .iter()
                .map(|m| m.get_ref().clone())
                .collect()
        };
        for player in &evaluation.players {
            let job = EvaluateJob {
                evaluation: name.clone(),
                subject: Subject::Scripted(*player),
                scenarios: scenarios.clone(),
                episodes,
                seed: evaluation.seed,
            };
            self.push(
                format!("eval/{name}/scripted/{}", player.name()),
                vec![],
                JobKind::Evaluate(job),
            );
        }
        for model_name in models {
            let group = self.group(&model_name).expect("checked").clone();
            for (dir, seed) in group.models.iter().zip(&group.seeds) {
                let job = EvaluateJob {
                    evaluation: name.clone(),
                    subject: Subject::Model(dir.clone()),
                    scenarios: scenarios.clone(),
                    episodes,
                    seed: evaluation.seed,
                };
                let after = self.train_job_of(dir).into_iter().collect();
                self.push(
                    format!("eval/{name}/{model_name}/seed{seed}"),
                    after,
                    JobKind::Evaluate(job),
                );
            }
        }
    }

    fn sort_jobs(&mut self) {
        // Stable sort: waves in order; within a wave the trainings by seed, so that the
        // runs' replicates interleave and an experiment cut short has every run's first
        // seeds; then the other jobs in declaration order.
        let order: Vec<usize> = {
            let mut order: Vec<usize> = (0..self.jobs.len()).collect();
            order.sort_by_key(|&i| {
                let job = &self.jobs[i];
                let seed = match &job.kind {
                    JobKind::Train(train) => train.seed,
                    _ => u64::MAX,
                };
                (job.wave, seed)
            });
            order
        };
        let position: Vec<usize> = {
            let mut position = vec![0; order.len()];
            for (new, &old) in order.iter().enumerate() {
                position[old] = new;
            }
            position
        };
        let mut jobs: Vec<Job> = order.iter().map(|&i| self.jobs[i].clone()).collect();
        for job in &mut jobs {
            job.after = job.after.iter().map(|&a| position[a]).collect();
        }
        self.jobs = jobs;
    }

    /// The models a run name or curriculum name stands for (a curriculum: its last stage).
    pub fn group(&self, name: &str) -> Option<&Group> {
        if let Some(g) = self.groups.iter().find(|g| g.name == name) {
            return Some(g);
        }
        let prefix = format!("{name}/");
        self.groups
            .iter()
            .rev()
            .find(|g| g.name.starts_with(&prefix))
    }

    pub fn job(&self, id: &str) -> Option<&Job> {
        self.jobs.iter().find(|j| j.id == id)
    }

    fn train_job_of(&self, dir: &Path) -> Option<usize> {
        self.jobs
            .iter()
            .position(|j| matches!(&j.kind, JobKind::Train(t) if t.dir == dir))
    }

    fn push(&mut self, id: String, after: Vec<usize>, kind: JobKind) -> usize {
        let wave = after
            .iter()
            .map(|&a| self.jobs[a].wave + 1)
            .max()
            .unwrap_or(0);
        self.jobs.push(Job {
            id,
            after,
            wave,
            kind,
        });
        self.jobs.len() - 1
    }

    fn add_training(&mut self, group: &mut Group, id: String, job: TrainJob, after: Vec<usize>) {
        group.models.push(job.dir.clone());
        group.seeds.push(job.seed);
        self.push(id, after, JobKind::Train(job));
    }

    fn scaled(&self, steps: u64) -> u64 {
        match self.overrides.steps_scale {
            Some(scale) => ((steps as f64 * scale).round() as u64).max(1),
            None => steps,
        }
    }

    fn preset(&self, training: &Training) -> String {
        self.overrides
            .preset
            .clone()
            .or_else(|| training.preset.as_ref().map(|p| p.get_ref().clone()))
            .unwrap_or_else(|| self.experiment.preset.get_ref().clone())
    }

    fn add_curriculum(&mut self, curriculum: &CurriculumSpec) {
        let name = curriculum.name.get_ref().clone();
        let stages = curriculum.stages.get_ref();
        let copies = curriculum
            .copies
            .as_ref()
            .map_or(curriculum.replicates, |c| *c.get_ref()) as usize;
        let episodes = self
            .overrides
            .episodes
            .unwrap_or(curriculum.selection_episodes);
        let training = curriculum.training();
        let mut previous: Option<(Vec<PathBuf>, Option<usize>)> = None;
        for (j, stage) in stages.iter().enumerate() {
            let number = j + 1;
            let label = stage
                .scenarios
                .iter()
                .map(|s| scenario_label(s))
                .collect::<Vec<_>>()
                .join("+");
            let stage_dir = self.out.join(&name).join(format!("stage{number}-{label}"));
            let slots = match (&previous, curriculum.select) {
                (None, _) => curriculum.replicates as usize,
                (Some((models, _)), StageSelection::All) => models.len(),
                (Some(_), _) => copies,
            };
            let mut group = Group {
                name: format!("{name}/stage{number}-{label}"),
                models: Vec::new(),
                seeds: Vec::new(),
            };
            for slot in 0..slots {
                let seed = self.experiment.seed + slot as u64;
                let dir = stage_dir.join(format!("seed{seed}"));
                let (donor, after) = match &previous {
                    None => (Donor::Fresh, vec![]),
                    Some((models, None)) => {
                        let model = models[slot].clone();
                        let after = self.train_job_of(&model).into_iter().collect();
                        (Donor::Run(model), after)
                    }
                    Some((_, Some(select))) => {
                        let JobKind::Select(s) = &self.jobs[*select].kind else {
                            unreachable!("a selection job")
                        };
                        (
                            Donor::Selected {
                                selection: s.file.clone(),
                                slot,
                            },
                            vec![*select],
                        )
                    }
                };
                let job = TrainJob {
                    dir,
                    scenarios: stage.scenarios.clone(),
                    steps: self.scaled(stage.steps),
                    seed,
                    preset: self.preset(&training),
                    training: training.clone(),
                    epsilon_start: stage.epsilon_start,
                    donor,
                };
                let id = format!("train/{name}/stage{number}/seed{seed}");
                self.add_training(&mut group, id, job, after);
            }
            let select = match stages.get(j + 1) {
                Some(next) if curriculum.select != StageSelection::All => {
                    let scenarios = match curriculum.select {
                        StageSelection::BestOnNext => next.scenarios.clone(),
                        _ => stage.scenarios.clone(),
                    };
                    let after = group
                        .models
                        .iter()
                        .filter_map(|m| self.train_job_of(m))
                        .collect();
                    let next_slots = copies;
                    let job = SelectJob {
                        curriculum: name.clone(),
                        rule: curriculum.select,
                        candidates: group.models.clone(),
                        scenarios,
                        episodes,
                        seed: self.experiment.seed,
                        slots: next_slots,
                        file: stage_dir.join(SELECTION_FILE),
                    };
                    Some(self.push(
                        format!("select/{name}/stage{number}"),
                        after,
                        JobKind::Select(job),
                    ))
                }
                _ => None,
            };
            previous = Some((group.models.clone(), select));
            self.groups.push(group);
        }
    }
}

/// The plan of an experiment file's text, for tests.
#[cfg(test)]
pub(super) fn plan_of(text: &str) -> Plan {
    let experiment = ExperimentFile::parse("test.toml", text).expect("a valid experiment file");
    Plan::new(
        experiment,
        "x.toml".into(),
        "out".into(),
        Overrides::default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_runs_replicates_interleave_so_a_cut_short_experiment_has_every_run_s_first_seeds() {
        let text = r#"
name = "interleave"
[[run]]
name = "a"
scenarios = ["4m"]
steps = 100
replicates = 2
[[run]]
name = "b"
scenarios = ["4m"]
steps = 100
replicates = 2
[[run]]
name = "c"
scenarios = ["4m"]
steps = 100
replicates = 2
init_from = "a"
[[evaluation]]
name = "4m"
scenarios = ["4m"]
episodes = 10
"#;
        let plan = plan_of(text);
        let ids: Vec<&str> = plan.jobs.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(
            &ids[..4],
            [
                "train/a/seed0",
                "train/b/seed0",
                "train/a/seed1",
                "train/b/seed1"
            ]
        );
        // Every job still comes after what it waits for.
        for (i, job) in plan.jobs.iter().enumerate() {
            assert!(
                job.after.iter().all(|&a| a < i),
                "{} before its inputs",
                job.id
            );
        }
        // The scripted players' evaluations wait for nothing: wave 0, after its trainings.
        assert_eq!(&ids[4..6], ["eval/4m/scripted/NA", "eval/4m/scripted/R"]);
    }
}
