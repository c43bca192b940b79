//! What the agent's unit tests share: tolerances, states and transitions to feed them.

use std::sync::Arc;

use burn::tensor::Tensor;

use super::action::ComponentAction;
use super::batch::InputSpec;
use super::config::TrainConfig;
use super::replay::Transition;
use crate::env::{Env, SparseState};
use crate::players::Scripted;
use crate::scenario::{Scenario, UnitTypes, resolve_scenario};

pub(crate) fn close(a: f32, b: f32, tolerance: f32) -> bool {
    (a - b).abs() <= tolerance * (1.0 + b.abs())
}

pub(crate) fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

pub(crate) fn empty_state() -> Arc<SparseState> {
    Arc::new(SparseState {
        size: 4,
        cells: Box::new([]),
        codes: Box::new([]),
    })
}

/// A no_op from `state` back to it.
pub(crate) fn transition(state: &Arc<SparseState>, reward: f32) -> Transition {
    Transition {
        state: state.clone(),
        action: ComponentAction {
            function: 0,
            screen: 0,
            screen2: 0,
        },
        reward,
        next_state: state.clone(),
        next_available: 1,
        terminal: false,
    }
}

pub(crate) fn scenario(name: &str) -> Scenario {
    resolve_scenario(name, &UnitTypes::shipped()).unwrap()
}

/// The network input of `scenario` at the tiny preset's screen size.
pub(crate) fn tiny_input(scenario: &Scenario) -> InputSpec {
    InputSpec::new(scenario.features.clone(), &TrainConfig::tiny().network)
}

/// A few observed states of 4m at the input's screen size.
pub(crate) fn observed_states(input: &InputSpec, count: usize) -> Vec<SparseState> {
    let mut scenario = scenario("4m");
    scenario.screen_size = input.size as u32;
    let mut env = Env::new(scenario, 5);
    let mut player = Scripted::Ra.player(1);
    let mut step = env.reset();
    (0..count)
        .map(|_| {
            let state = input.state(&step.observation);
            step = env.step(&player.act(&step.observation)).unwrap();
            state
        })
        .collect()
}
