//! Helpers the integration tests share.
#![allow(dead_code)]

use skirmish::scenario::{Scenario, UnitType, UnitTypes, resolve_scenario};
use skirmish::sim::{Simulation, SimulationOptions};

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
    s.time_limit_s = 600.0;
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
