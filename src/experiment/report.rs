//! `report.md` and its tables (Markdown and CSV) and curves (PNG), built only from what
//! the jobs wrote, so that `--collect` can build it from run directories made elsewhere.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Deserialize;

use super::jobs::{SelectionRecord, finished_checkpoint, read_json, subject_dir};
use super::plan::{Group, JobKind, Plan, Subject, scenario_label};
use super::plots::{Line, line_chart};
use crate::agent::run::{EVAL_FILE, METRICS_FILE};
use crate::eval::EvalRow;
use crate::sim::Outcome;

pub const REPORT_FILE: &str = "report.md";
const TABLES_DIR: &str = "tables";
const PLOTS_DIR: &str = "plots";
/// Episodes in the moving average of the training curves (and the training score).
const WINDOW: usize = 100;

/// The columns of `metrics.csv` the report reads.
#[derive(Debug, Clone, Deserialize)]
struct Episode {
    env_step: u64,
    reward: f64,
    outcome: Outcome,
    units: u32,
    no_op: f64,
    select_rect: f64,
    select_army: f64,
    attack_screen: f64,
    move_screen: f64,
    /// Diagnostics; absent from the metrics of runs made before they existed.
    #[serde(default)]
    attack_on_enemy: Option<f64>,
    #[serde(default)]
    select_army_gap: Option<f64>,
    #[serde(default)]
    screen_spread: Option<f64>,
    #[serde(default)]
    greedy_no_op: Option<f64>,
    #[serde(default)]
    greedy_select_rect: Option<f64>,
    #[serde(default)]
    greedy_select_army: Option<f64>,
    #[serde(default)]
    greedy_attack_screen: Option<f64>,
    #[serde(default)]
    greedy_move_screen: Option<f64>,
}

fn read_metrics(dir: &Path) -> anyhow::Result<Vec<Episode>> {
    let path = dir.join(METRICS_FILE);
    let mut reader =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    reader
        .deserialize()
        .collect::<Result<Vec<Episode>, _>>()
        .with_context(|| format!("{}: malformed", path.display()))
}

/// Trailing means over up to `WINDOW` episodes, at each episode's env step.
fn smoothed(episodes: &[Episode], value: impl Fn(&Episode) -> f64) -> Vec<(f64, f64)> {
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
struct RunFacts {
    episodes: Vec<Episode>,
    env_steps: Option<u64>,
    greedy: Vec<EvalRow>,
}

impl RunFacts {
    fn read(dir: &Path) -> Self {
        Self {
            episodes: read_metrics(dir).unwrap_or_default(),
            env_steps: finished_checkpoint(dir).map(|c| c.env_steps),
            greedy: read_json(&dir.join(EVAL_FILE)).unwrap_or_default(),
        }
    }

    fn training_score(&self) -> Option<f64> {
        let last = &self.episodes[self.episodes.len().saturating_sub(WINDOW)..];
        (!last.is_empty())
            .then(|| last.iter().map(|e| e.outcome.score()).sum::<f64>() / last.len() as f64)
    }

    fn final_reward(&self) -> Option<f64> {
        smoothed(&self.episodes, |e| e.reward / e.units.max(1) as f64)
            .last()
            .map(|p| p.1)
    }
}

fn score(value: Option<f64>) -> String {
    value.map_or("–".into(), |v| format!("{v:.3}"))
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

fn max(values: &[f64]) -> Option<f64> {
    values.iter().copied().reduce(f64::max)
}

fn file_name(group: &str) -> String {
    group.replace('/', "--")
}

fn markdown_table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut out = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for row in rows {
        out += &format!("| {} |\n", row.join(" | "));
    }
    out
}

fn write_csv(path: &Path, header: &[String], rows: &[Vec<String>]) -> anyhow::Result<()> {
    let mut writer =
        csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    writer.write_record(header)?;
    for row in rows {
        writer.write_record(row)?;
    }
    writer.flush()?;
    Ok(())
}

/// Writes `report.md` with its tables and plots; returns its path and how many jobs are
/// not done yet.
pub fn write_report(plan: &Plan, command_line: &str) -> anyhow::Result<(PathBuf, usize)> {
    let out = &plan.out;
    std::fs::create_dir_all(out.join(TABLES_DIR))?;
    std::fs::create_dir_all(out.join(PLOTS_DIR))?;
    let experiment = &plan.experiment;
    let mut md = format!("# Experiment `{}`\n\n", experiment.name.get_ref());
    if !experiment.description.trim().is_empty() {
        md += &format!("{}\n\n", experiment.description.trim());
    }
    let o = &plan.overrides;
    let _ = writeln!(
        md,
        "From `{}`; reproduce with `{command_line}`.",
        plan.file.display()
    );
    let mut changes = Vec::new();
    if let Some(p) = &o.preset {
        changes.push(format!("every preset replaced by `{p}`"));
    }
    if let Some(s) = o.steps_scale {
        changes.push(format!("steps x {s}"));
    }
    if let Some(e) = o.episodes {
        changes.push(format!("{e} episodes per evaluation and selection"));
    }
    if !changes.is_empty() {
        let _ = writeln!(md, "Smoke version: {}.", changes.join(", "));
    }

    let facts: Vec<Vec<RunFacts>> = plan
        .groups
        .iter()
        .map(|g| g.models.iter().map(|m| RunFacts::read(m)).collect())
        .collect();
    let missing: Vec<&str> = plan
        .jobs
        .iter()
        .enumerate()
        .filter(|(i, _)| !job_recorded(plan, *i))
        .map(|(_, j)| j.id.as_str())
        .collect();
    if missing.is_empty() {
        let _ = writeln!(md, "\nAll {} jobs are done.\n", plan.jobs.len());
    } else {
        let _ = writeln!(
            md,
            "\n**{} of {} jobs are not done**: {}. Their cells show –.\n",
            missing.len(),
            plan.jobs.len(),
            missing.join(", ")
        );
    }

    md += "## Training runs\n\n";
    md += "Training score: wins + draws / 2 over the last 100 training episodes (exploring); \
           greedy: the run's own final evaluation (`eval.json`).\n\n";
    let header: Vec<String> = [
        "group",
        "model",
        "scenarios",
        "env steps",
        "episodes",
        "training score",
        "greedy",
    ]
    .map(String::from)
    .to_vec();
    let mut rows = Vec::new();
    for (group, facts) in plan.groups.iter().zip(&facts) {
        for (model, f) in group.models.iter().zip(facts) {
            let greedy = f
                .greedy
                .iter()
                .map(|r| format!("{} {:.3}", r.scenario, r.score))
                .collect::<Vec<_>>()
                .join(", ");
            rows.push(vec![
                group.name.clone(),
                format!("[{0}]({0})", plan.relative(model)),
                train_scenarios(plan, model),
                f.env_steps.map_or("–".into(), |s| s.to_string()),
                f.episodes.len().to_string(),
                score(f.training_score()),
                if greedy.is_empty() {
                    "–".into()
                } else {
                    greedy
                },
            ]);
        }
    }
    md += &markdown_table(&header, &rows);

    let selections: Vec<_> = plan
        .jobs
        .iter()
        .filter_map(|j| match &j.kind {
            JobKind::Select(s) => Some((j, s)),
            _ => None,
        })
        .collect();
    if !selections.is_empty() {
        md += "\n## Curriculum selections\n\n";
        for (job, select) in selections {
            let _ = writeln!(
                md,
                "### `{}`: rule `{}`, scored on {} ({} greedy episodes each)\n",
                job.id,
                select.rule.name(),
                select.scenarios.join(", "),
                select.episodes
            );
            match read_json::<SelectionRecord>(&select.file) {
                Ok(record) => {
                    let header = ["candidate", "score", "continues in slots"]
                        .map(String::from)
                        .to_vec();
                    let rows: Vec<Vec<String>> = record
                        .candidates
                        .iter()
                        .map(|(model, s)| {
                            let slots: Vec<String> = record
                                .chosen
                                .iter()
                                .enumerate()
                                .filter(|(_, c)| *c == model)
                                .map(|(i, _)| i.to_string())
                                .collect();
                            vec![
                                plan.relative(model),
                                format!("{s:.3}"),
                                if slots.is_empty() {
                                    "–".into()
                                } else {
                                    slots.join(", ")
                                },
                            ]
                        })
                        .collect();
                    md += &markdown_table(&header, &rows);
                    md += "\n";
                }
                Err(_) => md += "Not run yet.\n\n",
            }
        }
    }

    for evaluation in &experiment.evaluations {
        md += &evaluation_section(plan, evaluation.name.get_ref())?;
    }

    md += "\n## Training curves\n\n";
    md += "Episode reward divided by the player's units at the episode's start, averaged \
           over the last 100 episodes; one line per replicate, the best (highest final \
           value) in red. Beside it, the best replicate's share of each action function; \
           then its diagnostics: the share of steps at which the greedy action had each \
           function (a model that collapsed to the idle player shows greedy no_op near 1), \
           the share of attack clicks on an enemy pixel, and, on their own scale, the score \
           of select_army minus that of no_op in each episode's first state and the screen \
           head's Q spread.\n\n";
    for (group, facts) in plan.groups.iter().zip(&facts) {
        if facts.iter().all(|f| f.episodes.is_empty()) {
            continue;
        }
        let [reward, functions, greedy, values] = plot_group(plan, group, facts)?;
        let _ = writeln!(
            md,
            "### {}\n\n![reward]({}) ![functions]({})\n![greedy]({}) ![values]({})\n",
            group.name,
            plan.relative(&reward),
            plan.relative(&functions),
            plan.relative(&greedy),
            plan.relative(&values)
        );
    }
    let path = out.join(REPORT_FILE);
    crate::agent::run::write_atomic(&path, md.as_bytes())?;
    Ok((path, missing.len()))
}

fn train_scenarios(plan: &Plan, model: &Path) -> String {
    plan.jobs
        .iter()
        .find_map(|j| match &j.kind {
            JobKind::Train(t) if t.dir == model => Some(t.scenarios.join(", ")),
            _ => None,
        })
        .unwrap_or_default()
}

/// Whether a job's output is there (without loading scenarios: the report reads files only).
fn job_recorded(plan: &Plan, index: usize) -> bool {
    match &plan.jobs[index].kind {
        JobKind::Train(t) => finished_checkpoint(&t.dir).is_some(),
        JobKind::Select(s) => s.file.exists(),
        JobKind::Evaluate(e) => e
            .scenarios
            .iter()
            .all(|s| stored(plan, &e.subject, s, e.episodes, e.seed).is_some()),
    }
}

fn stored(
    plan: &Plan,
    subject: &Subject,
    scenario: &str,
    episodes: u32,
    seed: u64,
) -> Option<EvalRow> {
    let dir = subject_dir(&plan.out, subject);
    // The same check as the jobs': a score of an older checkpoint does not count.
    plan.cached(&dir, subject, scenario, episodes, seed)
        .map(|r| r.row)
}

fn evaluation_section(plan: &Plan, name: &str) -> anyhow::Result<String> {
    let jobs: Vec<_> = plan
        .jobs
        .iter()
        .filter_map(|j| match &j.kind {
            JobKind::Evaluate(e) if e.evaluation == name => Some(e),
            _ => None,
        })
        .collect();
    let Some(first) = jobs.first() else {
        return Ok(String::new());
    };
    let (scenarios, episodes, seed) = (&first.scenarios, first.episodes, first.seed);
    let labels: Vec<String> = scenarios.iter().map(|s| scenario_label(s)).collect();
    let cell =
        |subject: &Subject, s: &str| stored(plan, subject, s, episodes, seed).map(|r| r.score);
    let mut md = format!(
        "\n## Evaluation `{name}`\n\n{episodes} greedy episodes per model and scenario (seed {seed}); \
         score = (wins + draws / 2) / episodes.\n\n"
    );

    // Per replicate, scripted players below.
    let mut header = vec!["model".to_string()];
    header.extend(labels.iter().cloned());
    let mut rows = Vec::new();
    let mut groups: Vec<&Group> = Vec::new();
    for job in &jobs {
        let label = match &job.subject {
            Subject::Model(dir) => {
                if let Some(g) = plan.groups.iter().find(|g| g.models.contains(dir))
                    && !groups.iter().any(|x| x.name == g.name)
                {
                    groups.push(g);
                }
                plan.relative(dir)
            }
            Subject::Scripted(player) => format!("*{}* (scripted)", player.name()),
        };
        let mut row = vec![label];
        row.extend(scenarios.iter().map(|s| score(cell(&job.subject, s))));
        rows.push(row);
    }
    // Models first, then the scripted players, as the literature's tables have them.
    rows.sort_by_key(|r| r[0].starts_with('*'));
    md += "### Scores per replicate\n\n";
    md += &markdown_table(&header, &rows);
    let replicates_csv = plan
        .out
        .join(TABLES_DIR)
        .join(format!("{name}-replicates.csv"));
    write_csv(&replicates_csv, &header, &rows)?;

    // Mean and max over replicates, per group.
    let mut header = vec!["group".to_string(), "replicates".to_string()];
    for l in &labels {
        header.push(format!("{l} mean"));
        header.push(format!("{l} max"));
    }
    let mut rows = Vec::new();
    let mut compare = Vec::new();
    for group in &groups {
        let mut row = vec![group.name.clone(), group.models.len().to_string()];
        for s in scenarios {
            let values: Vec<f64> = group
                .models
                .iter()
                .filter_map(|m| cell(&Subject::Model(m.clone()), s))
                .collect();
            row.push(score(mean(&values)));
            row.push(score(max(&values)));
        }
        rows.push(row);
        // Each replicate's mean over the scenarios, for the comparison of variants.
        let per_model: Vec<(String, f64)> = group
            .models
            .iter()
            .filter_map(|m| {
                let values: Vec<f64> = scenarios
                    .iter()
                    .filter_map(|s| cell(&Subject::Model(m.clone()), s))
                    .collect();
                (values.len() == scenarios.len())
                    .then(|| (plan.relative(m), mean(&values).unwrap_or(0.0)))
            })
            .collect();
        let values: Vec<f64> = per_model.iter().map(|p| p.1).collect();
        let best = per_model.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        compare.push(vec![
            group.name.clone(),
            per_model.len().to_string(),
            score(mean(&values)),
            score(max(&values)),
            best.map_or("–".into(), |b| b.0.clone()),
        ]);
    }
    for job in &jobs {
        if let Subject::Scripted(player) = &job.subject {
            let mut row = vec![format!("*{}* (scripted)", player.name()), "–".into()];
            for s in scenarios {
                let v = score(cell(&job.subject, s));
                row.push(v.clone());
                row.push(v);
            }
            rows.push(row);
        }
    }
    md += "\n### Mean and max over replicates\n\n";
    md += &markdown_table(&header, &rows);
    let aggregate_csv = plan
        .out
        .join(TABLES_DIR)
        .join(format!("{name}-aggregate.csv"));
    write_csv(&aggregate_csv, &header, &rows)?;
    if groups.len() > 1 {
        md += "\n### Variants compared\n\nEach replicate's score averaged over the scenarios; \
               average and best over replicates.\n\n";
        let header = ["variant", "replicates", "average", "best", "best replicate"]
            .map(String::from)
            .to_vec();
        md += &markdown_table(&header, &compare);
    }
    let _ = writeln!(
        md,
        "\nCSV: [{0}]({0}), [{1}]({1})",
        plan.relative(&replicates_csv),
        plan.relative(&aggregate_csv)
    );
    Ok(md)
}

/// Trailing means of a diagnostic over the episodes that have it.
fn smoothed_where(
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

/// The reward curves of a group's replicates; the best one's action-function shares,
/// greedy shares and value diagnostics.
fn plot_group(plan: &Plan, group: &Group, facts: &[RunFacts]) -> anyhow::Result<[PathBuf; 4]> {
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
