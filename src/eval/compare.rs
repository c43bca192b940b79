//! Score tables beside a [`ReferenceTable`]: per cell the difference, per scenario whether
//! the best player is the same.

use std::fmt;

use serde::Serialize;

use super::EvalRow;
use super::reference::ReferenceTable;

/// One (scenario, player) present in both tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellComparison {
    pub scenario: String,
    pub player: String,
    pub reference: f64,
    pub ours: f64,
    /// ours - reference.
    pub diff: f64,
}

/// The best player(s) of one scenario, among the players present in both tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioComparison {
    pub scenario: String,
    /// Highest reference score; several when tied.
    pub best_reference: Vec<String>,
    /// Highest score of ours; several when tied.
    pub best_ours: Vec<String>,
    /// Both name the same player(s).
    pub matches: bool,
}

/// Our score table against a reference table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub file: String,
    /// Cells present in both, in the order of our rows.
    pub cells: Vec<CellComparison>,
    /// Scenarios with at least two players present in both (a best player to choose),
    /// in the order of our rows.
    pub scenarios: Vec<ScenarioComparison>,
}

impl Comparison {
    /// Compares `rows` with `reference`; cells missing in either are left out.
    pub fn new(rows: &[EvalRow], reference: &ReferenceTable) -> Comparison {
        let mut cells: Vec<CellComparison> = Vec::new();
        for row in rows {
            let Some(r) = reference.score(&row.scenario, &row.player) else {
                continue;
            };
            if cells
                .iter()
                .any(|c| c.scenario == row.scenario && c.player == row.player)
            {
                continue;
            }
            cells.push(CellComparison {
                scenario: row.scenario.clone(),
                player: row.player.clone(),
                reference: r,
                ours: row.score,
                diff: row.score - r,
            });
        }
        let mut order: Vec<&str> = Vec::new();
        for c in &cells {
            if !order.contains(&c.scenario.as_str()) {
                order.push(&c.scenario);
            }
        }
        let scenarios = order
            .into_iter()
            .filter_map(|s| {
                let here: Vec<&CellComparison> = cells.iter().filter(|c| c.scenario == s).collect();
                if here.len() < 2 {
                    return None;
                }
                let best = |score: fn(&CellComparison) -> f64| -> Vec<String> {
                    let top = here
                        .iter()
                        .map(|c| score(c))
                        .fold(f64::NEG_INFINITY, f64::max);
                    here.iter()
                        .filter(|c| score(c) == top)
                        .map(|c| c.player.clone())
                        .collect()
                };
                let best_reference = best(|c| c.reference);
                let best_ours = best(|c| c.ours);
                Some(ScenarioComparison {
                    scenario: s.to_string(),
                    matches: best_reference == best_ours,
                    best_reference,
                    best_ours,
                })
            })
            .collect();
        Comparison {
            file: reference.file.clone(),
            cells,
            scenarios,
        }
    }

    /// Mean |ours - reference| over the cells present in both (none: no cells).
    pub fn mean_absolute_difference(&self) -> Option<f64> {
        if self.cells.is_empty() {
            return None;
        }
        Some(self.cells.iter().map(|c| c.diff.abs()).sum::<f64>() / self.cells.len() as f64)
    }

    /// How many of [`Comparison::scenarios`] have the same best player in both.
    pub fn matching_scenarios(&self) -> usize {
        self.scenarios.iter().filter(|s| s.matches).count()
    }

    /// The cell of `scenario` and `player`, if present in both.
    pub fn cell(&self, scenario: &str, player: &str) -> Option<&CellComparison> {
        self.cells
            .iter()
            .find(|c| c.scenario == scenario && c.player == player)
    }
}

impl fmt::Display for Comparison {
    /// Markdown: the cells, the best player per scenario, then a summary line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "| scenario | player | reference | ours | diff |")?;
        writeln!(f, "|---|---|---|---|---|")?;
        for c in &self.cells {
            writeln!(
                f,
                "| {} | {} | {:.3} | {:.3} | {:+.3} |",
                c.scenario, c.player, c.reference, c.ours, c.diff
            )?;
        }
        writeln!(f)?;
        writeln!(f, "| scenario | best (reference) | best (ours) | match |")?;
        writeln!(f, "|---|---|---|---|")?;
        for s in &self.scenarios {
            writeln!(
                f,
                "| {} | {} | {} | {} |",
                s.scenario,
                s.best_reference.join(" = "),
                s.best_ours.join(" = "),
                if s.matches { "yes" } else { "no" }
            )?;
        }
        writeln!(f)?;
        let mean = match self.mean_absolute_difference() {
            Some(m) => format!("{m:.3}"),
            None => "-".to_string(),
        };
        writeln!(
            f,
            "mean absolute difference over {} cells: {mean}; best player matches in {} of {} scenarios",
            self.cells.len(),
            self.matching_scenarios(),
            self.scenarios.len()
        )
    }
}

/// An [`EvalRow`] with its reference score and ours - reference, for `eval --json`
/// with a reference table (both null where the table has no score for the cell).
#[derive(Debug, Clone, Serialize)]
pub struct ComparedRow<'a> {
    #[serde(flatten)]
    pub row: &'a EvalRow,
    pub reference: Option<f64>,
    pub diff: Option<f64>,
}

/// `rows`, each with its reference score and difference.
pub fn compared_rows<'a>(rows: &'a [EvalRow], reference: &ReferenceTable) -> Vec<ComparedRow<'a>> {
    rows.iter()
        .map(|row| {
            let r = reference.score(&row.scenario, &row.player);
            ComparedRow {
                row,
                reference: r,
                diff: r.map(|r| row.score - r),
            }
        })
        .collect()
}
