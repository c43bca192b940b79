//! One learning batch (SPEC §6, learning): the double-DQN target with component masks,
//! the three loss formulas, new priorities, an Adam step.

use burn::module::Module;
use burn::nn::loss::HuberLossConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};

use super::action::{COMPONENTS, FUNCTION, SCREEN, SCREEN2, used_components};
use super::config::{LearningConfig, LossFormula};
use super::network::{QNetwork, QValues};
use super::policy::InputSpec;
use super::replay::Transition;
use crate::env::{FunctionId, SparseState};
use crate::scenario::FeatureConfig;

/// The per-transition inputs of the loss, on the device. Masks are 1.0 / 0.0.
pub struct LossInputs {
    /// `[B, COMPONENTS]`: Q_d(s, a_d) of the online network.
    pub taken_q: Tensor<2>,
    /// `[B, COMPONENTS]`: q'_d = Q_d(s', a'_d) of the target network.
    pub next_q: Tensor<2>,
    /// `[B, COMPONENTS]`: m_d, the components the taken function uses.
    pub taken_mask: Tensor<2>,
    /// `[B, COMPONENTS]`: m'_d, the components the next action's function uses.
    pub next_mask: Tensor<2>,
    /// `[B]`
    pub reward: Tensor<1>,
    /// `[B]`: 1.0 where s' is terminal.
    pub terminal: Tensor<1>,
    /// `[B]`: importance weights.
    pub weight: Tensor<1>,
}

/// The batch loss (a scalar) and each transition's new priority basis (mean |TD| over the
/// components its taken function uses).
pub fn component_loss(
    formula: LossFormula,
    inputs: LossInputs,
    discount: f32,
    huber_delta: f32,
) -> (Tensor<1>, Tensor<1>) {
    let LossInputs {
        taken_q,
        next_q,
        taken_mask,
        next_mask,
        reward,
        terminal,
        weight,
    } = inputs;
    let huber = HuberLossConfig::new(huber_delta).init();
    let [batch, _] = taken_q.dims();
    let continues = (terminal.neg() + 1.0).reshape([batch, 1]);
    let reward = reward.reshape([batch, 1]);
    let weight = weight.reshape([batch, 1]);
    let used = taken_mask.clone().sum_dim(1);
    let targets = match formula {
        LossFormula::AvgYComparedToComponents | LossFormula::AvgYComparedToAvgPrediction => {
            let mean_next = (next_q * next_mask.clone()).sum_dim(1) / next_mask.sum_dim(1);
            (reward + continues * mean_next * discount).repeat_dim(1, COMPONENTS)
        }
        LossFormula::PairwiseComponentComparison => reward + continues * next_q * discount,
    };
    let td = (targets.clone() - taken_q.clone()).detach();
    let priority = ((td.abs() * taken_mask.clone()).sum_dim(1) / used.clone()).flatten(0, 1);
    let per_transition = match formula {
        LossFormula::AvgYComparedToAvgPrediction => {
            let y = targets.narrow(1, 0, 1);
            let mean_q = (taken_q * taken_mask).sum_dim(1) / used;
            huber.forward_residuals((y - mean_q) * weight)
        }
        _ => huber
            .forward_residuals((targets - taken_q) * taken_mask * weight)
            .sum_dim(1),
    };
    (per_transition.mean(), priority)
}

/// `[functions, COMPONENTS]`: row f is the component mask of function f.
fn component_table(device: &Device) -> Tensor<2> {
    let rows: Vec<f32> = (0..FunctionId::ALL.len() as u8)
        .flat_map(|f| used_components(f).map(|u| if u { 1.0 } else { 0.0 }))
        .collect();
    Tensor::from_data(
        TensorData::new(rows, [FunctionId::ALL.len(), COMPONENTS]),
        device,
    )
}

/// Feature tensors of sparse states, `[B, C, S, S]`.
pub fn state_batch<'a>(
    states: impl ExactSizeIterator<Item = &'a SparseState>,
    features: &FeatureConfig,
    channels: usize,
    size: usize,
    device: &Device,
) -> Tensor<4> {
    let batch = states.len();
    let slot = channels * size * size;
    let mut data = vec![0.0f32; batch * slot];
    for (i, s) in states.enumerate() {
        s.write_tensor(features, &mut data[i * slot..(i + 1) * slot]);
    }
    Tensor::from_data(TensorData::new(data, [batch, channels, size, size]), device)
}

fn int_column(values: Vec<i64>, device: &Device) -> Tensor<2, Int> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n, 1]), device)
}

fn float_vector(values: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// `[B, COMPONENTS]`: each component's Q at the given per-component indices.
fn gather_components(q: &QValues, indices: &[Tensor<2, Int>; COMPONENTS]) -> Tensor<2> {
    Tensor::cat(
        (0..COMPONENTS)
            .map(|d| q.components[d].clone().gather(1, indices[d].clone()))
            .collect(),
        1,
    )
}

pub struct BatchResult {
    pub loss: f32,
    /// New priorities' basis, per sampled transition.
    pub td: Vec<f32>,
}

/// The online network with its optimizer, and the target network.
pub struct Learner {
    pub online: QNetwork,
    pub target: QNetwork,
    optimizer: ModuleOptimizer,
    config: LearningConfig,
    /// Training device (autodiff).
    device: Device,
    input: InputSpec,
}

impl Learner {
    /// `online` must live on `device` (an autodiff device).
    pub fn new(online: QNetwork, config: LearningConfig, device: Device, input: InputSpec) -> Self {
        let optimizer = AdamConfig::new()
            .with_weight_decay(Some(WeightDecayConfig::new(config.l2)))
            .init();
        Self {
            target: online.valid(),
            online,
            optimizer,
            config,
            device,
            input,
        }
    }

    pub fn update_target(&mut self) {
        self.target = self.online.valid();
    }

    fn states<'a>(
        &self,
        states: impl ExactSizeIterator<Item = &'a SparseState>,
        device: &Device,
    ) -> Tensor<4> {
        let spec = &self.input;
        state_batch(states, &spec.features, spec.channels, spec.size, device)
    }

    /// One gradient step on `batch` with importance weights `weights`.
    pub fn learn(&mut self, batch: &[&Transition], weights: &[f32]) -> BatchResult {
        let device = self.device.clone();
        let plain = device.clone().inner();
        let n = batch.len();
        let next_states = self.states(batch.iter().map(|t| &*t.next_state), &plain);

        // The next action a' (online network, or the target's own in plain DQN), its
        // components' target values q' and its component mask m'.
        let target_q = self.target.forward(next_states.clone());
        let chooser = if self.config.double_dqn {
            self.online.valid().forward(next_states)
        } else {
            target_q.clone()
        };
        let available: Vec<bool> = batch
            .iter()
            .flat_map(|t| (0..FunctionId::ALL.len()).map(move |f| t.next_available & (1 << f) == 0))
            .collect();
        let unavailable: Tensor<2, Bool> = Tensor::from_data(
            TensorData::new(available, [n, FunctionId::ALL.len()]),
            &plain,
        );
        let next_function = chooser.components[FUNCTION]
            .clone()
            .mask_fill(unavailable, f32::NEG_INFINITY)
            .argmax(1);
        let next_indices = [
            next_function.clone(),
            chooser.components[SCREEN].clone().argmax(1),
            chooser.components[SCREEN2].clone().argmax(1),
        ];
        let next_q = gather_components(&target_q, &next_indices);
        let next_mask = component_table(&plain).select(0, next_function.flatten(0, 1));

        let taken_indices = [0, 1, 2].map(|d| {
            int_column(
                batch.iter().map(|t| t.action.pixel(d) as i64).collect(),
                &device,
            )
        });
        let taken_mask: Vec<f32> = batch
            .iter()
            .flat_map(|t| used_components(t.action.function).map(|u| if u { 1.0 } else { 0.0 }))
            .collect();
        let states = self.states(batch.iter().map(|t| &*t.state), &device);
        let q = self.online.forward(states);
        let inputs = LossInputs {
            taken_q: gather_components(&q, &taken_indices),
            next_q: next_q.autodiff(),
            taken_mask: Tensor::from_data(TensorData::new(taken_mask, [n, COMPONENTS]), &device),
            next_mask: next_mask.autodiff(),
            reward: float_vector(batch.iter().map(|t| t.reward).collect(), &device),
            terminal: float_vector(
                batch
                    .iter()
                    .map(|t| if t.terminal { 1.0 } else { 0.0 })
                    .collect(),
                &device,
            ),
            weight: float_vector(weights.to_vec(), &device),
        };
        let (loss, td) = component_loss(
            self.config.loss,
            inputs,
            self.config.discount,
            self.config.huber_delta,
        );
        let grads = GradientsParams::from_grads(loss.backward(), &self.online);
        // Modules are handles to shared tensors: the clone is cheap.
        self.online = self
            .optimizer
            .step(self.config.learning_rate, self.online.clone(), grads);
        BatchResult {
            loss: loss.into_scalar::<f32>(),
            td: td.into_data().try_to_vec::<f32>().expect("f32 priorities"),
        }
    }
}
