//! `report.md` and its tables (Markdown and CSV) and curves (PNG), built only from what
//! the jobs wrote, so that `--collect` can build it from run directories made elsewhere.

mod curves;
mod evaluation;
mod facts;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::jobs::{SelectionRecord, finished_checkpoint, read_json};
use super::plan::{JobKind, Plan};
use curves::{plot_group, plot_validation};
use evaluation::{evaluation_section, stored};
use facts::RunFacts;

pub const REPORT_FILE: &str = "report.md";
const TABLES_DIR: &str = "tables";
const PLOTS_DIR: &str = "plots";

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
    let mut md = heading(plan, command_line);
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

    md += &runs_section(plan, &facts);
    md += &selections_section(plan);
    for evaluation in &plan.experiment.evaluations {
        md += &evaluation_section(plan, evaluation.name.get_ref())?;
    }
    md += &curves_section(plan, &facts)?;
    let path = out.join(REPORT_FILE);
    crate::agent::run::write_atomic(&path, md.as_bytes())?;
    Ok((path, missing.len()))
}

/// The title, the description, how to reproduce it and what a smoke version changed.
fn heading(plan: &Plan, command_line: &str) -> String {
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

    md
}

/// Every model's training: steps, episodes, scores.
fn runs_section(plan: &Plan, facts: &[Vec<RunFacts>]) -> String {
    let mut md = String::new();
    md += "## Training runs\n\n";
    md += "Training score: wins + draws / 2 over the last 100 training episodes (exploring); \
           delivered: the networks the run delivers, its last or (validated runs) the \
           best-validated ones; greedy: their final evaluation (`eval.json`).\n\n";
    let header: Vec<String> = [
        "group",
        "model",
        "scenarios",
        "env steps",
        "episodes",
        "training score",
        "delivered",
        "greedy",
    ]
    .map(String::from)
    .to_vec();
    let mut rows = Vec::new();
    for (group, facts) in plan.groups.iter().zip(facts) {
        for (model, f) in group.models.iter().zip(facts) {
            let greedy = f
                .greedy
                .iter()
                .map(|r| format!("{} {:.3}", r.scenario, r.score))
                .collect::<Vec<_>>()
                .join(", ");
            rows.push(vec![
                group.name.clone(),
                // A folder name, not a link: reports are copied away from their runs.
                format!("`{}`", plan.relative(model)),
                train_scenarios(plan, model),
                f.env_steps.map_or("–".into(), |s| s.to_string()),
                f.episodes.len().to_string(),
                score(f.training_score()),
                f.delivered(),
                if greedy.is_empty() {
                    "–".into()
                } else {
                    greedy
                },
            ]);
        }
    }
    md += &markdown_table(&header, &rows);

    md
}

/// Each curriculum selection's candidates and choices.
fn selections_section(plan: &Plan) -> String {
    let mut md = String::new();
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

    md
}

/// Each group's curves, plotted.
fn curves_section(plan: &Plan, facts: &[Vec<RunFacts>]) -> anyhow::Result<String> {
    let mut md = String::new();
    md += "\n## Training curves\n\n";
    md += "Episode reward divided by the player's units at the episode's start, averaged \
           over the last 100 episodes; one line per replicate, the best (highest final \
           value) in red. Beside it, the best replicate's share of each action function; \
           then its diagnostics: the share of steps at which the greedy action had each \
           function (a model that collapsed to the idle player shows greedy no_op near 1), \
           the share of attack clicks on an enemy pixel, and, on their own scale, the score \
           of select_army minus that of no_op in each episode's first state and the screen \
           head's Q spread.\n\n";
    for (group, facts) in plan.groups.iter().zip(facts) {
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
        if let Some(validation) = plot_validation(plan, group, facts)? {
            let _ = writeln!(md, "![validation]({})\n", plan.relative(&validation));
        }
    }
    Ok(md)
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
