//! One environment's lane of the training loop: its episode in flight, the n-step
//! returns not yet stored, and how a checkpoint keeps and restores it.

use std::sync::Arc;

use super::action::{ComponentAction, available_bits};
use super::batch::InputSpec;
use super::config::LearningConfig;
use super::metrics::EpisodeTally;
use super::replay::{NStepBuffer, Transition};
use super::resume::{self, LaneState};
use crate::env::{Env, Observation, SparseState, TimeStep};

pub(super) struct Lane {
    pub(super) scenario: usize,
    /// The player's units when the current episode started.
    pub(super) units: u32,
    pub(super) observation: Arc<Observation>,
    pub(super) state: Arc<SparseState>,
    pub(super) tally: EpisodeTally,
    pending: NStepBuffer,
    /// The episode's actions so far: with the episode's start, what a resumed run plays
    /// again to stand where this one stood.
    actions: Vec<ComponentAction>,
}

impl Lane {
    pub(super) fn start(
        scenario: usize,
        first: TimeStep,
        input: &InputSpec,
        learning: &LearningConfig,
    ) -> Self {
        Self {
            scenario,
            units: first.observation.own_units,
            state: Arc::new(input.state(&first.observation)),
            observation: first.observation,
            tally: EpisodeTally::default(),
            pending: NStepBuffer::new(learning.n_step, learning.discount),
            actions: Vec::new(),
        }
    }

    /// One step taken with `action`: the transitions it completes; then the lane stands
    /// in the step's state (unless the episode ended: the caller starts the next one).
    pub(super) fn advance(
        &mut self,
        action: ComponentAction,
        step: TimeStep,
        next_state: Arc<SparseState>,
    ) -> Vec<Transition> {
        let complete = self.pending.push(
            self.state.clone(),
            action,
            step.reward,
            &next_state,
            available_bits(&step.observation.available_actions),
            step.last(),
        );
        self.actions.push(action);
        self.observation = step.observation;
        self.state = next_state;
        complete
    }

    /// The lane as a resumable checkpoint keeps it.
    pub(super) fn saved(&self, env: &Env) -> LaneState {
        LaneState {
            scenario: self.scenario,
            units: self.units,
            episode_rng: env.episode_rng().clone(),
            actions: self.actions.clone(),
            tally: self.tally.clone(),
            state_hash: resume::state_hash(&self.state),
        }
    }

    /// Plays the saved episode again in `env` (a new env of its scenario) up to where it
    /// stood, rebuilding the pending n-step returns (their transitions were stored before).
    pub(super) fn restore(
        saved: &LaneState,
        env: &mut Env,
        input: &InputSpec,
        learning: &LearningConfig,
    ) -> anyhow::Result<Self> {
        let first = env.reset_from(saved.episode_rng.clone());
        let mut lane = Self::start(saved.scenario, first, input, learning);
        for action in &saved.actions {
            let step = env.step(&action.to_action(input.size))?;
            anyhow::ensure!(
                step.outcome.is_none(),
                "an episode in flight ended early when played again"
            );
            let state = Arc::new(input.state(&step.observation));
            lane.advance(*action, step, state);
        }
        anyhow::ensure!(
            lane.units == saved.units && resume::state_hash(&lane.state) == saved.state_hash,
            "an episode in flight did not arrive where it stood when played again"
        );
        lane.tally = saved.tally.clone();
        Ok(lane)
    }
}
