//! Replay memory: a ring of compactly stored transitions, sampled uniformly or in
//! proportion to priority through a sum tree (`sum_tree`); the n-step returns that make
//! its transitions (`nstep`); its checkpoint form (`snapshot`).

mod nstep;
mod snapshot;
mod sum_tree;

use std::sync::Arc;

use rand::{Rng, RngExt};

use super::action::ComponentAction;
use super::config::PriorityConfig;
use crate::env::SparseState;
pub(crate) use nstep::NStepBuffer;
use sum_tree::SumTree;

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

/// A sampled batch: indices into the memory and their importance weights.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sample {
    pub(crate) indices: Vec<usize>,
    pub(crate) weights: Vec<f32>,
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
    pub(crate) fn new(capacity: usize, prioritized: Option<PriorityConfig>) -> Self {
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

    pub(crate) fn get(&self, index: usize) -> &Transition {
        &self.transitions[index]
    }

    /// Stores a transition with the highest priority seen so far (so it is replayed soon),
    /// overwriting the oldest once full.
    pub(crate) fn push(&mut self, transition: Transition) {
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
    pub(crate) fn sample(&self, batch: usize, beta: f64, rng: &mut impl Rng) -> Sample {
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
    pub(crate) fn update_priorities(&mut self, indices: &[usize], td: &[f32]) {
        let Some((tree, config)) = &mut self.priorities else {
            return;
        };
        for (&i, &e) in indices.iter().zip(td) {
            let p = e.abs() as f64 + config.epsilon;
            self.max_priority = self.max_priority.max(p);
            tree.set(i, p.powf(config.alpha));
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
            + self
                .priorities
                .as_ref()
                .map_or(0, |(tree, _)| tree.bytes_for(self.len()))
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    use super::*;
    use crate::agent::test_support::{close, empty_state, transition};

    /// Probability that one draw picks `index` (prioritized), or 1/N (uniform).
    fn probability(memory: &ReplayMemory, index: usize) -> f64 {
        match &memory.priorities {
            Some((tree, _)) => tree.get(index) / tree.total(),
            None => 1.0 / memory.len() as f64,
        }
    }

    #[test]
    fn prioritized_sampling_is_proportional_to_priority_alpha() {
        let config = PriorityConfig {
            alpha: 0.6,
            beta_start: 0.4,
            epsilon: 0.0,
        };
        let mut memory = ReplayMemory::new(4, Some(config));
        let state = empty_state();
        for _ in 0..4 {
            memory.push(transition(&state, 0.0));
        }
        let td = [1.0f32, 2.0, 4.0, 8.0];
        memory.update_priorities(&[0, 1, 2, 3], &td);
        let mass: Vec<f64> = td.iter().map(|&e| (e as f64).powf(0.6)).collect();
        let total: f64 = mass.iter().sum();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut counts = [0u32; 4];
        let draws = 100_000;
        for _ in 0..draws / 32 {
            for i in memory.sample(32, 0.4, &mut rng).indices {
                counts[i] += 1;
            }
        }
        let n: u32 = counts.iter().sum();
        for i in 0..4 {
            let expected = mass[i] / total;
            let seen = counts[i] as f64 / n as f64;
            assert!(
                (seen - expected).abs() < 0.01,
                "index {i}: drawn {seen:.4}, expected {expected:.4}"
            );
            assert!((probability(&memory, i) - expected).abs() < 1e-9);
        }
    }

    #[test]
    fn batches_are_stratified_and_weights_normalised() {
        let mut memory = ReplayMemory::new(8, Some(PriorityConfig::default()));
        let state = empty_state();
        for _ in 0..8 {
            memory.push(transition(&state, 0.0));
        }
        // Equal priorities: stratified sampling of 8 from 8 takes each index exactly once.
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        let mut indices = memory.sample(8, 0.4, &mut rng).indices;
        indices.sort();
        assert_eq!(indices, (0..8).collect::<Vec<_>>());

        memory.update_priorities(
            &[0, 1, 2, 3, 4, 5, 6, 7],
            &[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 9.0],
        );
        let beta = 0.5;
        let sample = memory.sample(8, beta, &mut rng);
        let raw = |i: usize| (8.0 * probability(&memory, i)).powf(-beta);
        let max = sample.indices.iter().map(|&i| raw(i)).fold(0.0, f64::max);
        for (&i, &w) in sample.indices.iter().zip(&sample.weights) {
            assert!(close(w, (raw(i) / max) as f32, 1e-5), "weight of {i}");
        }
        assert!(sample.weights.contains(&1.0));
        assert!(sample.weights.iter().all(|&w| w > 0.0 && w <= 1.0));
    }

    #[test]
    fn new_transitions_get_the_maximum_priority() {
        let mut memory = ReplayMemory::new(3, Some(PriorityConfig::default()));
        let state = empty_state();
        memory.push(transition(&state, 0.0));
        memory.push(transition(&state, 0.0));
        memory.update_priorities(&[0, 1], &[5.0, 0.1]);
        memory.push(transition(&state, 0.0));
        assert!(close(
            probability(&memory, 2) as f32,
            probability(&memory, 0) as f32,
            1e-6
        ));
        // Full: the oldest slot is overwritten.
        memory.push(transition(&state, 7.0));
        assert_eq!(memory.len(), 3);
        assert_eq!(memory.get(0).reward, 7.0);
    }
}
