//! `eval` end to end (`--compare`: reference tables, their errors, the comparison; `--screen-size`).

use std::path::PathBuf;

mod common;

use common::run_binary;

use skirmish::eval::{Comparison, EvalRow, ReferenceTable};

fn row(scenario: &str, player: &str, score: f64) -> EvalRow {
    let episodes = 1000;
    let wins = (score * episodes as f64).round() as u32;
    EvalRow {
        scenario: scenario.to_string(),
        player: player.to_string(),
        episodes,
        wins,
        draws: 0,
        losses: episodes - wins,
        score,
        attack_clicks: 0,
        attack_clicks_on_enemy: 0,
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

const REFERENCE: &str = "\
# a comment
scenario,na,RA,awn,zz

4m,0.2,0.5,0.9,0.1
8m,0.1,0.6,,0.3
# another comment
16m,0.0,0.4,0.1,
";

#[test]
fn a_comparison_gives_cells_best_players_and_the_mean_difference() {
    let reference = ReferenceTable::parse("ref.csv", REFERENCE).unwrap();
    assert_eq!(reference.players, ["na", "RA", "awn", "zz"]);
    assert_eq!(
        reference.rows.iter().map(|r| r.line).collect::<Vec<_>>(),
        [4, 5, 7]
    );
    assert_eq!(reference.score("4m", "NA"), Some(0.2));
    assert_eq!(reference.score("4m", "ra"), Some(0.5));
    assert_eq!(reference.score("8m", "AWN"), None);
    assert_eq!(reference.score("32m", "NA"), None);

    let rows = [
        // 4m: AWN best in both.
        row("4m", "NA", 0.25),
        row("4m", "RA", 0.5),
        row("4m", "AWN", 0.75),
        row("4m", "R", 0.0), // no column: skipped
        // 8m: the reference's AWN is empty, so NA against RA: RA (0.6) there, NA here.
        row("8m", "NA", 0.7),
        row("8m", "RA", 0.3),
        row("8m", "AWN", 0.9), // empty cell: skipped
        // 16m: one player only, no best player to choose.
        row("16m", "NA", 0.1),
        // 32m: no row in the reference.
        row("32m", "NA", 0.5),
    ];
    let comparison = Comparison::new(&rows, &reference);
    let cells: Vec<(&str, &str)> = comparison
        .cells
        .iter()
        .map(|c| (c.scenario.as_str(), c.player.as_str()))
        .collect();
    assert_eq!(
        cells,
        [
            ("4m", "NA"),
            ("4m", "RA"),
            ("4m", "AWN"),
            ("8m", "NA"),
            ("8m", "RA"),
            ("16m", "NA")
        ]
    );
    let c = comparison.cell("4m", "NA").unwrap();
    assert!(close(c.reference, 0.2) && close(c.ours, 0.25) && close(c.diff, 0.05));
    assert!(close(comparison.cell("4m", "AWN").unwrap().diff, -0.15));
    assert!(close(comparison.cell("8m", "RA").unwrap().diff, -0.3));
    assert!(comparison.cell("8m", "AWN").is_none());
    assert!(comparison.cell("32m", "NA").is_none());

    assert_eq!(comparison.scenarios.len(), 2);
    let s4 = &comparison.scenarios[0];
    assert_eq!(s4.scenario, "4m");
    assert_eq!(
        (s4.best_reference.clone(), s4.best_ours.clone()),
        (vec!["AWN".into()], vec!["AWN".into()])
    );
    assert!(s4.matches);
    let s8 = &comparison.scenarios[1];
    assert_eq!(s8.scenario, "8m");
    assert_eq!(s8.best_reference, ["RA"]);
    assert_eq!(s8.best_ours, ["NA"]);
    assert!(!s8.matches);
    assert_eq!(comparison.matching_scenarios(), 1);

    // |0.05| + 0 + |-0.15| + |0.6| + |-0.3| + |0.1| over 6 cells.
    let mean = comparison.mean_absolute_difference().unwrap();
    assert!(close(mean, 1.2 / 6.0), "{mean}");

    let text = comparison.to_string();
    assert!(
        text.contains("| scenario | player | reference | ours | diff |"),
        "{text}"
    );
    assert!(
        text.contains("| 4m | NA | 0.200 | 0.250 | +0.050 |"),
        "{text}"
    );
    assert!(
        text.contains("| 8m | RA | 0.600 | 0.300 | -0.300 |"),
        "{text}"
    );
    assert!(
        text.contains("| scenario | best (reference) | best (ours) | match |"),
        "{text}"
    );
    assert!(text.contains("| 4m | AWN | AWN | yes |"), "{text}");
    assert!(text.contains("| 8m | RA | NA | no |"), "{text}");
    assert!(
        text.contains(
            "mean absolute difference over 6 cells: 0.200; best player matches in 1 of 2 scenarios"
        ),
        "{text}"
    );
}

#[test]
fn coverage_is_checked() {
    let reference = ReferenceTable::parse("ref.csv", REFERENCE).unwrap();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    reference.check_covers(&s(&["4m"]), &s(&["NA"])).unwrap();
    let e = reference
        .check_covers(&s(&["32z"]), &s(&["NA", "AWN"]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nothing to compare: ref.csv has scenarios 4m, 8m, 16m"),
        "{e}"
    );
    assert!(
        e.contains("evaluated scenarios 32z with players NA, AWN"),
        "{e}"
    );
    assert!(reference.check_covers(&s(&["4m"]), &s(&["R"])).is_err());
    // Row and column present, but the cell is empty.
    let e = reference
        .check_covers(&s(&["8m"]), &s(&["AWN"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty"), "{e}");
}

#[test]
fn shipped_calibration_table_parses() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("docs/reference/sc2-scripted-calibration.csv");
    let reference = ReferenceTable::load(&path).unwrap();
    assert_eq!(reference.players, ["na", "r", "ra", "awn"]);
    let scenarios: Vec<&str> = reference.rows.iter().map(|r| r.scenario.as_str()).collect();
    assert_eq!(
        scenarios,
        ["4m", "8m", "16m", "32m", "4z", "8z", "16z", "32z"]
    );
    assert!(
        reference
            .rows
            .iter()
            .all(|r| r.scores.iter().all(Option::is_some))
    );
    assert_eq!(reference.score("4m", "AWN"), Some(0.907));
    assert_eq!(reference.score("32z", "RA"), Some(0.271));
}

#[test]
fn malformed_files_name_the_file_line_and_column() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "# header\nscenario,na,ra\n4m,0.1,0.2\n\n8m,0.1,abc\n",
            "bad.csv:5:",
            "column `ra`: \"abc\" is not a number",
        ),
        (
            "scenario,na,ra\n4m,0.1,1.5\n",
            "bad.csv:2:",
            "column `ra`: 1.5 is not a score in [0, 1]",
        ),
        (
            "scenario,na,ra\n4m,-0.1,0.5\n",
            "bad.csv:2:",
            "column `na`: -0.1 is not a score in [0, 1]",
        ),
        (
            "scenario,na\n4m,0.1\n# c\n8m,0.2\n4m,0.3\n",
            "bad.csv:5:",
            "scenario `4m` again (first on line 2)",
        ),
        (
            "# c\nname,na,ra\n4m,0.1,0.2\n",
            "bad.csv:2:",
            "no `scenario` column",
        ),
        (
            "scenario,na,NA\n4m,0.1,0.2\n",
            "bad.csv:1:",
            "column `NA` appears twice",
        ),
        (
            "scenario,na,ra\n4m,0.1,0.2\n8m,0.1\n",
            "bad.csv:3:",
            "2 field(s), the header has 3",
        ),
        (
            "scenario,na,ra\n4m,0.1,0.2\n8m,0.1,0.2,0.3\n",
            "bad.csv:3:",
            "4 field(s), the header has 3",
        ),
        ("", "bad.csv:1:", "no header line"),
        ("# only\n# comments\n", "bad.csv:3:", "no header line"),
        ("scenario,na\n", "bad.csv:2:", "no scenario rows"),
    ];
    for (text, at, what) in cases {
        let e = ReferenceTable::parse("bad.csv", text).unwrap_err();
        let message = format!("{e:#}");
        assert!(
            message.starts_with(at) && message.contains(what),
            "{text:?}: expected `{at} ... {what}`, got `{message}`"
        );
    }
    // Through a file: its path names it.
    let path =
        std::env::temp_dir().join(format!("skirmish-compare-bad-{}.csv", std::process::id()));
    std::fs::write(&path, "scenario,na\n4m,x\n").unwrap();
    let message = format!("{:#}", ReferenceTable::load(&path).unwrap_err());
    std::fs::remove_file(&path).unwrap();
    assert!(
        message.starts_with(&format!("{}:2: column `na`", path.display())),
        "{message}"
    );
    let missing = std::env::temp_dir().join("skirmish-compare-no-such-file.csv");
    let message = format!("{:#}", ReferenceTable::load(&missing).unwrap_err());
    assert!(
        message.contains(&missing.display().to_string()),
        "{message}"
    );
}

#[test]
fn eval_compare_end_to_end() {
    let dir = common::fresh_dir("compare");
    let reference = dir.join("ref.csv");
    std::fs::write(
        &reference,
        "# test reference\nscenario,na,ra,awn\n4m,0.25,0.5,0.875\n8m,0.1,0.2,0.3\n",
    )
    .unwrap();
    let json = dir.join("rows.json");
    let (ok, stdout, stderr) = run_binary(&[
        "eval",
        "--player",
        "na,awn",
        "--scenario",
        "4m",
        "--episodes",
        "16",
        "--seed",
        "0",
        "--threads",
        "2",
        "--compare",
        reference.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("| scenario | player | episodes |"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("compared with {}", reference.display())),
        "{stdout}"
    );
    assert!(
        stdout.contains("| scenario | player | reference | ours | diff |"),
        "{stdout}"
    );
    assert!(stdout.contains("| 4m | NA | 0.250 |"), "{stdout}");
    assert!(stdout.contains("| 4m | AWN | 0.875 |"), "{stdout}");
    assert!(
        stdout.contains("| scenario | best (reference) | best (ours) | match |"),
        "{stdout}"
    );
    assert!(stdout.contains("| 4m | AWN |"), "{stdout}");
    assert!(
        stdout.contains("mean absolute difference over 2 cells: "),
        "{stdout}"
    );
    assert!(stdout.contains("of 1 scenarios"), "{stdout}");

    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 2);
    for (r, (player, reference)) in rows.iter().zip([("NA", 0.25), ("AWN", 0.875)]) {
        assert_eq!(r["scenario"], "4m");
        assert_eq!(r["player"], player);
        assert_eq!(r["episodes"], 16);
        let score = r["score"].as_f64().unwrap();
        assert_eq!(r["reference"].as_f64(), Some(reference));
        assert!(close(r["diff"].as_f64().unwrap(), score - reference), "{r}");
    }
    // The rows still read as EvalRows.
    let _: Vec<EvalRow> = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();

    // A reference with nothing in common fails before playing, naming the file.
    let other = dir.join("only-32z.csv");
    std::fs::write(&other, "scenario,na,awn\n32z,0.1,0.0\n").unwrap();
    let start = std::time::Instant::now();
    let (ok, stdout, stderr) = run_binary(&[
        "eval",
        "--player",
        "na,awn",
        "--scenario",
        "4m",
        "--episodes",
        "100000",
        "--compare",
        other.to_str().unwrap(),
    ]);
    assert!(!ok, "{stdout}\n{stderr}");
    assert!(stderr.contains("nothing to compare"), "{stderr}");
    assert!(stderr.contains(&other.display().to_string()), "{stderr}");
    assert!(stderr.contains("32z"), "{stderr}");
    assert!(stdout.is_empty(), "nothing played: {stdout}");
    assert!(start.elapsed().as_secs() < 60, "it failed before playing");

    // A malformed one too.
    std::fs::write(&other, "scenario,na\n4m,zero\n").unwrap();
    let (ok, _, stderr) = run_binary(&[
        "eval",
        "--player",
        "na",
        "--scenario",
        "4m",
        "--episodes",
        "100000",
        "--compare",
        other.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains(&format!("{}:2: column `na`", other.display())),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `eval --screen-size`: scripted players act through a coarser screen, as a preset's
/// agent does. Focus fire suffers (units share pixels: a pixel shows, and a click
/// targets, only the unit nearest its centre); the idle player, which never clicks,
/// plays the same games.
#[test]
fn eval_plays_at_a_preset_screen_size() {
    let dir = common::fresh_dir("screen-size");
    let scores = |size: Option<&str>| {
        let json = dir.join(format!("rows-{}.json", size.unwrap_or("84")));
        let mut args = vec![
            "eval",
            "--player",
            "na,awn",
            "--scenario",
            "4m",
            "--episodes",
            "60",
            "--threads",
            "2",
            "--json",
            json.to_str().unwrap(),
        ];
        if let Some(size) = size {
            args.extend(["--screen-size", size]);
        }
        let (ok, stdout, stderr) = run_binary(&args);
        assert!(ok, "{stdout}\n{stderr}");
        let rows: Vec<EvalRow> =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        rows.iter().map(|r| r.score).collect::<Vec<_>>()
    };
    let (full, coarse) = (scores(None), scores(Some("12")));
    assert!(close(full[0], coarse[0]), "NA: {full:?} vs {coarse:?}");
    // On 1,000 episodes: AWN 0.905 at 84x84, 0.760 at 12x12.
    assert!(coarse[1] < full[1] - 0.1, "AWN: {full:?} vs {coarse:?}");

    let (ok, _, stderr) = run_binary(&[
        "eval",
        "--player",
        "na",
        "--scenario",
        "4m",
        "--screen-size",
        "4",
    ]);
    assert!(!ok && stderr.contains("--screen-size"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
