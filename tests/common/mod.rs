//! Helpers the integration tests share.
#![allow(dead_code)]

use skirmish::scenario::{Scenario, UnitType, UnitTypes, resolve_scenario};
use skirmish::sim::{Simulation, SimulationOptions, UnitState};

pub fn scenario(name: &str) -> Scenario {
    resolve_scenario(name, &UnitTypes::shipped()).unwrap()
}

pub fn unit(name: &str) -> UnitType {
    UnitTypes::shipped().get(name).unwrap().clone()
}

/// An empty field of `scenario_name`, no built-in opponent, a long time limit.
pub fn empty_field(scenario_name: &str, seed: u64) -> Simulation {
    empty_field_of(scenario(scenario_name), seed)
}

/// [`empty_field`] of a scenario built by the test (e.g. with a mechanic switched off).
pub fn empty_field_of(mut s: Scenario, seed: u64) -> Simulation {
    s.time_limit = 20_000;
    let mut sim = Simulation::with_options(
        s,
        seed,
        SimulationOptions {
            built_in_opponent: false,
        },
    );
    sim.clear_units();
    sim
}

/// For a test that needs a Vulkan adapter (a GPU's, or Mesa's lavapipe) it could not find:
/// says plainly that it skipped and what to install, or fails where one is required
/// (`.ci/run` sets SKIRMISH_REQUIRE_VULKAN, so CI always runs these tests for real).
pub fn skip_without_vulkan(test: &str, why: &str) {
    let advice = "install mesa-vulkan-drivers libvulkan1 (Mesa's lavapipe) or a GPU driver";
    if std::env::var_os("SKIRMISH_REQUIRE_VULKAN").is_some() {
        panic!("{test}: no Vulkan adapter ({why}) but SKIRMISH_REQUIRE_VULKAN is set; {advice}");
    }
    eprintln!("SKIPPED {test}: no Vulkan adapter ({why}); {advice}");
}

/// Runs the `skirmish` binary: (success, stdout, stderr).
pub fn run_binary(args: &[&str]) -> (bool, String, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_skirmish"))
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .expect("the binary runs");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// An empty folder of this test process's own under the system's temporary folder.
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("skirmish-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `count` states of `scenario_name` observed at the input's screen size while the RA
/// player plays (seeded, so always the same states).
pub fn observed_states(
    scenario_name: &str,
    input: &skirmish::agent::batch::InputSpec,
    count: usize,
) -> Vec<skirmish::env::SparseState> {
    let mut scenario = scenario(scenario_name);
    scenario.screen_size = input.size as u32;
    let mut env = skirmish::env::Env::new(scenario, 5);
    let mut player = skirmish::players::Scripted::Ra.player(1);
    let mut step = env.reset();
    (0..count)
        .map(|_| {
            let compact = step.observation.compact(&input.features);
            let state = skirmish::env::SparseState::from_compact(&compact);
            step = env.step(&player.act(&step.observation)).unwrap();
            state
        })
        .collect()
}

/// A unit's state, if it is alive.
pub fn unit_state(sim: &mut Simulation, unit: bevy::prelude::Entity) -> Option<UnitState> {
    sim.units().into_iter().find(|u| u.entity == unit)
}

/// `a` is within `tolerance` of `b`, relative to b's size (at least 1).
pub fn close(a: f32, b: f32, tolerance: f32) -> bool {
    (a - b).abs() <= tolerance * (1.0 + b.abs())
}

/// The network input of `scenario` at the tiny preset's screen size.
pub fn tiny_input(scenario: &Scenario) -> skirmish::agent::batch::InputSpec {
    let network = skirmish::agent::TrainConfig::tiny().network;
    skirmish::agent::batch::InputSpec::new(scenario.features.clone(), &network)
}
