//! Experiment files (TOML, like scenarios): runs, curricula and evaluations, checked with
//! errors that name the file, line and field.

use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::agent::{LossFormula, PRESETS, TrainConfig};
use crate::players::Scripted;
use crate::scenario::AssetError;
use crate::scenario::source::Source;

/// An experiment as its file declares it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    pub name: Spanned<String>,
    /// What the experiment asks; shown at the top of the report.
    #[serde(default)]
    pub description: String,
    /// Preset of every run that names none.
    #[serde(default = "default_preset")]
    pub preset: Spanned<String>,
    /// Replicate r of a run or curriculum trains with seed `seed + r`.
    #[serde(default)]
    pub seed: u64,
    #[serde(default, rename = "run")]
    pub runs: Vec<RunSpec>,
    #[serde(default, rename = "curriculum")]
    pub curricula: Vec<CurriculumSpec>,
    #[serde(default, rename = "evaluation")]
    pub evaluations: Vec<EvaluationSpec>,
}

fn default_preset() -> Spanned<String> {
    Spanned::new(0..0, "reference".to_string())
}

/// How every model of a run or curriculum trains, apart from scenarios and steps.
#[derive(Debug, Clone, Default)]
pub struct Training {
    pub preset: Option<Spanned<String>>,
    pub loss: Option<LossFormula>,
    /// Values laid over the preset, shaped like a run's `config.toml` `train` table.
    pub config: Option<Spanned<toml::Table>>,
    pub features_from: Option<String>,
}

impl RunSpec {
    pub fn training(&self) -> Training {
        Training {
            preset: self.preset.clone(),
            loss: self.loss,
            config: self.config.clone(),
            features_from: self.features_from.clone(),
        }
    }
}

impl CurriculumSpec {
    pub fn training(&self) -> Training {
        Training {
            preset: self.preset.clone(),
            loss: self.loss,
            config: self.config.clone(),
            features_from: self.features_from.clone(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub name: Spanned<String>,
    /// With several, each episode draws one.
    pub scenarios: Vec<String>,
    pub steps: u64,
    #[serde(default = "one")]
    pub replicates: u32,
    pub epsilon_start: Option<f64>,
    /// Another run of this file: replicate r starts from that run's replicate r (or its
    /// only one), with a fresh replay memory.
    pub init_from: Option<Spanned<String>>,
    pub preset: Option<Spanned<String>>,
    pub loss: Option<LossFormula>,
    /// Values laid over the preset, shaped like a run's `config.toml` `train` table.
    pub config: Option<Spanned<toml::Table>>,
    /// Give every scenario the feature layers of this scenario, so that one network can
    /// take scenarios of different unit types (e.g. Marines, then Stalkers).
    pub features_from: Option<String>,
}

fn one() -> u32 {
    1
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageSelection {
    /// Every model continues.
    All,
    /// The best model on the stage's own scenarios seeds `copies` models.
    BestOnCurrent,
    /// The best model on the next stage's scenarios seeds `copies` models.
    BestOnNext,
    /// The `copies` best models on the stage's own scenarios continue, one each.
    TopK,
}

impl StageSelection {
    pub fn name(self) -> &'static str {
        match self {
            StageSelection::All => "all",
            StageSelection::BestOnCurrent => "best_on_current",
            StageSelection::BestOnNext => "best_on_next",
            StageSelection::TopK => "top_k",
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumSpec {
    pub name: Spanned<String>,
    /// Models of the first stage.
    #[serde(default = "one")]
    pub replicates: u32,
    pub select: StageSelection,
    /// Models after each selection (`best_on_*`: copies of the best; `top_k`: k). Default:
    /// `replicates`.
    pub copies: Option<Spanned<u32>>,
    /// Greedy episodes per model and scenario that the selection plays.
    #[serde(default = "selection_episodes")]
    pub selection_episodes: u32,
    #[serde(rename = "stage")]
    pub stages: Spanned<Vec<StageSpec>>,
    // The training settings every stage shares, as a run's (see [`RunSpec`]).
    pub preset: Option<Spanned<String>>,
    pub loss: Option<LossFormula>,
    pub config: Option<Spanned<toml::Table>>,
    pub features_from: Option<String>,
}

fn selection_episodes() -> u32 {
    100
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    pub scenarios: Vec<String>,
    pub steps: u64,
    pub epsilon_start: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationSpec {
    pub name: Spanned<String>,
    /// Runs and curricula (their last stage) of this file; default: all of them.
    #[serde(default)]
    pub models: Vec<Spanned<String>>,
    /// Scenario names or files; `all`: the 16 fixed-size shipped ones.
    pub scenarios: Vec<String>,
    #[serde(default = "thousand")]
    pub episodes: u32,
    /// Scripted players scored on the same scenarios, beside the models.
    #[serde(default = "all_players")]
    pub players: Vec<Scripted>,
    #[serde(default)]
    pub seed: u64,
}

fn thousand() -> u32 {
    1000
}

fn all_players() -> Vec<Scripted> {
    vec![Scripted::Na, Scripted::R, Scripted::Ra, Scripted::Awn]
}

impl ExperimentFile {
    pub fn load(path: &Path) -> Result<Self, AssetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Source::new(&file, "").file_error("-", format!("cannot read: {e}")))?;
        Self::parse(&file, &text)
    }

    pub fn parse(file: &str, text: &str) -> Result<Self, AssetError> {
        let source = Source::new(file, text);
        let experiment: Self = source.parse()?;
        experiment.check(&source)?;
        Ok(experiment)
    }

    /// Names of runs and curricula, which evaluations and `init_from` refer to.
    pub fn model_names(&self) -> Vec<&str> {
        self.runs
            .iter()
            .map(|r| r.name.get_ref().as_str())
            .chain(self.curricula.iter().map(|c| c.name.get_ref().as_str()))
            .collect()
    }

    /// What parses but cannot run.
    fn check(&self, source: &Source) -> Result<(), AssetError> {
        let fail = |span: Range<usize>, field: &str, message: String| {
            Err(source.error(span, field, message))
        };
        check_name(source, &self.name, "name")?;
        self.check_training(source, &Training::default(), "")?;
        let mut seen: Vec<&str> = Vec::new();
        let mut groups = Vec::new();
        for run in &self.runs {
            groups.push((&run.name, run.training(), "run"));
        }
        for curriculum in &self.curricula {
            groups.push((&curriculum.name, curriculum.training(), "curriculum"));
        }
        for (name, training, kind) in &groups {
            check_name(source, name, &format!("{kind}.name"))?;
            if seen.contains(&name.get_ref().as_str()) {
                return fail(
                    name.span(),
                    &format!("{kind}.name"),
                    format!("{:?} is used twice", name.get_ref()),
                );
            }
            seen.push(name.get_ref());
            self.check_training(source, training, &format!("{kind} {}", name.get_ref()))?;
        }
        self.check_runs(source)?;
        self.check_curricula(source)?;
        self.check_evaluations(source)
    }

    /// Each run's counts, exploration and `init_from`.
    fn check_runs(&self, source: &Source) -> Result<(), AssetError> {
        let fail = |span: Range<usize>, field: &str, message: String| {
            Err(source.error(span, field, message))
        };
        for (index, run) in self.runs.iter().enumerate() {
            let field = |f: &str| format!("run {}: {f}", run.name.get_ref());
            if run.scenarios.is_empty() || run.steps == 0 || run.replicates == 0 {
                return fail(
                    run.name.span(),
                    &field("scenarios"),
                    "a run needs scenarios, steps > 0 and replicates > 0".into(),
                );
            }
            check_epsilon(
                source,
                run.epsilon_start,
                run.name.span(),
                &field("epsilon_start"),
            )?;
            if let Some(from) = &run.init_from {
                // Runs start only from runs declared above them: the order is the plan.
                let earlier = self.runs[..index]
                    .iter()
                    .find(|r| r.name.get_ref() == from.get_ref());
                match earlier {
                    None => {
                        return fail(
                            from.span(),
                            &field("init_from"),
                            format!("no run {:?} declared above this one", from.get_ref()),
                        );
                    }
                    Some(donor) if donor.replicates != 1 && donor.replicates != run.replicates => {
                        return fail(
                            from.span(),
                            &field("init_from"),
                            format!(
                                "{:?} has {} replicates; this run needs 1 or the same number ({})",
                                from.get_ref(),
                                donor.replicates,
                                run.replicates
                            ),
                        );
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(())
    }

    /// Each curriculum's stages, replicates and selection.
    fn check_curricula(&self, source: &Source) -> Result<(), AssetError> {
        let fail = |span: Range<usize>, field: &str, message: String| {
            Err(source.error(span, field, message))
        };
        for curriculum in &self.curricula {
            let field = |f: &str| format!("curriculum {}: {f}", curriculum.name.get_ref());
            let stages = curriculum.stages.get_ref();
            if stages.len() < 2 {
                return fail(
                    curriculum.stages.span(),
                    &field("stage"),
                    "a curriculum needs at least two stages".into(),
                );
            }
            for stage in stages {
                if stage.scenarios.is_empty() || stage.steps == 0 {
                    return fail(
                        curriculum.stages.span(),
                        &field("stage"),
                        "every stage needs scenarios and steps > 0".into(),
                    );
                }
                check_epsilon(
                    source,
                    stage.epsilon_start,
                    curriculum.stages.span(),
                    &field("stage.epsilon_start"),
                )?;
            }
            if curriculum.replicates == 0 || curriculum.selection_episodes == 0 {
                return fail(
                    curriculum.name.span(),
                    &field("replicates"),
                    "replicates and selection_episodes must be positive".into(),
                );
            }
            if let Some(copies) = &curriculum.copies {
                let k = *copies.get_ref();
                let bad = match curriculum.select {
                    StageSelection::All => Some("`all` keeps every model; copies does not apply"),
                    StageSelection::TopK if k == 0 || k > curriculum.replicates => {
                        Some("top_k needs 1 <= copies <= replicates")
                    }
                    _ if k == 0 => Some("must be positive"),
                    _ => None,
                };
                if let Some(message) = bad {
                    return fail(copies.span(), &field("copies"), message.into());
                }
            }
        }
        Ok(())
    }

    /// Each evaluation's models (declared ones), scenarios and episodes.
    fn check_evaluations(&self, source: &Source) -> Result<(), AssetError> {
        let fail = |span: Range<usize>, field: &str, message: String| {
            Err(source.error(span, field, message))
        };
        let names = self.model_names();
        for evaluation in &self.evaluations {
            check_name(source, &evaluation.name, "evaluation.name")?;
            let field = |f: &str| format!("evaluation {}: {f}", evaluation.name.get_ref());
            for model in &evaluation.models {
                if !names.contains(&model.get_ref().as_str()) {
                    return fail(
                        model.span(),
                        &field("models"),
                        format!(
                            "no run or curriculum {:?} (declared: {})",
                            model.get_ref(),
                            names.join(", ")
                        ),
                    );
                }
            }
            if evaluation.scenarios.is_empty() || evaluation.episodes == 0 {
                return fail(
                    evaluation.name.span(),
                    &field("scenarios"),
                    "an evaluation needs scenarios and episodes > 0".into(),
                );
            }
        }
        Ok(())
    }

    /// The preset exists and the overrides fit it.
    fn check_training(
        &self,
        source: &Source,
        training: &Training,
        owner: &str,
    ) -> Result<(), AssetError> {
        let prefix = if owner.is_empty() {
            String::new()
        } else {
            format!("{owner}: ")
        };
        let preset = training.preset.as_ref().unwrap_or(&self.preset);
        let base = TrainConfig::preset(preset.get_ref()).map_err(|_| {
            source.error(
                preset.span(),
                &format!("{prefix}preset"),
                format!(
                    "unknown preset {:?} (presets: {})",
                    preset.get_ref(),
                    PRESETS.join(", ")
                ),
            )
        })?;
        if let Some(config) = &training.config {
            base.with_overrides(config.get_ref())
                .map_err(|(field, message)| {
                    source.error(config.span(), &format!("{prefix}config.{field}"), message)
                })?;
        }
        Ok(())
    }
}

/// Names become folder names and job ids: keep them to what a shell leaves alone.
fn check_name(source: &Source, name: &Spanned<String>, field: &str) -> Result<(), AssetError> {
    let ok = !name.get_ref().is_empty()
        && name
            .get_ref()
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        && !name.get_ref().starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(source.error(
            name.span(),
            field,
            format!(
                "{:?}: use letters, digits, '-', '_' and '.' (it names folders)",
                name.get_ref()
            ),
        ))
    }
}

fn check_epsilon(
    source: &Source,
    epsilon: Option<f64>,
    span: Range<usize>,
    field: &str,
) -> Result<(), AssetError> {
    match epsilon {
        Some(e) if !(e > 0.0 && e <= 1.0) => {
            Err(source.error(span, field, format!("{e} is not in (0, 1]")))
        }
        _ => Ok(()),
    }
}
