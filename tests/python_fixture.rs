//! The fixture the Python package's tests compare against (python/tests/fixtures/): seeded
//! episodes as the Rust `Env` plays them (actions, rewards, step types, outcomes, unit
//! counts, a CRC-32 of every observation's bytes) and `eval` score tables as the command
//! line computes them. This test fails when the Rust side no longer gives the committed
//! file (a change of behaviour); `SKIRMISH_WRITE_FIXTURES=1 cargo test --release --test
//! python_fixture` writes it anew.

mod common;

use std::path::Path;

use common::scenario;
use serde_json::{Value, json};
use skirmish::env::{Action, Env, Observation, StepType, TimeStep};
use skirmish::eval::{Contender, EvalSpec, score_table};
use skirmish::players::Scripted;
use skirmish::progress::Unwatched;
use skirmish::recording::ScenarioSource;
use skirmish::scenario::UnitTypes;

const FIXTURE: &str = "python/tests/fixtures/rust_env.json";

/// Seeded episodes: (scenario, env seed, player, player seed). R plays every function with
/// random points; AWN on Stalkers exercises shields.
const EPISODES: [(&str, u64, Scripted, u64); 3] = [
    ("8m", 7, Scripted::R, 1),
    ("4s", 3, Scripted::Awn, 0),
    ("4m", 12, Scripted::Ra, 2),
];

fn observed(obs: &Observation) -> Value {
    json!({
        "crc32": crc32fast::hash(&obs.feature_bytes()),
        "available": obs.available_mask().iter().map(|&m| m as u8).collect::<Vec<_>>(),
        "game_loop": obs.game_loop,
        "own_units": obs.own_units,
        "enemy_units": obs.enemy_units,
    })
}

fn step_json(action: Option<&Action>, step: &TimeStep) -> Value {
    let mut value = observed(&step.observation);
    let fields = value.as_object_mut().expect("an object");
    if let Some(action) = action {
        // [function id, x, y, x2, y2], -1 for the points the function does not take.
        let mut encoded = vec![i64::from(action.function.id())];
        for p in action.points {
            encoded.extend(p.map_or([-1, -1], |p| [i64::from(p.x), i64::from(p.y)]));
        }
        fields.insert("action".into(), json!(encoded));
    }
    fields.insert("reward".into(), json!(step.reward));
    let step_type = match step.step_type {
        StepType::First => "first",
        StepType::Mid => "mid",
        StepType::Last => "last",
    };
    fields.insert("step_type".into(), json!(step_type));
    fields.insert("truncated".into(), json!(step.truncated()));
    fields.insert("outcome".into(), json!(step.outcome.map(|o| o.name())));
    value
}

fn fixture() -> Value {
    let episodes: Vec<Value> = EPISODES
        .iter()
        .map(|&(name, seed, player, player_seed)| {
            let mut env = Env::new(scenario(name), seed);
            let mut player_of = player.player(player_seed);
            let mut step = env.reset();
            let mut steps = vec![step_json(None, &step)];
            while !step.last() {
                let action = player_of.act(&step.observation);
                step = env.step(&action).expect("scripted players act validly");
                steps.push(step_json(Some(&action), &step));
            }
            json!({"scenario": name, "seed": seed, "player": player.name(), "steps": steps})
        })
        .collect();
    let sources: Vec<ScenarioSource> = ["4m", "4s"]
        .iter()
        .map(|name| ScenarioSource::load(name, &UnitTypes::shipped()).unwrap())
        .collect();
    let contenders: Vec<Contender> = Scripted::ALL.into_iter().map(Contender::scripted).collect();
    let spec = EvalSpec {
        episodes: 24,
        seed: 5,
        threads: 2,
    };
    let rows = score_table(&sources, &contenders, spec, &Unwatched, None).unwrap();
    json!({
        "about": "written by tests/python_fixture.rs; compared by python/tests/test_rust_fixture.py",
        "episodes": episodes,
        "eval": {"episodes": 24, "seed": 5, "rows": rows},
    })
}

#[test]
fn python_fixture_is_what_the_rust_env_gives() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(FIXTURE);
    let text = serde_json::to_string_pretty(&fixture()).unwrap() + "\n";
    if std::env::var_os("SKIRMISH_WRITE_FIXTURES").is_some() || !path.exists() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    assert!(
        committed == text,
        "{FIXTURE} is not what the Rust env gives now; if the change of behaviour is \
         meant, write it anew: SKIRMISH_WRITE_FIXTURES=1 cargo test --release --test python_fixture"
    );
}
