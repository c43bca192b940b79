//! Reference score tables (published StarCraft II scores of the same players, say), read
//! from CSV: a `scenario` column and one column per player, matched to our player names
//! case-insensitively (`na` is `NA`); lines starting with `#` are comments, an empty cell
//! means no reference for that cell, and scores lie in [0, 1]. Errors name the file, line
//! and column.

use std::collections::HashSet;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};

/// A reference score table: scenarios (rows) by players (columns).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceTable {
    /// The file it came from, as named in messages.
    pub file: String,
    /// Player columns, as written in the file (without `scenario`).
    pub players: Vec<String>,
    /// One row per scenario, a score or none per player column.
    pub rows: Vec<ReferenceRow>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceRow {
    pub scenario: String,
    /// The line of the file it was read from.
    pub line: u64,
    /// One entry per [`ReferenceTable::players`] column.
    pub scores: Vec<Option<f64>>,
}

impl ReferenceTable {
    /// Reads and checks a reference file.
    pub fn load(path: &Path) -> Result<ReferenceTable> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read reference table {}", path.display()))?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// Parses reference CSV `text`; `file_name` names it in errors
    /// (`FILE:LINE: column `ra`: "abc" is not a number`).
    pub fn parse(file_name: &str, text: &str) -> Result<ReferenceTable> {
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .flexible(true)
            .has_headers(false)
            .from_reader(text.as_bytes());
        let mut records = reader.records();
        let Some(header) = records.next() else {
            bail!(
                "{file_name}:{}: no header line (the file is empty or only comments); \
                 expected e.g. `scenario,na,r,ra,awn`",
                text.lines().count() + 1
            );
        };
        let header = header.with_context(|| format!("{file_name}: not readable as CSV"))?;
        let header_line = record_line(text, &header);
        let at = |line: u64| format!("{file_name}:{line}");

        let mut scenario_column = None;
        let mut players = Vec::new();
        let mut columns = Vec::new(); // header index -> player index (None: scenario)
        let mut seen = HashSet::new();
        for (i, name) in header.iter().enumerate() {
            if name.is_empty() {
                bail!("{}: column {} has no name", at(header_line), i + 1);
            }
            if !seen.insert(name.to_lowercase()) {
                bail!(
                    "{}: column `{name}` appears twice (names match case-insensitively)",
                    at(header_line)
                );
            }
            if name.eq_ignore_ascii_case("scenario") {
                scenario_column = Some(i);
                columns.push(None);
            } else {
                columns.push(Some(players.len()));
                players.push(name.to_string());
            }
        }
        let Some(scenario_column) = scenario_column else {
            bail!(
                "{}: no `scenario` column (the header has {})",
                at(header_line),
                quoted_list(header.iter())
            );
        };
        if players.is_empty() {
            bail!("{}: no player columns beside `scenario`", at(header_line));
        }

        let mut rows: Vec<ReferenceRow> = Vec::new();
        for record in records {
            let record = record.with_context(|| format!("{file_name}: not readable as CSV"))?;
            let line = record_line(text, &record);
            if record.len() != header.len() {
                bail!(
                    "{}: {} field(s), the header has {}",
                    at(line),
                    record.len(),
                    header.len()
                );
            }
            let scenario = record[scenario_column].to_string();
            if scenario.is_empty() {
                bail!("{}: column `scenario` is empty", at(line));
            }
            if let Some(first) = rows.iter().find(|r| r.scenario == scenario) {
                bail!(
                    "{}: scenario `{scenario}` again (first on line {})",
                    at(line),
                    first.line
                );
            }
            let mut scores = vec![None; players.len()];
            for (i, cell) in record.iter().enumerate() {
                let Some(p) = columns[i] else { continue };
                if cell.is_empty() {
                    continue;
                }
                let column = &players[p];
                let value: f64 = cell.parse().map_err(|_| {
                    anyhow!("{}: column `{column}`: {cell:?} is not a number", at(line))
                })?;
                if !(0.0..=1.0).contains(&value) {
                    bail!(
                        "{}: column `{column}`: {cell} is not a score in [0, 1]",
                        at(line)
                    );
                }
                scores[p] = Some(value);
            }
            rows.push(ReferenceRow {
                scenario,
                line,
                scores,
            });
        }
        if rows.is_empty() {
            bail!(
                "{}: a header but no scenario rows",
                at(text.lines().count() as u64 + 1)
            );
        }
        Ok(ReferenceTable {
            file: file_name.to_string(),
            players,
            rows,
        })
    }

    /// The reference score of `player` (case-insensitively) on `scenario`, if any.
    pub fn score(&self, scenario: &str, player: &str) -> Option<f64> {
        let column = self.column(player)?;
        self.rows
            .iter()
            .find(|r| r.scenario == scenario)
            .and_then(|r| r.scores[column])
    }

    fn column(&self, player: &str) -> Option<usize> {
        self.players
            .iter()
            .position(|p| p.to_lowercase() == player.to_lowercase())
    }

    /// Fails, naming the file, unless the table holds a score for at least one of the
    /// evaluated scenarios with one of the evaluated players: checked before playing.
    pub fn check_covers(&self, scenarios: &[String], players: &[String]) -> Result<()> {
        let covered = scenarios
            .iter()
            .any(|s| players.iter().any(|p| self.score(s, p).is_some()));
        if covered {
            return Ok(());
        }
        let rows_match = scenarios
            .iter()
            .any(|s| self.rows.iter().any(|r| &r.scenario == s));
        let columns_match = players.iter().any(|p| self.column(p).is_some());
        let why = if rows_match && columns_match {
            " (the cells they share are empty)"
        } else {
            ""
        };
        bail!(
            "nothing to compare: {} has scenarios {} and players {}; evaluated scenarios {} \
             with players {}{why}",
            self.file,
            list(self.rows.iter().map(|r| r.scenario.as_str())),
            list(self.players.iter().map(String::as_str)),
            list(scenarios.iter().map(String::as_str)),
            list(players.iter().map(String::as_str)),
        )
    }
}

/// The line a record starts on. The csv crate's position is where reading began, i.e.
/// just after the previous record, so comment and blank lines before it are skipped here.
fn record_line(text: &str, record: &csv::StringRecord) -> u64 {
    let start = record.position().map_or(0, |p| p.byte() as usize);
    let start = start.min(text.len());
    let mut line = 1 + text.as_bytes()[..start]
        .iter()
        .filter(|&&b| b == b'\n')
        .count() as u64;
    for l in text[start..].split('\n') {
        let l = l.strip_suffix('\r').unwrap_or(l);
        if l.is_empty() || l.starts_with('#') {
            line += 1;
        } else {
            break;
        }
    }
    line
}

fn list<'a>(items: impl Iterator<Item = &'a str>) -> String {
    let items: Vec<&str> = items.collect();
    if items.is_empty() {
        "(none)".to_string()
    } else {
        items.join(", ")
    }
}

fn quoted_list<'a>(items: impl Iterator<Item = &'a str>) -> String {
    let quoted: Vec<String> = items.map(|s| format!("`{s}`")).collect();
    list(quoted.iter().map(String::as_str))
}
