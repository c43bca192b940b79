//! One learning batch: the double-DQN target with component masks, the three loss
//! formulas, new priorities, an Adam step.

use burn::module::Module;
use burn::nn::loss::HuberLossConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::tensor::{Bytes, Device, Tensor};

use super::action::COMPONENTS;
use super::batch::{InputSpec, TransitionBatch, component_mask, index_column, rows};
use super::config::{LearningConfig, LossFormula, ScreenHeads};
use super::greedy::{Greedy, GreedyRule, Ties};
use super::network::{QNetwork, QValues};
use super::replay::Transition;
use super::timing::StepTimes;

/// The per-transition inputs of the loss, on the device. Masks are 1.0 / 0.0.
struct LossInputs {
    /// `[B, COMPONENTS]`: Q_d(s, a_d) of the online network.
    taken_q: Tensor<2>,
    /// `[B, COMPONENTS]`: q'_d = Q_d(s', a'_d) of the target network.
    next_q: Tensor<2>,
    /// `[B, COMPONENTS]`: m_d, the components the taken function uses.
    taken_mask: Tensor<2>,
    /// `[B, COMPONENTS]`: m'_d, the components the next action's function uses.
    next_mask: Tensor<2>,
    /// `[B]`: the (n-step) return before bootstrapping.
    reward: Tensor<1>,
    /// `[B]`: 1.0 where s' is terminal.
    terminal: Tensor<1>,
    /// `[B]`: importance weights.
    weight: Tensor<1>,
}

/// The batch loss (a scalar) and each transition's new priority basis (mean |TD| over the
/// components its taken function uses). `discount` is gamma^n for n-step returns.
///
/// Each transition's loss is w * Huber(TD), the importance weight outside the Huber
/// function (Schaul et al.; inside, its gradient would scale with w^2). Each component's
/// loss is averaged over the transitions whose function uses it and the components'
/// averages are summed (the reference's reduction), so a batch of mostly no_op steps
/// still trains the screen heads at full strength.
fn component_loss(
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
    // y (one per transition, repeated per component) or y_d (pairwise).
    let targets = match formula {
        LossFormula::AvgYComparedToComponents | LossFormula::AvgYComparedToAvgPrediction => {
            let mean_next = (next_q * next_mask.clone()).sum_dim(1) / next_mask.sum_dim(1);
            (reward + continues * mean_next * discount).repeat_dim(1, COMPONENTS)
        }
        LossFormula::PairwiseComponentComparison => reward + continues * next_q * discount,
    };
    let td = (targets.clone() - taken_q.clone()).detach();
    let priority = ((td.abs() * taken_mask.clone()).sum_dim(1) / used.clone()).flatten(0, 1);
    let loss = match formula {
        LossFormula::AvgYComparedToAvgPrediction => {
            let y = targets.narrow(1, 0, 1);
            let mean_q = (taken_q * taken_mask).sum_dim(1) / used;
            (huber.forward_residuals(y - mean_q) * weight).mean()
        }
        _ => {
            let weighted = huber.forward_residuals(targets - taken_q) * taken_mask.clone() * weight;
            let users = taken_mask.sum_dim(0).clamp_min(1.0);
            (weighted.sum_dim(0) / users).sum()
        }
    };
    (loss, priority)
}

/// `[B, COMPONENTS]`: each component's Q at the given per-component output indices
/// (`ComponentAction::output_index`).
fn gather_components(q: &QValues, indices: [Vec<usize>; COMPONENTS], device: &Device) -> Tensor<2> {
    let columns = indices
        .into_iter()
        .enumerate()
        .map(|(d, index)| {
            let positions = index.into_iter().map(|i| q.position(d, i));
            q.components[d]
                .clone()
                .gather(1, index_column(positions, device))
        })
        .collect();
    Tensor::cat(columns, 1)
}

pub struct BatchResult {
    pub loss: f32,
    /// New priorities' basis, per sampled transition.
    pub td: Vec<f32>,
}

/// The online network with its optimizer, the target network, and the online network's
/// moving average (`ema_decay > 0`).
pub struct Learner {
    pub online: QNetwork,
    pub target: QNetwork,
    pub averaged: Option<QNetwork>,
    optimizer: ModuleOptimizer,
    config: LearningConfig,
    heads: ScreenHeads,
    /// Training device (autodiff).
    device: Device,
    input: InputSpec,
}

impl Learner {
    /// `online` must live on `device` (an autodiff device).
    pub fn new(
        online: QNetwork,
        config: LearningConfig,
        heads: ScreenHeads,
        device: Device,
        input: InputSpec,
    ) -> Self {
        let optimizer = Self::adam(&config);
        Self {
            target: online.valid(),
            averaged: (config.ema_decay > 0.0).then(|| online.valid()),
            online,
            optimizer,
            config,
            heads,
            device,
            input,
        }
    }

    fn adam(config: &LearningConfig) -> ModuleOptimizer {
        AdamConfig::new()
            .with_weight_decay(Some(WeightDecayConfig::new(config.l2)))
            .init()
    }

    /// The optimizer's state (Adam's moments and step counts) in burn's record form.
    pub fn optimizer_bytes(&self) -> anyhow::Result<Vec<u8>> {
        Ok(self
            .optimizer
            .to_record()
            .into_bytes()
            .map_err(|e| anyhow::anyhow!("cannot serialise the optimizer: {e:?}"))?
            .to_vec())
    }

    /// Continues where a checkpoint stopped: its target network, optimizer state and
    /// moving average (the online network is the one this learner was made with).
    pub fn restore(
        &mut self,
        target: QNetwork,
        optimizer: Vec<u8>,
        averaged: Option<QNetwork>,
    ) -> anyhow::Result<()> {
        let record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(optimizer))
            .map_err(|e| anyhow::anyhow!("not an optimizer state: {e:?}"))?;
        let fresh = Self::adam(&self.config);
        self.optimizer = std::mem::replace(&mut self.optimizer, fresh).load_record(record);
        self.target = target;
        self.averaged = averaged;
        Ok(())
    }

    /// The network a run validates and delivers: the moving average, else the online one.
    pub fn policy_network(&self) -> &QNetwork {
        self.averaged.as_ref().unwrap_or(&self.online)
    }

    pub fn update_target(&mut self) {
        self.target = self.online.valid();
    }

    /// The rule that picks greedy actions from this learner's networks.
    pub fn rule(&self) -> GreedyRule {
        GreedyRule::new(self.config.selection, self.heads, self.input.size)
    }

    /// What the update needs of `transitions`, on this learner's device.
    pub fn batch(&self, transitions: &[&Transition], weights: &[f32]) -> TransitionBatch {
        TransitionBatch::from_transitions(
            transitions,
            weights,
            &self.input,
            self.heads,
            &self.device,
        )
    }

    /// a' in each s' by the greedy rule, chosen by the online network in double DQN and
    /// by the target in plain DQN, valued by the target: it gives q'_d and m'_d.
    fn next_actions(&self, next_states: Tensor<4>, available: &[u8]) -> Vec<Greedy> {
        let (evaluator, chooser) = if self.config.double_dqn {
            // The two passes side by side: much of a small network's pass is one-thread
            // bookkeeping that the other core can overlap.
            let online = self.online.valid();
            rayon::join(
                || self.target.forward(next_states.clone()).rows(),
                || online.forward(next_states.clone()).rows(),
            )
        } else {
            let evaluator = self.target.forward(next_states).rows();
            (evaluator.clone(), evaluator)
        };
        let rule = self.rule();
        (chooser.iter().zip(&evaluator).zip(available))
            .map(|((chooser, evaluator), &bits)| rule.choose(chooser, evaluator, bits, Ties::First))
            .collect()
    }

    /// One gradient step on `batch`; each part's wall time is added to `times`.
    pub fn learn(&mut self, batch: TransitionBatch, times: &mut StepTimes) -> BatchResult {
        let device = &self.device;
        let next = StepTimes::time(&mut times.targets, || {
            self.next_actions(batch.next_states, &batch.next_available)
        });
        let (loss, td) = StepTimes::time(&mut times.forward, || {
            let q = self.online.forward(batch.states);
            let inputs = LossInputs {
                taken_q: gather_components(&q, batch.taken, device),
                next_q: rows(next.iter().map(|g| g.values), device),
                taken_mask: batch.taken_mask,
                next_mask: rows(
                    next.iter().map(|g| component_mask(g.action.function)),
                    device,
                ),
                reward: batch.reward,
                terminal: batch.terminal,
                weight: batch.weight,
            };
            let discount = self.config.discount.powi(self.config.n_step as i32);
            component_loss(self.config.loss, inputs, discount, self.config.huber_delta)
        });
        let grads = StepTimes::time(&mut times.backward, || {
            GradientsParams::from_grads(loss.backward(), &self.online)
        });
        StepTimes::time(&mut times.optimiser, || {
            // Modules are handles to shared tensors: the clone is cheap.
            self.online =
                self.optimizer
                    .step(self.config.learning_rate, self.online.clone(), grads);
            if let Some(averaged) = self.averaged.take() {
                self.averaged = Some(averaged.averaged_toward(&self.online, self.config.ema_decay));
            }
        });
        BatchResult {
            loss: loss.into_scalar::<f32>(),
            td: td.into_data().try_to_vec::<f32>().expect("f32 priorities"),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::TensorData;

    use super::*;
    use crate::agent::test_support::{close, values};

    fn tensor2(rows: &[[f32; 3]], device: &Device) -> Tensor<2> {
        let flat: Vec<f32> = rows.iter().flatten().copied().collect();
        Tensor::from_data(TensorData::new(flat, [rows.len(), 3]), device)
    }

    fn tensor1(values: &[f32], device: &Device) -> Tensor<1> {
        Tensor::from_data(TensorData::new(values.to_vec(), [values.len()]), device)
    }

    /// Two transitions: a select_rect (all three components used) that is not terminal,
    /// and an attack (function + screen) that is terminal. Next actions: attack, then no_op.
    fn loss_case(device: &Device) -> LossInputs {
        LossInputs {
            taken_q: tensor2(&[[1.0, 2.0, 3.0], [0.5, 4.0, 9.0]], device),
            next_q: tensor2(&[[2.0, 4.0, 100.0], [7.0, 7.0, 7.0]], device),
            taken_mask: tensor2(&[[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]], device),
            next_mask: tensor2(&[[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], device),
            reward: tensor1(&[1.0, 2.0], device),
            terminal: tensor1(&[0.0, 1.0], device),
            weight: tensor1(&[0.5, 1.0], device),
        }
    }

    fn huber(x: f32) -> f32 {
        if x.abs() <= 1.0 {
            0.5 * x * x
        } else {
            x.abs() - 0.5
        }
    }

    #[test]
    fn loss_formulas_match_hand_computed_values() {
        let device = Device::flex();
        let gamma = 0.5;
        // Transition 0: y = 1 + 0.5 * (2 + 4) / 2 = 2.5; transition 1 (terminal): y = 2.
        let cases = [
            (
                // Residuals 0: (2.5 - 1, 2.5 - 2, 2.5 - 3) at w 0.5; 1: (2 - 0.5, 2 - 4) at
                // w 1, screen2 unused. Each component: the mean of w Huber over the
                // transitions that use it (function and screen: both; screen2: transition
                // 0 alone).
                LossFormula::AvgYComparedToComponents,
                (0.5 * huber(1.5) + huber(1.5)) / 2.0
                    + (0.5 * huber(0.5) + huber(-2.0)) / 2.0
                    + 0.5 * huber(-0.5),
                vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
            ),
            (
                // 0: mean Q = 2, residual 0.5 at w 0.5; 1: mean Q over used = 2.25, -0.25.
                LossFormula::AvgYComparedToAvgPrediction,
                (0.5 * huber(0.5) + huber(-0.25)) / 2.0,
                vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
            ),
            (
                // 0: y_d = 1 + 0.5 q'_d = (2, 3, 51); 1: y_d = 2 (terminal).
                LossFormula::PairwiseComponentComparison,
                (0.5 * huber(1.0) + huber(1.5)) / 2.0
                    + (0.5 * huber(1.0) + huber(-2.0)) / 2.0
                    + 0.5 * huber(48.0),
                vec![(1.0 + 1.0 + 48.0) / 3.0, (1.5 + 2.0) / 2.0],
            ),
        ];
        for (formula, expected_loss, expected_td) in cases {
            let (loss, td) = component_loss(formula, loss_case(&device), gamma, 1.0);
            let loss = values(loss)[0];
            assert!(
                close(loss, expected_loss, 1e-5),
                "{formula:?}: loss {loss} vs {expected_loss}"
            );
            for (a, b) in values(td).iter().zip(&expected_td) {
                assert!(close(*a, *b, 1e-5), "{formula:?}: td {a} vs {b}");
            }
        }
    }
}
