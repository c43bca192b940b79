//! The replay memory as a resumable checkpoint keeps it.

use std::collections::HashMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{ReplayMemory, Transition};
use crate::agent::action::ComponentAction;
use crate::agent::config::PriorityConfig;
use crate::env::SparseState;

/// A stored transition with its states as indices into the snapshot's state list.
#[derive(Serialize, Deserialize)]
struct StoredTransition {
    state: u32,
    action: ComponentAction,
    reward: f32,
    next_state: u32,
    next_available: u8,
    terminal: bool,
}

/// Each shared state once, the ring's position and the sum tree's leaves (its inner sums
/// follow from them exactly).
#[derive(Serialize, Deserialize)]
struct Snapshot<S> {
    capacity: usize,
    next: usize,
    max_priority: f64,
    states: Vec<S>,
    transitions: Vec<StoredTransition>,
    leaves: Option<Vec<f64>>,
}

impl ReplayMemory {
    /// The whole memory, priorities included, in postcard's compact binary form.
    pub(crate) fn to_bytes(&self) -> anyhow::Result<Vec<u8>> {
        let mut index: HashMap<*const SparseState, u32> = HashMap::new();
        let mut states: Vec<&SparseState> = Vec::new();
        let mut transitions = Vec::with_capacity(self.len());
        for t in &self.transitions {
            let [state, next_state] = [&t.state, &t.next_state].map(|s| {
                *index.entry(Arc::as_ptr(s)).or_insert_with(|| {
                    states.push(s);
                    states.len() as u32 - 1
                })
            });
            transitions.push(StoredTransition {
                state,
                action: t.action,
                reward: t.reward,
                next_state,
                next_available: t.next_available,
                terminal: t.terminal,
            });
        }
        let leaves = self
            .priorities
            .as_ref()
            .map(|(tree, _)| (0..self.len()).map(|i| tree.get(i)).collect());
        Ok(postcard::to_stdvec(&Snapshot {
            capacity: self.capacity,
            next: self.next,
            max_priority: self.max_priority,
            states,
            transitions,
            leaves,
        })?)
    }

    /// A memory that [`to_bytes`](Self::to_bytes) wrote, refused unless it has this
    /// configuration's capacity and kind of replay.
    pub(crate) fn from_bytes(
        bytes: &[u8],
        capacity: usize,
        prioritized: Option<PriorityConfig>,
    ) -> anyhow::Result<Self> {
        let snapshot: Snapshot<SparseState> = postcard::from_bytes(bytes)?;
        anyhow::ensure!(
            snapshot.capacity == capacity,
            "it holds a replay memory of capacity {}, the configuration says {capacity}",
            snapshot.capacity
        );
        anyhow::ensure!(
            snapshot.leaves.is_some() == prioritized.is_some(),
            "its replay memory is {}, the configuration's is not",
            if prioritized.is_some() {
                "uniform"
            } else {
                "prioritized"
            }
        );
        let states: Vec<Arc<SparseState>> = snapshot.states.into_iter().map(Arc::new).collect();
        let state = |i: u32| {
            states.get(i as usize).cloned().ok_or_else(|| {
                anyhow::anyhow!("its replay memory names state {i} of {}", states.len())
            })
        };
        let mut memory = Self::new(capacity, prioritized);
        anyhow::ensure!(
            snapshot.transitions.len() <= capacity && snapshot.next < capacity,
            "its replay memory holds more than its capacity"
        );
        for t in snapshot.transitions {
            memory.transitions.push(Transition {
                state: state(t.state)?,
                action: t.action,
                reward: t.reward,
                next_state: state(t.next_state)?,
                next_available: t.next_available,
                terminal: t.terminal,
            });
        }
        memory.next = snapshot.next;
        memory.max_priority = snapshot.max_priority;
        if let (Some((tree, _)), Some(leaves)) = (&mut memory.priorities, snapshot.leaves) {
            anyhow::ensure!(
                leaves.len() == memory.transitions.len()
                    && leaves.iter().all(|p| p.is_finite() && *p >= 0.0),
                "its replay priorities do not match its transitions"
            );
            tree.fill(&leaves);
        }
        Ok(memory)
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    use super::*;
    use crate::agent::test_support::{empty_state, transition};

    #[test]
    fn a_snapshot_restores_the_ring_its_shared_states_and_its_priorities() {
        let config = Some(PriorityConfig::default());
        let mut memory = ReplayMemory::new(3, config);
        let states: Vec<Arc<SparseState>> = (0..6).map(|_| empty_state()).collect();
        // Five chained steps through a ring of three: slots hold steps 3, 4 and 2.
        for i in 0..5 {
            memory.push(Transition {
                next_state: states[i + 1].clone(),
                ..transition(&states[i], i as f32)
            });
        }
        memory.update_priorities(&[0, 2], &[4.0, 0.5]);
        let restored = ReplayMemory::from_bytes(&memory.to_bytes().unwrap(), 3, config).unwrap();
        assert_eq!((restored.len(), restored.next), (3, 2));
        assert_eq!(restored.max_priority, memory.max_priority);
        let rewards = |m: &ReplayMemory| (0..m.len()).map(|i| m.get(i).reward).collect::<Vec<_>>();
        assert_eq!(rewards(&restored), vec![3.0, 4.0, 2.0]);
        // A state that two transitions share is one state again.
        assert!(Arc::ptr_eq(
            &restored.get(2).next_state,
            &restored.get(0).state
        ));
        assert!(Arc::ptr_eq(
            &restored.get(0).next_state,
            &restored.get(1).state
        ));
        let draw = |m: &ReplayMemory| m.sample(3, 0.4, &mut Pcg64Mcg::seed_from_u64(5));
        assert_eq!(draw(&restored), draw(&memory), "the same draws and weights");

        let error = ReplayMemory::from_bytes(&memory.to_bytes().unwrap(), 4, config)
            .err()
            .expect("refused");
        assert!(error.to_string().contains("capacity 3"), "{error}");
        let error = ReplayMemory::from_bytes(&memory.to_bytes().unwrap(), 3, None)
            .err()
            .expect("refused");
        assert!(error.to_string().contains("is prioritized"), "{error}");
    }
}
