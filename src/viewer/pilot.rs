//! The pilot: who plays the player's side in the viewer: a scripted player, a trained
//! model (greedy, with its Q values kept for display), or a recording's actions.

use anyhow::Context;

use crate::agent::action::{COMPONENTS, SCREEN, available_bits, screen_head};
use crate::agent::policy::Policy;
use crate::agent::run::Model;
use crate::env::{Action, Observation, SparseState};
use crate::players::Player;
use crate::scenario::Scenario;

pub enum Pilot {
    Scripted(Box<dyn Player>),
    Model {
        name: String,
        model: Box<Model>,
        /// Boxed: a policy is large beside the other variants.
        policy: Box<Policy>,
    },
    /// Per episode, the recorded actions.
    Replay(Vec<Vec<Action>>),
}

/// The action chosen for one agent step, with what a model thought of the alternatives.
#[derive(Debug, Clone)]
pub struct Choice {
    pub action: Action,
    /// The network's Q values (function, screen, screen2) for the observation.
    pub q: Option<[Vec<f32>; COMPONENTS]>,
}

impl Pilot {
    pub fn model(name: String, model: Model, scenario: &Scenario) -> anyhow::Result<Self> {
        let policy = model.policy(&model.adapt(scenario));
        Ok(Pilot::Model {
            name,
            model: Box::new(model),
            policy: Box::new(policy),
        })
    }

    pub fn name(&self) -> String {
        match self {
            Pilot::Scripted(p) => p.name().to_string(),
            Pilot::Model { name, .. } => name.clone(),
            Pilot::Replay(_) => "replay".to_string(),
        }
    }

    /// The scenario as this pilot plays it (a model at its network's screen size); a new
    /// scenario (hot reload) also rebuilds the model's policy for its features.
    pub fn adapt(&mut self, scenario: &Scenario) -> anyhow::Result<Scenario> {
        match self {
            Pilot::Model { model, policy, .. } => {
                let adapted = model.adapt(scenario);
                **policy = model.policy(&adapted);
                Ok(adapted)
            }
            _ => Ok(scenario.clone()),
        }
    }

    /// The action for step `step` of episode `episode` (both 0-based, counted within the
    /// recording), given the observation.
    pub fn decide(
        &mut self,
        obs: &Observation,
        episode: usize,
        step: usize,
    ) -> anyhow::Result<Choice> {
        match self {
            Pilot::Scripted(player) => Ok(Choice {
                action: player.act(obs),
                q: None,
            }),
            Pilot::Model { policy, .. } => {
                let spec = &policy.input;
                anyhow::ensure!(
                    obs.size == spec.size,
                    "the model takes a {0}x{0} screen, the observation is {1}x{1}",
                    spec.size,
                    obs.size
                );
                let state = SparseState::from_compact(&obs.compact(&spec.features));
                let (greedy, mut q) = policy
                    .greedy(&[&state], &[available_bits(&obs.available_actions)])
                    .pop()
                    .context("one row of Q values")?;
                // The screen heat map shows the head the chosen function reads.
                let pixels = policy.rule.pixels;
                let head = screen_head(greedy.action.function, policy.rule.heads) * pixels;
                q[SCREEN] = q[SCREEN][head..head + pixels].to_vec();
                Ok(Choice {
                    action: greedy.action.to_action(spec.size),
                    q: Some(q),
                })
            }
            Pilot::Replay(episodes) => {
                let action = episodes
                    .get(episode)
                    .and_then(|e| e.get(step))
                    .with_context(|| {
                        format!(
                            "the recording has no step {} in episode {}",
                            step + 1,
                            episode + 1
                        )
                    })?;
                Ok(Choice {
                    action: *action,
                    q: None,
                })
            }
        }
    }
}
