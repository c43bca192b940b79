//! Replay memory: a ring of compactly stored transitions, sampled uniformly or in
//! proportion to priority through a sum tree.

use std::collections::HashMap;
use std::sync::Arc;

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::action::ComponentAction;
use crate::env::SparseState;

/// One stored step. States are shared: a step's `next_state` is the next step's `state`.
#[derive(Debug, Clone)]
pub struct Transition {
    pub state: Arc<SparseState>,
    pub action: ComponentAction,
    pub reward: f32,
    pub next_state: Arc<SparseState>,
    /// Functions available in `next_state`, one bit per `FunctionId::ALL` index.
    pub next_available: u8,
    pub terminal: bool,
}

/// A binary tree over leaf priorities whose inner nodes hold the sums of their children:
/// O(log n) update and O(log n) draw of a leaf in proportion to its priority.
#[derive(Debug, Clone)]
pub struct SumTree {
    capacity: usize,
    /// `nodes[1]` is the root; leaf i is `nodes[capacity + i]`.
    nodes: Vec<f64>,
}

impl SumTree {
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "sum tree capacity");
        Self {
            capacity: capacity.next_power_of_two(),
            nodes: vec![0.0; 2 * capacity.next_power_of_two()],
        }
    }

    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    pub fn get(&self, leaf: usize) -> f64 {
        self.nodes[self.capacity + leaf]
    }

    pub fn set(&mut self, leaf: usize, value: f64) {
        assert!(value >= 0.0 && value.is_finite(), "priority {value}");
        let mut node = self.capacity + leaf;
        self.nodes[node] = value;
        while node > 1 {
            node /= 2;
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// Sets the first `leaves.len()` leaves at once, the sums bottom up: the same tree as
    /// setting them one by one, since every inner node is the sum of its two children.
    pub fn fill(&mut self, leaves: &[f64]) {
        self.nodes[self.capacity..self.capacity + leaves.len()].copy_from_slice(leaves);
        for node in (1..self.capacity).rev() {
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// The leaf where the running sum of leaf values passes `mass` (0 <= mass < total).
    pub fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.capacity {
            let left = self.nodes[2 * node];
            if mass < left || self.nodes[2 * node + 1] == 0.0 {
                node *= 2;
            } else {
                mass -= left;
                node = 2 * node + 1;
            }
        }
        node - self.capacity
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PriorityConfig {
    /// P(i) = p_i^alpha / sum p^alpha.
    pub alpha: f64,
    /// Importance-weight exponent at the start of training, annealed to 1 at the end.
    pub beta_start: f64,
    /// Added to every |TD| so no transition's priority reaches zero.
    pub epsilon: f64,
}

impl Default for PriorityConfig {
    fn default() -> Self {
        Self {
            alpha: 0.6,
            beta_start: 0.4,
            epsilon: 1e-6,
        }
    }
}

/// A sampled batch: indices into the memory and their importance weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub indices: Vec<usize>,
    pub weights: Vec<f32>,
}

pub struct ReplayMemory {
    capacity: usize,
    transitions: Vec<Transition>,
    /// Where the next transition goes once the ring is full.
    next: usize,
    /// `None`: uniform replay.
    priorities: Option<(SumTree, PriorityConfig)>,
    max_priority: f64,
}

impl ReplayMemory {
    pub fn new(capacity: usize, prioritized: Option<PriorityConfig>) -> Self {
        Self {
            capacity,
            transitions: Vec::with_capacity(capacity.min(1 << 16)),
            next: 0,
            priorities: prioritized.map(|config| (SumTree::new(capacity), config)),
            max_priority: 1.0,
        }
    }

    pub fn len(&self) -> usize {
        self.transitions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    pub fn get(&self, index: usize) -> &Transition {
        &self.transitions[index]
    }

    /// Stores a transition with the highest priority seen so far (so it is replayed soon),
    /// overwriting the oldest once full.
    pub fn push(&mut self, transition: Transition) {
        let slot = if self.transitions.len() < self.capacity {
            self.transitions.push(transition);
            self.transitions.len() - 1
        } else {
            self.transitions[self.next] = transition;
            self.next
        };
        self.next = (slot + 1) % self.capacity;
        if let Some((tree, config)) = &mut self.priorities {
            tree.set(slot, self.max_priority.powf(config.alpha));
        }
    }

    /// `batch` indices and weights. Prioritized: stratified, one draw from each of
    /// `batch` equal slices of the total priority mass, weights (N P(i))^-beta divided
    /// by the batch maximum. Uniform: with replacement, weights 1.
    pub fn sample(&self, batch: usize, beta: f64, rng: &mut impl Rng) -> Sample {
        assert!(!self.is_empty(), "sampling an empty replay memory");
        let n = self.len();
        let Some((tree, _)) = &self.priorities else {
            return Sample {
                indices: (0..batch).map(|_| rng.random_range(0..n)).collect(),
                weights: vec![1.0; batch],
            };
        };
        let total = tree.total();
        let segment = total / batch as f64;
        let indices: Vec<usize> = (0..batch)
            .map(|k| {
                let mass = segment * (k as f64 + rng.random::<f64>());
                tree.find(mass.min(total * (1.0 - f64::EPSILON))).min(n - 1)
            })
            .collect();
        let raw: Vec<f64> = indices
            .iter()
            .map(|&i| (n as f64 * tree.get(i) / total).powf(-beta))
            .collect();
        let max = raw.iter().copied().fold(f64::MIN_POSITIVE, f64::max);
        Sample {
            indices,
            weights: raw.iter().map(|w| (w / max) as f32).collect(),
        }
    }

    /// New priorities (|TD| based) for replayed transitions; no-op for uniform replay.
    pub fn update_priorities(&mut self, indices: &[usize], td: &[f32]) {
        let Some((tree, config)) = &mut self.priorities else {
            return;
        };
        for (&i, &e) in indices.iter().zip(td) {
            let p = e.abs() as f64 + config.epsilon;
            self.max_priority = self.max_priority.max(p);
            tree.set(i, p.powf(config.alpha));
        }
    }

    /// Probability that one draw picks `index` (prioritized), or 1/N (uniform).
    pub fn probability(&self, index: usize) -> f64 {
        match &self.priorities {
            Some((tree, _)) => tree.get(index) / tree.total(),
            None => 1.0 / self.len() as f64,
        }
    }

    /// Bytes held for the stored transitions: their states (shared ones counted once),
    /// the records themselves and their share of the sum tree.
    pub fn bytes(&self) -> usize {
        let states: usize = self
            .transitions
            .iter()
            .map(|t| t.next_state.bytes() + 2 * std::mem::size_of::<usize>())
            .sum();
        states
            + self.transitions.len() * std::mem::size_of::<Transition>()
            + self.priorities.as_ref().map_or(0, |(t, _)| {
                t.nodes.len() * std::mem::size_of::<f64>() * self.len() / t.capacity
            })
    }
}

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

/// The memory as a resumable checkpoint keeps it: each shared state once, the ring's
/// position and the sum tree's leaves (its inner sums follow from them exactly).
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
    pub fn to_bytes(&self) -> anyhow::Result<Vec<u8>> {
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
    pub fn from_bytes(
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

/// One environment's steps not yet stored: n-step returns need the n rewards after a
/// step before that step's transition exists.
#[derive(Debug, Clone)]
pub struct NStepBuffer {
    n: usize,
    discount: f32,
    /// (state, action, reward) of the steps whose transition is not yet complete.
    pending: std::collections::VecDeque<(Arc<SparseState>, ComponentAction, f32)>,
}

impl NStepBuffer {
    pub fn new(n: u32, discount: f32) -> Self {
        Self {
            n: n.max(1) as usize,
            discount,
            pending: Default::default(),
        }
    }

    /// The transitions one step of the environment completes: the step n back (with
    /// the return r_t + gamma r_t+1 + ... + gamma^(n-1) r_t+n-1 and s_t+n), or, when the
    /// episode ended, every pending step with the rewards up to the end.
    pub fn push(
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
