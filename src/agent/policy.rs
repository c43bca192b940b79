//! Acting (SPEC §6, acting): epsilon-greedy over component actions, batched across
//! environments, and the trained policy as a `Player`.

use burn::module::Module;
use burn::tensor::Device;
use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::action::{
    COMPONENTS, ComponentAction, FUNCTION, SCREEN, SCREEN2, argmax, available_bits, masked_argmax,
};
use super::learner::state_batch;
use super::network::QNetwork;
use crate::env::{Action, FunctionId, Observation, SparseState};
use crate::players::Player;
use crate::scenario::FeatureConfig;

/// What the policy needs besides weights to turn an observation into a network input.
#[derive(Debug, Clone)]
pub struct InputSpec {
    pub features: FeatureConfig,
    pub channels: usize,
    pub size: usize,
}

/// A network in inference mode (no autodiff, batch norm on running statistics).
#[derive(Debug, Clone)]
pub struct Policy {
    network: QNetwork,
    device: Device,
    pub input: InputSpec,
}

/// One environment's decision, with the greedy function's Q when the network was asked.
#[derive(Debug, Clone, Copy)]
pub struct Decision {
    pub action: ComponentAction,
    pub greedy_q: Option<f32>,
}

impl Policy {
    pub fn new(network: &QNetwork, input: InputSpec) -> Self {
        let network = network.valid();
        let device = network
            .devices()
            .first()
            .cloned()
            .expect("a network has parameters");
        Self {
            network,
            device,
            input,
        }
    }

    /// Per state, the Q values of each component as plain vectors.
    pub fn q_values(&self, states: &[&SparseState]) -> Vec<[Vec<f32>; COMPONENTS]> {
        let spec = &self.input;
        let x = state_batch(
            states.iter().copied(),
            &spec.features,
            spec.channels,
            spec.size,
            &self.device,
        );
        let q = self.network.forward(x);
        let columns = q.components.map(|c| {
            let [_, width] = c.dims();
            (
                width,
                c.into_data().try_to_vec::<f32>().expect("f32 Q values"),
            )
        });
        (0..states.len())
            .map(|i| columns.clone().map(|(w, v)| v[i * w..(i + 1) * w].to_vec()))
            .collect()
    }

    /// Greedy: the best available function, then each component's best pixel on its own.
    pub fn greedy(q: &[Vec<f32>; COMPONENTS], available: u8) -> Decision {
        let function = masked_argmax(&q[FUNCTION], available);
        Decision {
            action: ComponentAction {
                function: function as u8,
                screen: argmax(&q[SCREEN]) as u32,
                screen2: argmax(&q[SCREEN2]) as u32,
            },
            greedy_q: Some(q[FUNCTION][function]),
        }
    }

    /// Epsilon-greedy for a batch of environments; the network runs only for the greedy ones.
    pub fn act(
        &self,
        states: &[&SparseState],
        available: &[u8],
        epsilon: f64,
        rng: &mut impl Rng,
    ) -> Vec<Decision> {
        let explore: Vec<bool> = states
            .iter()
            .map(|_| rng.random::<f64>() < epsilon)
            .collect();
        let greedy_states: Vec<&SparseState> = states
            .iter()
            .zip(&explore)
            .filter(|(_, e)| !**e)
            .map(|(s, _)| *s)
            .collect();
        let mut q = if greedy_states.is_empty() {
            Vec::new()
        } else {
            self.q_values(&greedy_states)
        }
        .into_iter();
        explore
            .iter()
            .zip(available)
            .map(|(&e, &bits)| {
                if e {
                    random_decision(bits, self.input.size, rng)
                } else {
                    Self::greedy(&q.next().expect("one Q row per greedy state"), bits)
                }
            })
            .collect()
    }
}

/// A uniformly random available function with uniformly random pixels.
pub fn random_decision(available: u8, size: usize, rng: &mut impl Rng) -> Decision {
    let functions: Vec<u8> = (0..FunctionId::ALL.len() as u8)
        .filter(|f| available & (1 << f) != 0)
        .collect();
    let pixels = (size * size) as u32;
    Decision {
        action: ComponentAction {
            function: functions[rng.random_range(0..functions.len())],
            screen: rng.random_range(0..pixels),
            screen2: rng.random_range(0..pixels),
        },
        greedy_q: None,
    }
}

/// A trained policy playing through the `Player` interface (greedy unless `epsilon` > 0).
pub struct DqnPlayer {
    name: String,
    policy: Policy,
    epsilon: f64,
    rng: Pcg64Mcg,
}

impl DqnPlayer {
    pub fn new(name: String, policy: Policy, epsilon: f64, seed: u64) -> Self {
        Self {
            name,
            policy,
            epsilon,
            rng: Pcg64Mcg::seed_from_u64(seed),
        }
    }
}

impl Player for DqnPlayer {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, observation: &Observation) -> Action {
        let spec = &self.policy.input;
        assert_eq!(
            observation.size, spec.size,
            "the model was trained on a {0}x{0} screen",
            spec.size
        );
        let state = SparseState::from_compact(&observation.compact(&spec.features));
        let bits = available_bits(&observation.available_actions);
        let decision = self
            .policy
            .act(&[&state], &[bits], self.epsilon, &mut self.rng)[0];
        decision.action.to_action(spec.size)
    }
}
