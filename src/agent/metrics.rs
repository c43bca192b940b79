//! What `metrics.csv` records of each training episode, diagnostics included: enough to
//! see a model collapse to the idle player without running an evaluation.

use serde::{Deserialize, Serialize};

use super::action::COMPONENTS;
use super::policy::Decision;
use crate::env::{FunctionId, Observation};
use crate::sim::Outcome;

/// One finished episode, as `metrics.csv` has it.
#[derive(Debug, Clone, Serialize)]
pub struct MetricsRow {
    pub env_step: u64,
    pub episode: u64,
    pub scenario: String,
    pub reward: f32,
    pub outcome: Outcome,
    pub length: u32,
    /// The player's units at the episode's start (reward scales with it).
    pub units: u32,
    pub epsilon: f64,
    /// Mean loss of the learning batches since the previous episode ended (empty before
    /// learning starts).
    pub mean_loss: Option<f32>,
    /// Mean score of the greedy function over the episode's greedy steps.
    pub mean_q: Option<f32>,
    pub no_op: f32,
    pub select_rect: f32,
    pub select_army: f32,
    pub attack_screen: f32,
    pub move_screen: f32,
    /// Share of the episode's attack_screen clicks (greedy or random) on an enemy pixel.
    pub attack_on_enemy: Option<f32>,
    /// Score of select_army minus score of no_op in the episode's first state: the
    /// no-op fixed point shows as a gap near or below zero.
    pub select_army_gap: f32,
    /// Mean over the episode's steps of each head's Q spread (max - min in the state).
    pub function_spread: f32,
    pub screen_spread: f32,
    pub screen2_spread: f32,
    /// Share of the episode's steps at which the greedy action's function was each one,
    /// explored steps included (what the policy would have done).
    pub greedy_no_op: f32,
    pub greedy_select_rect: f32,
    pub greedy_select_army: f32,
    pub greedy_attack_screen: f32,
    pub greedy_move_screen: f32,
}

/// What an environment has done in its current episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeTally {
    reward: f32,
    length: u32,
    functions: [u32; FunctionId::ALL.len()],
    greedy_functions: [u32; FunctionId::ALL.len()],
    q_sum: f64,
    q_steps: u32,
    attacks: u32,
    attacks_on_enemy: u32,
    select_army_gap: f32,
    spread_sum: [f64; COMPONENTS],
    /// Losses of the learner updates made while this episode ran (every lane's episode
    /// shares them: one learner serves all).
    loss_sum: f64,
    loss_updates: u32,
}

impl EpisodeTally {
    /// One step: the decision taken in `observation` and the reward it brought.
    pub fn count(
        &mut self,
        decision: &Decision,
        reward: f32,
        observation: &Observation,
        size: usize,
    ) {
        let greedy = &decision.greedy;
        if self.length == 0 {
            let score = |f: FunctionId| greedy.scores[f.index()];
            self.select_army_gap = score(FunctionId::SelectArmy) - score(FunctionId::NoOp);
        }
        self.reward += reward;
        self.length += 1;
        self.functions[decision.action.function as usize] += 1;
        self.greedy_functions[greedy.action.function as usize] += 1;
        if !decision.explored {
            self.q_sum += greedy.scores[greedy.action.function as usize] as f64;
            self.q_steps += 1;
        }
        for (sum, spread) in self.spread_sum.iter_mut().zip(decision.spread) {
            *sum += spread as f64;
        }
        if decision.action.function_id() == FunctionId::AttackScreen {
            let point = decision.action.screen_point(size);
            self.attacks += 1;
            self.attacks_on_enemy += u32::from(observation.shows_enemy_at(point));
        }
    }
}

/// Where an episode happened, for its metrics row.
pub struct EpisodeContext {
    pub env_step: u64,
    pub episode: u64,
    pub scenario: String,
    /// The player's units at the episode's start.
    pub units: u32,
    pub epsilon: f64,
}

impl EpisodeTally {
    /// A learner update made while this episode ran.
    pub fn count_update(&mut self, loss: f32) {
        self.loss_sum += loss as f64;
        self.loss_updates += 1;
    }

    /// The metrics row of the finished episode.
    pub fn record(self, at: EpisodeContext, outcome: Outcome) -> MetricsRow {
        let steps = self.length.max(1) as f32;
        let share = |f: FunctionId| self.functions[f.index()] as f32 / steps;
        let greedy_share = |f: FunctionId| self.greedy_functions[f.index()] as f32 / steps;
        let spread = |d: usize| (self.spread_sum[d] / steps as f64) as f32;
        MetricsRow {
            env_step: at.env_step,
            episode: at.episode,
            scenario: at.scenario,
            reward: self.reward,
            outcome,
            length: self.length,
            units: at.units,
            epsilon: at.epsilon,
            mean_loss: (self.loss_updates > 0)
                .then(|| (self.loss_sum / self.loss_updates as f64) as f32),
            mean_q: (self.q_steps > 0).then(|| (self.q_sum / self.q_steps as f64) as f32),
            no_op: share(FunctionId::NoOp),
            select_rect: share(FunctionId::SelectRect),
            select_army: share(FunctionId::SelectArmy),
            attack_screen: share(FunctionId::AttackScreen),
            move_screen: share(FunctionId::MoveScreen),
            attack_on_enemy: (self.attacks > 0)
                .then(|| self.attacks_on_enemy as f32 / self.attacks as f32),
            select_army_gap: self.select_army_gap,
            function_spread: spread(0),
            screen_spread: spread(1),
            screen2_spread: spread(2),
            greedy_no_op: greedy_share(FunctionId::NoOp),
            greedy_select_rect: greedy_share(FunctionId::SelectRect),
            greedy_select_army: greedy_share(FunctionId::SelectArmy),
            greedy_attack_screen: greedy_share(FunctionId::AttackScreen),
            greedy_move_screen: greedy_share(FunctionId::MoveScreen),
        }
    }
}
