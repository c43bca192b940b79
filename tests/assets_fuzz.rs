//! Asset fuzz: every shipped scenario, the unit-types file, training config overrides and
//! every experiment file, mutated (truncated, bytes flipped, lines deleted or
//! duplicated, values replaced by wrong types, huge, negative, NaN or infinite numbers,
//! unicode). Never a panic; always an error naming the file and a line of it (or the
//! whole file); and a scenario that still loads plays fuzzed actions within the
//! simulator's invariants.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use skirmish::agent::TrainConfig;
use skirmish::experiment::file::ExperimentFile;
use skirmish::scenario::{AssetError, Scenario, UnitTypes};

/// Mutated files per format in the test (4 formats).
const CASES: u32 = 2_500;

/// Values that are wrong in some field: other types, extremes, non-numbers, unicode.
const REPLACEMENTS: [&str; 16] = [
    "\"text\"",
    "[]",
    "[1, \"a\"]",
    "{}",
    "{ x = 1 }",
    "true",
    "-1",
    "0",
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "-inf",
    "18446744073709551616",
    "\"Ünïcødé ✓ 🚀\"",
    "2024-01-01T00:00:00Z",
];

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    FlipByte(usize, u8),
    DeleteLine(usize),
    DuplicateLine(usize),
    /// The value after a line's `=` replaced.
    ReplaceValue(usize, usize),
    /// A key made twice: the line copied right below itself with another value.
    DuplicateKey(usize, usize),
    InsertUnicode(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1u8..=255).prop_map(|(at, bits)| Mutation::FlipByte(at, bits)),
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(l, v)| Mutation::ReplaceValue(l, v)),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(l, v)| Mutation::DuplicateKey(l, v)),
        any::<usize>().prop_map(Mutation::InsertUnicode),
    ]
}

/// The mutated text as bytes (a flipped byte may leave invalid UTF-8).
fn mutate(text: &str, mutation: &Mutation) -> Vec<u8> {
    let bytes = text.as_bytes();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let line = |i: usize| i % lines.len().max(1);
    let with_lines = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut owned: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        edit(&mut owned);
        owned.concat().into_bytes()
    };
    let replaced = |l: &str, value: &str| match l.split_once('=') {
        Some((key, _)) => format!("{key}= {value}\n"),
        None => l.to_string(),
    };
    match *mutation {
        Mutation::Truncate(at) => bytes[..at % (bytes.len() + 1)].to_vec(),
        Mutation::FlipByte(at, bits) => {
            let mut out = bytes.to_vec();
            if !out.is_empty() {
                let i = at % out.len();
                out[i] ^= bits;
            }
            out
        }
        Mutation::DeleteLine(i) => with_lines(&|ls| {
            if !ls.is_empty() {
                ls.remove(line(i));
            }
        }),
        Mutation::DuplicateLine(i) => with_lines(&|ls| {
            if !ls.is_empty() {
                let copy = ls[line(i)].clone();
                ls.insert(line(i), copy);
            }
        }),
        Mutation::ReplaceValue(i, v) => with_lines(&|ls| {
            if !ls.is_empty() {
                ls[line(i)] = replaced(&ls[line(i)], REPLACEMENTS[v]);
            }
        }),
        Mutation::DuplicateKey(i, v) => with_lines(&|ls| {
            if !ls.is_empty() {
                let copy = replaced(&ls[line(i)], REPLACEMENTS[v]);
                ls.insert(line(i) + 1, copy);
            }
        }),
        Mutation::InsertUnicode(at) => {
            let mut s = text.to_string();
            let mut i = at % (s.len() + 1);
            while !s.is_char_boundary(i) {
                i -= 1;
            }
            s.insert_str(i, "é✓🚀\u{200b}");
            s.into_bytes()
        }
    }
}

/// The error names the file and a line that exists (0: the whole file) and says why.
fn check_error(error: &AssetError, file: &str, text: &[u8]) -> Result<(), String> {
    let lines = text.iter().filter(|&&b| b == b'\n').count() + 1;
    if error.file != file {
        return Err(format!("the error names {:?}, not {file:?}", error.file));
    }
    if error.line > lines {
        return Err(format!("line {} of a {lines}-line file", error.line));
    }
    if error.message.trim().is_empty() {
        return Err("an error without a message".into());
    }
    Ok(())
}

/// A scenario that loads must play: a few fuzzed actions, the invariants checked after
/// each (skipped for armies too big to simulate in a test).
fn check_scenario(scenario: &Scenario) -> Result<(), String> {
    let units = scenario.player.count.max() + scenario.enemy.count.max();
    if units > 80 || scenario.map_width * scenario.map_height > 4_000.0 {
        return Ok(());
    }
    skirmish::fuzz::fuzz(scenario, 24, 7)
        .map(|_| ())
        .map_err(|v| format!("loaded, then broke an invariant: {}", v.what))
}

/// Parses `text` as `file`; Ok when it loads (and plays) or fails with a good error.
type Parser<'a> = dyn Fn(&str, &str) -> Result<Option<Scenario>, AssetError> + 'a;

fn fuzz_format(name: &str, bases: &[(String, String)], parse: &Parser<'_>) {
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (0..bases.len(), mutation());
    let (loaded, refused) = (std::cell::Cell::new(0u32), std::cell::Cell::new(0u32));
    let result = runner.run(&strategy, |(base, mutation)| {
        let (file, text) = &bases[base];
        let bytes = mutate(text, &mutation);
        // What a loader reads from disk: invalid UTF-8 is an error of its own.
        let Ok(mutated) = std::str::from_utf8(&bytes) else {
            return Ok(());
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| parse(file, mutated)));
        let verdict = match outcome {
            Err(_) => Err(format!("{file}: panicked on {mutation:?}")),
            Ok(Err(error)) => {
                refused.set(refused.get() + 1);
                check_error(&error, file, &bytes).map_err(|why| format!("{error}: {why}"))
            }
            Ok(Ok(scenario)) => {
                loaded.set(loaded.get() + 1);
                scenario.as_ref().map_or(Ok(()), check_scenario)
            }
        };
        verdict.map_err(|why| TestCaseError::fail(format!("{why}\n--- file ---\n{mutated}")))
    });
    let (loaded, refused) = (loaded.get(), refused.get());
    eprintln!("{name}: {CASES} mutated files, {loaded} loaded, {refused} refused");
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

fn files_in(folder: &str) -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
    let mut files: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let name = format!("{folder}/{}", p.file_name().unwrap().to_string_lossy());
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    files.sort();
    files
}

#[test]
fn mutated_scenarios_load_and_play_or_are_refused_with_file_and_line() {
    let bases = files_in("scenarios");
    assert_eq!(bases.len(), 33, "every shipped scenario");
    let unit_types = UnitTypes::shipped();
    fuzz_format("scenarios", &bases, &|file, text| {
        Scenario::parse(file, text, &unit_types).map(Some)
    });
}

#[test]
fn mutated_unit_types_load_or_are_refused_with_file_and_line() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/units.toml");
    let bases = vec![(
        "assets/units.toml".to_string(),
        std::fs::read_to_string(path).unwrap(),
    )];
    let scenarios = files_in("scenarios");
    let scenario_text = &scenarios[0];
    fuzz_format("unit types", &bases, &|file, text| {
        let unit_types = UnitTypes::parse(file, text)?;
        // Unit types that load must still make a scenario that plays.
        Ok(Scenario::parse(&scenario_text.0, &scenario_text.1, &unit_types).ok())
    });
}

#[test]
fn mutated_training_configs_load_or_are_refused_with_file_and_line() {
    let cpu = TrainConfig::cpu();
    let bases = vec![
        ("full.toml".to_string(), cpu.to_toml()),
        (
            "overrides.toml".to_string(),
            "envs = 16\n[learning]\nloss = \"pairwise_component_comparison\"\n\
             n_step = 3\nselection = \"joint\"\n[replay]\ncapacity = 500000\n\
             [exploration]\nkeep_greedy_pixel = 0.5\n"
                .to_string(),
        ),
    ];
    fuzz_format("training configs", &bases, &|file, text| {
        let config = TrainConfig::from_toml(&cpu, text, file)?;
        assert!(config.check().is_ok(), "a loaded config is valid");
        Ok(None)
    });
}

#[test]
fn mutated_experiment_files_load_or_are_refused_with_file_and_line() {
    let bases = files_in("experiments");
    assert!(bases.len() >= 5);
    fuzz_format("experiments", &bases, &|file, text| {
        ExperimentFile::parse(file, text).map(|_| None)
    });
}
