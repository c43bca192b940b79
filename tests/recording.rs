//! Recordings: record -> replay gives the identical outcome and final unit states; a
//! tampered file, or one from another version of its scenario, is refused.

mod common;

use std::path::Path;
use std::sync::atomic::AtomicU64;

use skirmish::env::Env;
use skirmish::eval::{EvalSpec, RecordTo, evaluate, play_episode_recorded};
use skirmish::players::Scripted;
use skirmish::progress::Unwatched;
use skirmish::recording::{Recorder, Recording, ScenarioSource, decode_action, encode_action};
use skirmish::scenario::UnitTypes;

/// Plays `episodes` episodes of RA on one env, recording them; returns the file and the
/// final units of each episode.
fn record(
    source: &ScenarioSource,
    seed: u64,
    episodes: usize,
    path: &Path,
) -> Vec<Vec<skirmish::sim::UnitState>> {
    let mut env = Env::new(source.scenario.clone(), seed);
    let mut player = Scripted::Ra.player(7);
    let mut recorder = Recorder::new(source, &source.scenario, seed, "RA");
    let mut finals = Vec::new();
    for _ in 0..episodes {
        play_episode_recorded(
            &mut env,
            player.as_mut(),
            &AtomicU64::new(0),
            Some(&mut recorder),
        )
        .unwrap();
        finals.push(env.simulation().units());
    }
    recorder.save(path).unwrap();
    finals
}

#[test]
fn record_then_replay_is_identical() {
    let dir = common::fresh_dir("identical");
    let path = dir.join("8m.json");
    let source = ScenarioSource::load("8m", &UnitTypes::shipped()).unwrap();
    let finals = record(&source, 11, 3, &path);

    let recording = Recording::load(&path).unwrap();
    assert_eq!(recording.episodes.len(), 3);
    let verified = recording.verify(&path, &UnitTypes::shipped()).unwrap();

    // Play the actions again by hand: the same outcomes and the very same final units.
    let mut env = Env::new(verified.scenario.clone(), recording.seed);
    for (e, actions) in verified.actions.iter().enumerate() {
        env.reset();
        let mut outcome = None;
        for a in actions {
            outcome = env.step(a).unwrap().outcome;
        }
        assert_eq!(outcome, Some(recording.episodes[e].outcome), "episode {e}");
        assert_eq!(
            env.simulation().units(),
            finals[e],
            "final units of episode {e}"
        );
        assert_eq!(
            format!("{:016x}", env.simulation().state_hash()),
            recording.episodes[e].final_state
        );
    }
}

#[test]
fn actions_round_trip() {
    use skirmish::env::{Action, Point};
    for a in [
        Action::no_op(),
        Action::select_army(),
        Action::select_rect(Point::new(1, 2), Point::new(30, 40)),
        Action::attack_screen(Point::new(83, 0)),
        Action::move_screen(Point::new(5, 6)),
    ] {
        assert_eq!(decode_action(&encode_action(&a)).unwrap(), a);
    }
    assert!(
        decode_action(&[12])
            .unwrap_err()
            .contains("attack_screen takes 1")
    );
    assert!(
        decode_action(&[99])
            .unwrap_err()
            .contains("unknown function id 99")
    );
}

#[test]
fn tampered_files_are_refused() {
    let dir = common::fresh_dir("tampered");
    let path = dir.join("8m.json");
    let source = ScenarioSource::load("8m", &UnitTypes::shipped()).unwrap();
    record(&source, 3, 1, &path);
    let good = Recording::load(&path).unwrap();

    // An edit without a matching checksum.
    let mut edited = good.clone();
    edited.episodes[0].outcome = match edited.episodes[0].outcome {
        skirmish::sim::Outcome::Win => skirmish::sim::Outcome::Loss,
        _ => skirmish::sim::Outcome::Win,
    };
    let bad = dir.join("edited.json");
    std::fs::write(&bad, serde_json::to_string(&edited).unwrap()).unwrap();
    let err = format!("{:#}", Recording::load(&bad).unwrap_err());
    assert!(
        err.contains("edited.json") && err.contains("checksum"),
        "{err}"
    );

    // A forged checksum: the replay itself gives the lie away.
    edited.seal();
    let forged = dir.join("forged.json");
    edited.save(&forged).unwrap();
    let loaded = Recording::load(&forged).unwrap();
    let err = format!(
        "{:#}",
        loaded.verify(&forged, &UnitTypes::shipped()).unwrap_err()
    );
    assert!(
        err.contains("forged.json") && err.contains("episode 1 replays to"),
        "{err}"
    );

    // Actions changed (and sealed): the final state differs or the episode does not end.
    let mut moved = good.clone();
    for a in moved.episodes[0].actions.iter_mut() {
        if a[0] == 12 {
            *a = vec![12, 0, 0];
        }
    }
    moved.seal();
    let moved_path = dir.join("moved.json");
    moved.save(&moved_path).unwrap();
    let err = format!(
        "{:#}",
        Recording::load(&moved_path)
            .unwrap()
            .verify(&moved_path, &UnitTypes::shipped())
            .unwrap_err()
    );
    assert!(
        err.contains("moved.json") && err.contains("refused: episode 1"),
        "{err}"
    );

    // Not a recording at all.
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "{\"hello\": 1}").unwrap();
    let err = format!("{:#}", Recording::load(&junk).unwrap_err());
    assert!(err.contains("not a skirmish recording"), "{err}");
}

#[test]
fn a_file_from_another_scenario_version_is_refused() {
    let dir = common::fresh_dir("version");
    let scenario = dir.join("mine.toml");
    let text = skirmish::scenario::SHIPPED_SCENARIOS
        .iter()
        .find(|(n, _)| *n == "4m")
        .unwrap()
        .1;
    std::fs::write(&scenario, text).unwrap();
    let source = ScenarioSource::load(scenario.to_str().unwrap(), &UnitTypes::shipped()).unwrap();
    let path = dir.join("rec.json");
    record(&source, 5, 1, &path);
    let recording = Recording::load(&path).unwrap();
    recording.verify(&path, &UnitTypes::shipped()).unwrap();

    // The scenario file is edited after recording.
    std::fs::write(
        &scenario,
        text.replace("time_limit_game_s = 45", "time_limit_game_s = 46"),
    )
    .unwrap();
    assert_ne!(
        std::fs::read_to_string(&scenario).unwrap(),
        text,
        "the edit applies"
    );
    let err = format!(
        "{:#}",
        recording.verify(&path, &UnitTypes::shipped()).unwrap_err()
    );
    assert!(
        err.contains("rec.json")
            && err.contains("different version")
            && err.contains("time_limit_game_s = 46"),
        "{err}"
    );

    // Same text, other unit statistics.
    std::fs::write(&scenario, text).unwrap();
    let mut types_text = skirmish::scenario::SHIPPED_UNIT_TYPES.to_string();
    let at = types_text.find("hp = 45").expect("the Marine's hit points");
    types_text.replace_range(at..at + 7, "hp = 50");
    let types_file = dir.join("units.toml");
    std::fs::write(&types_file, types_text).unwrap();
    let types = UnitTypes::load(&types_file).unwrap();
    let err = format!("{:#}", recording.verify(&path, &types).unwrap_err());
    assert!(err.contains("unit types differ"), "{err}");
}

#[test]
fn eval_records_what_it_scores() {
    let dir = common::fresh_dir("eval");
    let source = ScenarioSource::load("8m", &UnitTypes::shipped()).unwrap();
    let make = |seed| Scripted::Ra.player(seed);
    let spec = EvalSpec {
        episodes: 4,
        seed: 9,
        threads: 2,
    };
    let plain = evaluate(&source.scenario, "RA", &make, spec, &Unwatched, None).unwrap();
    let record = RecordTo {
        dir: &dir,
        source: &source,
    };
    let recorded = evaluate(
        &source.scenario,
        "RA",
        &make,
        spec,
        &Unwatched,
        Some(&record),
    )
    .unwrap();
    assert_eq!(plain, recorded, "recording does not change the results");

    let mut counts = skirmish::sim::OutcomeCounts::default();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 4, "one file per lane: {files:?}");
    for file in &files {
        let recording = Recording::load(file).unwrap();
        let verified = recording.verify(file, &UnitTypes::shipped()).unwrap();
        for e in &verified.episodes {
            counts.record(e.outcome);
        }
    }
    assert_eq!(
        (counts.wins, counts.draws, counts.losses),
        (recorded.wins, recorded.draws, recorded.losses)
    );
}
