//! The sum tree under prioritized replay.

/// A binary tree over leaf priorities whose inner nodes hold the sums of their children:
/// O(log n) update and O(log n) draw of a leaf in proportion to its priority.
#[derive(Debug, Clone)]
pub(super) struct SumTree {
    capacity: usize,
    /// `nodes[1]` is the root; leaf i is `nodes[capacity + i]`.
    nodes: Vec<f64>,
}

impl SumTree {
    pub(super) fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "sum tree capacity");
        Self {
            capacity: capacity.next_power_of_two(),
            nodes: vec![0.0; 2 * capacity.next_power_of_two()],
        }
    }

    pub(super) fn total(&self) -> f64 {
        self.nodes[1]
    }

    pub(super) fn get(&self, leaf: usize) -> f64 {
        self.nodes[self.capacity + leaf]
    }

    pub(super) fn set(&mut self, leaf: usize, value: f64) {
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
    pub(super) fn fill(&mut self, leaves: &[f64]) {
        self.nodes[self.capacity..self.capacity + leaves.len()].copy_from_slice(leaves);
        for node in (1..self.capacity).rev() {
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// The leaf where the running sum of leaf values passes `mass` (0 <= mass < total).
    pub(super) fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.capacity {
            let left = self.nodes[2 * node];
            // An empty right subtree has nothing to draw: rounding must not land there.
            if mass < left || self.nodes[2 * node + 1] == 0.0 {
                node *= 2;
            } else {
                mass -= left;
                node = 2 * node + 1;
            }
        }
        node - self.capacity
    }

    /// The tree's bytes that `leaves` of its leaves account for.
    pub(super) fn bytes_for(&self, leaves: usize) -> usize {
        self.nodes.len() * std::mem::size_of::<f64>() * leaves / self.capacity
    }
}

#[cfg(test)]
mod tests {
    use super::SumTree;

    #[test]
    fn sum_tree_sums_updates_and_finds() {
        let mut tree = SumTree::new(5);
        for (i, p) in [1.0, 2.0, 3.0, 4.0, 0.0].into_iter().enumerate() {
            tree.set(i, p);
        }
        assert_eq!(tree.total(), 10.0);
        assert_eq!(tree.find(0.5), 0);
        assert_eq!(tree.find(1.0), 1);
        assert_eq!(tree.find(2.999), 1);
        assert_eq!(tree.find(3.0), 2);
        assert_eq!(tree.find(9.999), 3);
        tree.set(1, 0.5);
        assert_eq!(tree.total(), 8.5);
        assert_eq!(tree.get(1), 0.5);
        assert_eq!(tree.find(1.2), 1);
        assert_eq!(tree.find(1.6), 2);
    }
}
