//! n-step returns: an environment's steps become transitions n rewards later.

use std::collections::VecDeque;
use std::sync::Arc;

use super::Transition;
use crate::agent::action::ComponentAction;
use crate::env::SparseState;

/// One environment's steps not yet stored: n-step returns need the n rewards after a
/// step before that step's transition exists.
#[derive(Debug, Clone)]
pub(crate) struct NStepBuffer {
    n: usize,
    discount: f32,
    /// (state, action, reward) of the steps whose transition is not yet complete.
    pending: VecDeque<(Arc<SparseState>, ComponentAction, f32)>,
}

impl NStepBuffer {
    pub(crate) fn new(n: u32, discount: f32) -> Self {
        Self {
            n: n.max(1) as usize,
            discount,
            pending: Default::default(),
        }
    }

    /// The transitions one step of the environment completes: the step n back (with
    /// the return r_t + gamma r_t+1 + ... + gamma^(n-1) r_t+n-1 and s_t+n), or, when the
    /// episode ended, every pending step with the rewards up to the end.
    pub(crate) fn push(
        &mut self,
        state: Arc<SparseState>,
        action: ComponentAction,
        reward: f32,
        next_state: &Arc<SparseState>,
        next_available: u8,
        terminal: bool,
    ) -> Vec<Transition> {
        self.pending.push_back((state, action, reward));
        let mut complete = Vec::new();
        while self.pending.len() == self.n || (terminal && !self.pending.is_empty()) {
            let reward = self
                .pending
                .iter()
                .rev()
                .fold(0.0, |later, (_, _, r)| r + self.discount * later);
            let (state, action, _) = self.pending.pop_front().expect("a pending step");
            complete.push(Transition {
                state,
                action,
                reward,
                next_state: next_state.clone(),
                next_available,
                terminal,
            });
        }
        complete
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::test_support::{close, empty_state};

    #[test]
    fn n_step_returns_sum_discounted_rewards_and_flush_at_the_end() {
        let states: Vec<Arc<SparseState>> = (0..6).map(|_| empty_state()).collect();
        let action = ComponentAction {
            function: 0,
            screen: 0,
            screen2: 0,
        };
        let mut buffer = NStepBuffer::new(3, 0.5);
        let mut stored = Vec::new();
        for t in 0..5 {
            let terminal = t == 4;
            stored.extend(buffer.push(
                states[t].clone(),
                action,
                (t + 1) as f32,
                &states[t + 1],
                0b1,
                terminal,
            ));
            if t < 2 {
                assert!(stored.is_empty(), "no transition before 3 rewards");
            }
        }
        // Rewards 1..=5, episode ends after the fifth step.
        let expected = [
            (1.0 + 0.5 * 2.0 + 0.25 * 3.0, 3, false),
            (2.0 + 0.5 * 3.0 + 0.25 * 4.0, 4, false),
            (3.0 + 0.5 * 4.0 + 0.25 * 5.0, 5, true),
            (4.0 + 0.5 * 5.0, 5, true),
            (5.0, 5, true),
        ];
        assert_eq!(stored.len(), expected.len());
        for (i, (t, (reward, next, terminal))) in stored.iter().zip(expected).enumerate() {
            assert!(Arc::ptr_eq(&t.state, &states[i]));
            assert!(Arc::ptr_eq(&t.next_state, &states[next]), "transition {i}");
            assert!(
                close(t.reward, reward, 1e-6),
                "transition {i}: {}",
                t.reward
            );
            assert_eq!(t.terminal, terminal);
        }
    }
}
