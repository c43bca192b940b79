//! Tensors from transitions and states: what acting and learning feed the network.

use burn::tensor::{Device, Int, Tensor, TensorData};

use super::action::{COMPONENTS, FUNCTION, SCREEN, SCREEN2, used_components};
use super::config::{NetworkConfig, ScreenHeads};
use super::replay::Transition;
use crate::env::{Observation, SparseState};
use crate::scenario::FeatureConfig;

/// What the policy needs besides weights to turn an observation into a network input.
#[derive(Debug, Clone)]
pub struct InputSpec {
    pub features: FeatureConfig,
    pub channels: usize,
    pub size: usize,
    /// The network reads its input cut into patch x patch patches, space to depth
    /// (`env::patch_position`): its first block's patch size, 1 for none.
    pub patch: usize,
}

impl InputSpec {
    /// The input of `network` on scenarios observed with `features`.
    pub fn new(features: FeatureConfig, network: &NetworkConfig) -> Self {
        Self {
            channels: crate::env::channels(&features),
            features,
            size: network.screen_size as usize,
            patch: network.patch(),
        }
    }

    /// An observation in the form the network takes and replay memory keeps.
    pub(crate) fn state(&self, observation: &Observation) -> SparseState {
        SparseState::from_compact(&observation.compact(&self.features))
    }
}

/// A replay sample as the update reads it: states as tensors, the taken actions as
/// output indices and masks, returns, terminals and importance weights.
pub struct TransitionBatch {
    /// `[B, C, S, S]`: s, on the training (autodiff) device.
    pub states: Tensor<4>,
    /// `[B, C, S, S]`: s', on the plain device (the targets take no gradient).
    pub next_states: Tensor<4>,
    /// Functions available in each s', one bit per `FunctionId::ALL` index.
    pub next_available: Vec<u8>,
    /// Per component, each transition's output index of the action taken
    /// (`ComponentAction::output_index`).
    pub taken: [Vec<usize>; COMPONENTS],
    /// `[B, COMPONENTS]`: m_d, 1.0 for the components the taken function uses.
    pub taken_mask: Tensor<2>,
    /// `[B]`: the (n-step) return before bootstrapping.
    pub reward: Tensor<1>,
    /// `[B]`: 1.0 where s' is terminal.
    pub terminal: Tensor<1>,
    /// `[B]`: importance weights.
    pub weight: Tensor<1>,
}

impl TransitionBatch {
    /// `transitions` with their importance weights, for a network with `input` and
    /// `heads`, on `device` (an autodiff device).
    pub fn from_transitions(
        transitions: &[&Transition],
        weights: &[f32],
        input: &InputSpec,
        heads: ScreenHeads,
        device: &Device,
    ) -> Self {
        let pixels = input.size * input.size;
        Self {
            states: state_batch(transitions.iter().map(|t| &*t.state), input, device),
            next_states: state_batch(
                transitions.iter().map(|t| &*t.next_state),
                input,
                &device.clone().inner(),
            ),
            next_available: transitions.iter().map(|t| t.next_available).collect(),
            taken: [FUNCTION, SCREEN, SCREEN2].map(|d| {
                transitions
                    .iter()
                    .map(|t| t.action.output_index(d, heads, pixels))
                    .collect()
            }),
            taken_mask: rows(
                transitions
                    .iter()
                    .map(|t| component_mask(t.action.function)),
                device,
            ),
            reward: vector(transitions.iter().map(|t| t.reward), device),
            terminal: vector(transitions.iter().map(|t| f32::from(t.terminal)), device),
            weight: vector(weights.iter().copied(), device),
        }
    }
}

/// Feature tensors of sparse states, `[B, C, S, S]`; cut into patches,
/// `[B, C f f, S/f, S/f]`.
pub(crate) fn state_batch<'a>(
    states: impl ExactSizeIterator<Item = &'a SparseState>,
    input: &InputSpec,
    device: &Device,
) -> Tensor<4> {
    let (batch, channels, size, f) = (states.len(), input.channels, input.size, input.patch);
    let slot = channels * size * size;
    let mut data = vec![0.0f32; batch * slot];
    for (i, s) in states.enumerate() {
        s.write_tensor(&input.features, f, &mut data[i * slot..(i + 1) * slot]);
    }
    let shape = [batch, channels * f * f, size / f, size / f];
    Tensor::from_data(TensorData::new(data, shape), device)
}

/// `[B, 1]` integer indices.
pub(crate) fn index_column(values: impl Iterator<Item = usize>, device: &Device) -> Tensor<2, Int> {
    let values: Vec<i64> = values.map(|v| v as i64).collect();
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n, 1]), device)
}

/// `[B]`
pub(crate) fn vector(values: impl Iterator<Item = f32>, device: &Device) -> Tensor<1> {
    let values: Vec<f32> = values.collect();
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// `[B, COMPONENTS]`, one row per item.
pub(crate) fn rows(values: impl Iterator<Item = [f32; COMPONENTS]>, device: &Device) -> Tensor<2> {
    let values: Vec<f32> = values.flatten().collect();
    let n = values.len() / COMPONENTS;
    Tensor::from_data(TensorData::new(values, [n, COMPONENTS]), device)
}

/// m_d of each function: 1.0 for the components it uses.
pub(crate) fn component_mask(function: u8) -> [f32; COMPONENTS] {
    used_components(function).map(f32::from)
}
