//! Where a training step's wall time goes, summed part by part (`bench train` reports it).

use std::time::{Duration, Instant};

use serde::Serialize;

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepTimes {
    /// The acting network's forward pass and the epsilon-greedy choice for all envs.
    pub acting: Duration,
    /// Stepping the environments and encoding their observations.
    pub env: Duration,
    /// Storing transitions, sampling batches, updating priorities.
    pub replay: Duration,
    /// Building the batch's input tensors (s and s').
    pub inputs: Duration,
    /// The target side: both networks' forward passes on s' and the greedy a'.
    pub targets: Duration,
    /// The online network's forward pass on s and the loss.
    pub forward: Duration,
    pub backward: Duration,
    /// Adam's step (and the moving average, if on).
    pub optimiser: Duration,
}

impl StepTimes {
    /// Runs `work`, adding its wall time to `part`.
    pub(crate) fn time<T>(part: &mut Duration, work: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let result = work();
        *part += start.elapsed();
        result
    }

    /// The parts by name, in order.
    pub fn parts(&self) -> [(&'static str, Duration); 8] {
        [
            ("acting", self.acting),
            ("env", self.env),
            ("replay", self.replay),
            ("inputs", self.inputs),
            ("targets", self.targets),
            ("forward", self.forward),
            ("backward", self.backward),
            ("optimiser", self.optimiser),
        ]
    }

    /// Each part's time from `earlier` to `self`.
    pub fn since(&self, earlier: &StepTimes) -> StepTimes {
        let d = |now: Duration, then: Duration| now.saturating_sub(then);
        StepTimes {
            acting: d(self.acting, earlier.acting),
            env: d(self.env, earlier.env),
            replay: d(self.replay, earlier.replay),
            inputs: d(self.inputs, earlier.inputs),
            targets: d(self.targets, earlier.targets),
            forward: d(self.forward, earlier.forward),
            backward: d(self.backward, earlier.backward),
            optimiser: d(self.optimiser, earlier.optimiser),
        }
    }
}
