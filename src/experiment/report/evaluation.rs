//! The evaluation sections: each model and scripted player beside the others.

use std::fmt::Write as _;

use super::super::jobs::subject_dir;
use super::super::plan::{Group, JobKind, Plan, Subject, scenario_label};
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
        // The replicates the means are over: those scored so far.
        let scored = group
            .models
            .iter()
            .filter(|m| {
                scenarios
                    .iter()
                    .any(|s| cell(&Subject::Model((*m).clone()), s).is_some())
            })
            .count();
        let total = group.models.len();
        let replicates = if scored == total {
            total.to_string()
        } else {
            format!("{scored} of {total}")
        };
        let mut row = vec![group.name.clone(), replicates];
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
