//! Acting: epsilon-greedy over component actions, batched across environments, and the
//! trained policy as a `Player`.

use burn::module::Module;
use burn::tensor::Device;
use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::action::{COMPONENTS, ComponentAction, available_bits};
use super::batch::{InputSpec, state_batch};
use super::config::Selection;
use super::greedy::{Greedy, GreedyRule, QRow, Ties};
use super::network::QNetwork;
use crate::env::{Action, FunctionId, Observation, SparseState};
use crate::players::Player;

/// How actions are drawn when the policy explores.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exploration {
    /// Probability of a random action.
    pub epsilon: f64,
    /// In a random action, the probability that each pixel is the greedy one of the
    /// drawn function (component-wise exploration) instead of uniform.
    pub keep_greedy_pixel: f64,
    /// Break exact ties between greedy values at random.
    pub random_ties: bool,
}

impl Exploration {
    pub fn greedy() -> Self {
        Self {
            epsilon: 0.0,
            keep_greedy_pixel: 0.0,
            random_ties: false,
        }
    }
}

/// Networks in inference mode (no autodiff, batch norm on running statistics): the one
/// that chooses and the one that values the choice (the same network when there is no
/// second).
#[derive(Debug, Clone)]
pub struct Policy {
    network: QNetwork,
    evaluator: Option<QNetwork>,
    device: Device,
    pub input: InputSpec,
    pub rule: GreedyRule,
}

/// One environment's decision, with what the networks made of its state.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    pub action: ComponentAction,
    /// Whether the action was drawn at random (in part, with component-wise exploration).
    pub explored: bool,
    /// The greedy action in this state, with every function's score.
    pub greedy: Greedy,
    /// max - min of each component's Q values in this state (a head that outputs a
    /// constant has spread 0).
    pub spread: [f32; COMPONENTS],
}

impl Policy {
    /// `evaluator`: the network that values the chooser's picks (the target network).
    pub fn new(
        network: &QNetwork,
        evaluator: Option<&QNetwork>,
        input: InputSpec,
        rule: GreedyRule,
    ) -> Self {
        let network = network.valid();
        let device = network
            .devices()
            .first()
            .cloned()
            .expect("a network has parameters");
        Self {
            network,
            evaluator: evaluator.map(|e| e.valid()),
            device,
            input,
            rule,
        }
    }

    /// Per state, the chooser's Q values of each component as plain vectors.
    pub fn q_values(&self, states: &[&SparseState]) -> Vec<QRow> {
        let x = state_batch(states.iter().copied(), &self.input, &self.device);
        self.network.forward(x).rows()
    }

    /// Per state, the chooser's and the evaluator's Q values. Only joint selection acts
    /// on the evaluator's, so under the function head's rule the chooser stands in for it
    /// (one forward pass instead of two; `Greedy::values` are then the chooser's).
    fn both_q_values(&self, states: &[&SparseState]) -> Vec<(QRow, QRow)> {
        let chooser = self.q_values(states);
        match (&self.evaluator, self.rule.selection) {
            (Some(network), Selection::Joint) => {
                let x = state_batch(states.iter().copied(), &self.input, &self.device);
                chooser.into_iter().zip(network.forward(x).rows()).collect()
            }
            _ => chooser.into_iter().map(|q| (q.clone(), q)).collect(),
        }
    }

    /// The greedy action for each state, with its chooser Q values.
    pub fn greedy(&self, states: &[&SparseState], available: &[u8]) -> Vec<(Greedy, QRow)> {
        self.both_q_values(states)
            .into_iter()
            .zip(available)
            .map(|((chooser, evaluator), &bits)| {
                let greedy = self.rule.choose(&chooser, &evaluator, bits, Ties::First);
                (greedy, chooser)
            })
            .collect()
    }

    /// Epsilon-greedy for a batch of environments.
    pub fn act(
        &self,
        states: &[&SparseState],
        available: &[u8],
        exploration: Exploration,
        rng: &mut impl Rng,
    ) -> Vec<Decision> {
        self.both_q_values(states)
            .into_iter()
            .zip(available)
            .map(|((chooser, evaluator), &bits)| {
                let ties = match exploration.random_ties {
                    true => Ties::Random(&mut *rng),
                    false => Ties::First,
                };
                let greedy = self.rule.choose(&chooser, &evaluator, bits, ties);
                let explored = rng.random::<f64>() < exploration.epsilon;
                let action = if explored {
                    self.exploratory_action(&chooser, bits, exploration.keep_greedy_pixel, rng)
                } else {
                    greedy.action
                };
                Decision {
                    action,
                    explored,
                    greedy,
                    spread: chooser.each_ref().map(|q| {
                        let (lo, hi) = q
                            .iter()
                            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                                (lo.min(v), hi.max(v))
                            });
                        hi - lo
                    }),
                }
            })
            .collect()
    }

    /// A uniformly random available function; each of its pixels the greedy one of that
    /// function with probability `keep_greedy_pixel`, else uniform.
    fn exploratory_action(
        &self,
        chooser: &QRow,
        available: u8,
        keep_greedy_pixel: f64,
        rng: &mut impl Rng,
    ) -> ComponentAction {
        let mut action = random_action(available, self.input.size, rng);
        if keep_greedy_pixel > 0.0 {
            let (screen, screen2) = self.rule.best_pixels(chooser, action.function, Ties::First);
            if rng.random_bool(keep_greedy_pixel) {
                action.screen = screen;
            }
            if rng.random_bool(keep_greedy_pixel) {
                action.screen2 = screen2;
            }
        }
        action
    }
}

/// A uniformly random available function with uniformly random pixels.
pub(crate) fn random_action(available: u8, size: usize, rng: &mut impl Rng) -> ComponentAction {
    let functions: Vec<u8> = (0..FunctionId::ALL.len() as u8)
        .filter(|f| available & (1 << f) != 0)
        .collect();
    let pixels = (size * size) as u32;
    ComponentAction {
        function: functions[rng.random_range(0..functions.len())],
        screen: rng.random_range(0..pixels),
        screen2: rng.random_range(0..pixels),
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

    /// What an evaluation asks for: a player per environment lane, from the lane's seed.
    pub fn factory(
        name: String,
        policy: Policy,
        epsilon: f64,
    ) -> impl Fn(u64) -> Box<dyn Player> + Sync {
        move |seed| Box::new(Self::new(name.clone(), policy.clone(), epsilon, seed))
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
        let state = spec.state(observation);
        let bits = available_bits(&observation.available_actions);
        let exploration = Exploration {
            epsilon: self.epsilon,
            ..Exploration::greedy()
        };
        let decision = self
            .policy
            .act(&[&state], &[bits], exploration, &mut self.rng)
            .remove(0);
        decision.action.to_action(spec.size)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_actions_take_available_functions_and_on_screen_pixels() {
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        for bits in 1u8..32 {
            let random = random_action(bits, 8, &mut rng);
            assert!(bits & (1 << random.function) != 0);
            assert!(random.screen < 64 && random.screen2 < 64);
        }
    }
}
