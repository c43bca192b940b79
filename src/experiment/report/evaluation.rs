//! The evaluation sections: each model and scripted player beside the others.

use std::fmt::Write as _;

use super::super::jobs::subject_dir;
use super::super::plan::{EvaluateJob, Group, JobKind, Plan, Subject, scenario_label};
use super::*;
use crate::eval::EvalRow;

pub(super) fn stored(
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

pub(super) fn evaluation_section(plan: &Plan, name: &str) -> anyhow::Result<String> {
    let jobs: Vec<&EvaluateJob> = plan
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
    let (episodes, seed) = (first.episodes, first.seed);
    let table = Cells {
        plan,
        scenarios: &first.scenarios,
        episodes,
        seed,
    };
    let mut md = format!(
        "\n## Evaluation `{name}`\n\n{episodes} greedy episodes per model and scenario (seed {seed}); \
         score = (wins + draws / 2) / episodes.\n\n"
    );
    let (header, rows, groups) = table.per_replicate(&jobs, |r| Some(r.score));
    md += "### Scores per replicate\n\n";
    md += &markdown_table(&header, &rows);
    let tables = plan.out.join(TABLES_DIR);
    let replicates_csv = tables.join(format!("{name}-replicates.csv"));
    write_csv(&replicates_csv, &header, &rows)?;
    let (header, clicks, _) = table.per_replicate(&jobs, EvalRow::attack_on_enemy);
    md += "\n### Attack clicks on an enemy per replicate\n\n\
           The share of the same episodes' attack_screen clicks on a pixel showing an enemy \
           (– where a player made none, or its score was stored before clicks were counted).\n\n";
    md += &markdown_table(&header, &clicks);
    let clicks_csv = tables.join(format!("{name}-attack-on-enemy.csv"));
    write_csv(&clicks_csv, &header, &clicks)?;

    let (header, rows, compare) = table.aggregate(&groups, &jobs);
    md += "\n### Mean and max over replicates\n\n";
    md += &markdown_table(&header, &rows);
    let aggregate_csv = tables.join(format!("{name}-aggregate.csv"));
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
        "\nCSV: [{0}]({0}), [{1}]({1}), [{2}]({2})",
        plan.relative(&replicates_csv),
        plan.relative(&clicks_csv),
        plan.relative(&aggregate_csv)
    );
    Ok(md)
}

/// One evaluation's stored scores.
struct Cells<'a> {
    plan: &'a Plan,
    scenarios: &'a [String],
    episodes: u32,
    seed: u64,
}

type Rows = Vec<Vec<String>>;

/// What a table shows of a stored score row.
type Reader = fn(&EvalRow) -> Option<f64>;

impl<'a> Cells<'a> {
    fn score(&self, subject: &Subject, scenario: &str) -> Option<f64> {
        self.value(subject, scenario, |r| Some(r.score))
    }

    fn value(&self, subject: &Subject, scenario: &str, read: Reader) -> Option<f64> {
        stored(self.plan, subject, scenario, self.episodes, self.seed).and_then(|r| read(&r))
    }

    fn model_score(&self, model: &Path, scenario: &str) -> Option<f64> {
        self.score(&Subject::Model(model.to_path_buf()), scenario)
    }

    /// One row per model, then the scripted players (as the literature's tables have
    /// them); with the groups the models belong to.
    fn per_replicate(
        &self,
        jobs: &[&EvaluateJob],
        read: Reader,
    ) -> (Vec<String>, Rows, Vec<&'a Group>) {
        let mut header = vec!["model".to_string()];
        header.extend(self.scenarios.iter().map(|s| scenario_label(s)));
        let mut rows = Vec::new();
        let mut groups: Vec<&Group> = Vec::new();
        for job in jobs {
            let label = match &job.subject {
                Subject::Model(dir) => {
                    if let Some(g) = self.plan.groups.iter().find(|g| g.models.contains(dir))
                        && !groups.iter().any(|x| x.name == g.name)
                    {
                        groups.push(g);
                    }
                    self.plan.relative(dir)
                }
                Subject::Scripted(player) => format!("*{}* (scripted)", player.name()),
            };
            let mut row = vec![label];
            row.extend(
                self.scenarios
                    .iter()
                    .map(|s| score(self.value(&job.subject, s, read))),
            );
            rows.push(row);
        }
        rows.sort_by_key(|r| r[0].starts_with('*'));
        (header, rows, groups)
    }

    /// Mean and max over each group's replicates, the scripted players below; and each
    /// group's replicates averaged over the scenarios, for the comparison of variants.
    fn aggregate(&self, groups: &[&Group], jobs: &[&EvaluateJob]) -> (Vec<String>, Rows, Rows) {
        let mut header = vec!["group".to_string(), "replicates".to_string()];
        for s in self.scenarios {
            let label = scenario_label(s);
            header.push(format!("{label} mean"));
            header.push(format!("{label} max"));
        }
        let mut rows = Vec::new();
        let mut compare = Vec::new();
        for group in groups {
            rows.push(self.group_row(group));
            compare.push(self.variant_row(group));
        }
        for job in jobs {
            if let Subject::Scripted(player) = &job.subject {
                let mut row = vec![format!("*{}* (scripted)", player.name()), "–".into()];
                for s in self.scenarios {
                    let v = score(self.score(&job.subject, s));
                    row.push(v.clone());
                    row.push(v);
                }
                rows.push(row);
            }
        }
        (header, rows, compare)
    }

    /// A group's mean and max per scenario over the replicates scored so far.
    fn group_row(&self, group: &Group) -> Vec<String> {
        let scored = (group.models.iter())
            .filter(|m| {
                self.scenarios
                    .iter()
                    .any(|s| self.model_score(m, s).is_some())
            })
            .count();
        let total = group.models.len();
        let replicates = if scored == total {
            total.to_string()
        } else {
            format!("{scored} of {total}")
        };
        let mut row = vec![group.name.clone(), replicates];
        for s in self.scenarios {
            let values: Vec<f64> = (group.models.iter())
                .filter_map(|m| self.model_score(m, s))
                .collect();
            row.push(score(mean(&values)));
            row.push(score(max(&values)));
        }
        row
    }

    /// A group's replicates, each averaged over the scenarios (those scored on all).
    fn variant_row(&self, group: &Group) -> Vec<String> {
        let per_model: Vec<(String, f64)> = (group.models.iter())
            .filter_map(|m| {
                let values: Vec<f64> = (self.scenarios.iter())
                    .filter_map(|s| self.model_score(m, s))
                    .collect();
                (values.len() == self.scenarios.len())
                    .then(|| (self.plan.relative(m), mean(&values).unwrap_or(0.0)))
            })
            .collect();
        let values: Vec<f64> = per_model.iter().map(|p| p.1).collect();
        let best = per_model.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        vec![
            group.name.clone(),
            per_model.len().to_string(),
            score(mean(&values)),
            score(max(&values)),
            best.map_or("–".into(), |b| b.0.clone()),
        ]
    }
}
