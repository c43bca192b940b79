//! Training configuration: the structures and what their values mean; named presets
//! (`presets`), overridable from a TOML file (`overrides`). Written out in full with
//! every run so that the run can be repeated exactly.

mod overrides;
mod presets;

use serde::{Deserialize, Serialize};

use crate::players::Scripted;
use crate::scenario::Scenario;
pub use presets::PRESETS;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    pub network: NetworkConfig,
    pub learning: LearningConfig,
    pub replay: ReplayConfig,
    pub exploration: ExplorationConfig,
    /// Environments stepped together (their observations form one acting batch).
    pub envs: usize,
    /// Checkpoint every this many env steps (and at the end).
    pub checkpoint_every: u64,
    /// Greedy evaluation episodes per training scenario at the end of a run.
    pub eval_episodes: u32,
    /// Greedy validation during the run, and the run delivering its best-validated model.
    #[serde(default)]
    pub validation: ValidationConfig,
}

/// Model selection by validation (as Stable-Baselines3's `EvalCallback` keeps its best
/// model): every `every` env steps and at the end, the greedy policy plays `episodes`
/// episodes per training scenario, drawn from a random stream of their own (never the
/// final evaluation's or an experiment's), and the run delivers the networks that scored
/// best, the earliest on ties. `every = 0`: off, the run delivers its last networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationConfig {
    pub every: u64,
    pub episodes: u32,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self {
            every: 0,
            episodes: 100,
        }
    }
}

impl ValidationConfig {
    pub fn enabled(&self) -> bool {
        self.every > 0
    }
}

/// The reference architecture with every size a parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// The environment's screen is set to this size (S x S feature layers).
    pub screen_size: u32,
    /// Trunk blocks in order; each runs parallel convolutions (one per kernel size, all
    /// with `filters` filters) and concatenates them. A first block with a stride f above
    /// 1 turns each f x f patch of the screen into one pixel: the rest of the network runs
    /// at S/f, and the screen branches come back to S through a sub-pixel output plus a
    /// 1x1 convolution of the input layers at full resolution (`network.rs`).
    pub trunk: Vec<ConvBlock>,
    /// Filters of the 3x3 convolution that starts the screen and screen2 branches.
    pub screen_filters: usize,
    /// Max-pool kernel (and stride) before the dense layers of value and function.
    pub pool: usize,
    /// Hidden dense layers of the value and function branches.
    pub dense: Vec<usize>,
    /// One screen head for every pointing function (the reference), or one each.
    #[serde(default)]
    pub screen_heads: ScreenHeads,
}

/// Whether select_rect's first corner, attack_screen and move_screen share one screen
/// head. Shared, a pixel's value mixes "attack here", "walk here without firing" and
/// "a rectangle corner here"; per function, each has its own head.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScreenHeads {
    #[default]
    Shared,
    PerFunction,
}

/// How the greedy action's function is chosen, when acting and for the target's a'_0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// The reference: argmax of the function head alone. The function head then values
    /// attack_screen at the pixels in the data, which while the policy never attacks are
    /// random ones: a fixed point at no_op.
    #[default]
    FunctionHead,
    /// Each function scored by the mean of its components' values at the greedy
    /// indices (the average the default target takes), the indices chosen by the acting
    /// network and valued by the target network, as double DQN does, so that the
    /// maximum over many noisy pixels does not favour the functions with most components.
    Joint,
}

impl NetworkConfig {
    /// The side of the patches the first block turns into pixels (1: none): how many
    /// times smaller than the screen the trunk's output is.
    pub fn patch(&self) -> usize {
        self.trunk.first().map_or(1, |b| b.stride)
    }

    /// The side of the trunk's output, in pixels.
    pub fn trunk_size(&self) -> usize {
        self.screen_size as usize / self.patch()
    }

    /// The scenario as this network sees it: its screen at the network's input size.
    pub fn observe(&self, scenario: &Scenario) -> Scenario {
        let mut scenario = scenario.clone();
        scenario.screen_size = self.screen_size;
        scenario
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvBlock {
    pub filters: usize,
    pub kernels: Vec<usize>,
    /// 1: "same" padding, odd kernels. s > 1 (the first block only, with the one kernel
    /// size s): each output pixel is one s x s patch of the screen, so the picture shrinks
    /// s-fold; s must divide the screen size.
    #[serde(default = "one_usize")]
    pub stride: usize,
}

fn one_usize() -> usize {
    1
}

impl ConvBlock {
    /// A block of parallel convolutions, `filters` each, one per kernel size.
    pub fn new(filters: usize, kernels: &[usize]) -> Self {
        Self {
            filters,
            kernels: kernels.to_vec(),
            stride: 1,
        }
    }

    /// The same block shrinking the picture `stride`-fold.
    pub fn strided(mut self, stride: usize) -> Self {
        self.stride = stride;
        self
    }
}

/// Named in files by serde (snake_case), and only there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossFormula {
    /// y = r + gamma * mean of the next action's used components' target values;
    /// loss = sum over used components of Huber(w (y - Q_d)).
    AvgYComparedToComponents,
    /// Same y; loss = Huber(w (y - mean of the used components' Q)).
    AvgYComparedToAvgPrediction,
    /// y_d = r + gamma * q'_d per component; loss = sum over used of Huber(w (y_d - Q_d)).
    PairwiseComponentComparison,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningConfig {
    /// Adam's step size (reference: 1e-3).
    pub learning_rate: f64,
    /// L2 penalty on the weights (Adam's weight decay; reference: 1e-5).
    pub l2: f32,
    /// gamma, per agent step (reference: 0.99).
    pub discount: f32,
    /// Transitions per learning batch (reference: 64; cpu: 32).
    pub batch_size: usize,
    /// One learning batch every this many env steps.
    pub train_every: u64,
    /// Copy the online network to the target network every this many env steps.
    pub target_update: u64,
    /// Env steps of uniformly random play before learning starts.
    pub learning_starts: u64,
    /// The target's next action chosen by the online network, valued by the target
    /// network (reference: true).
    pub double_dqn: bool,
    /// How the component values make the TD loss (reference:
    /// `avg_y_compared_to_components`).
    pub loss: LossFormula,
    /// Where the Huber loss turns from quadratic to linear, in reward units (reference: 1).
    pub huber_delta: f32,
    /// How the greedy function is chosen (reference: `function_head`).
    #[serde(default)]
    pub selection: Selection,
    /// Steps summed into one return before bootstrapping (1: the reference).
    #[serde(default = "one")]
    pub n_step: u32,
    /// The policy network a run validates and delivers is an exponential moving average
    /// of the online network (parameters and BatchNorm statistics), moved after every
    /// learning batch: avg <- decay * avg + (1 - decay) * online. Acting and the TD
    /// targets never use it. 0: off, the online network itself.
    #[serde(default)]
    pub ema_decay: f64,
}

fn one() -> u32 {
    1
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayConfig {
    /// Transitions kept; the oldest go first (reference: 60,000).
    pub capacity: usize,
    /// Sample in proportion to |TD error|^alpha instead of uniformly (reference: true).
    pub prioritized: bool,
    /// How much the priorities count: P(i) = p_i^alpha / sum p^alpha (reference: 0.6).
    pub alpha: f64,
    /// Importance-weight exponent at the start of training, annealed to 1 at the end
    /// (reference: 0.4).
    pub beta_start: f64,
    /// Added to every |TD error| so that no transition's priority reaches zero
    /// (reference: 1e-6).
    pub priority_epsilon: f64,
}

/// Prioritized replay's exponents, from [`ReplayConfig`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct PriorityConfig {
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

impl ReplayConfig {
    pub(crate) fn priorities(&self) -> Option<PriorityConfig> {
        self.prioritized.then_some(PriorityConfig {
            alpha: self.alpha,
            beta_start: self.beta_start,
            epsilon: self.priority_epsilon,
        })
    }

    /// Importance-weight exponent, annealed linearly to 1 over the run.
    pub fn beta(&self, step: u64, total: u64) -> f64 {
        let t = (step as f64 / total.max(1) as f64).min(1.0);
        self.beta_start + (1.0 - self.beta_start) * t
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplorationConfig {
    pub epsilon_start: f64,
    pub epsilon_end: f64,
    /// Epsilon moves from start to end over this fraction of the run, then stays.
    pub anneal_fraction: f64,
    #[serde(default)]
    pub schedule: Schedule,
    /// Count the anneal from the end of the random warm-up instead of from step 0.
    #[serde(default)]
    pub from_warmup_end: bool,
    /// When exploring, each pixel a random function uses is the greedy pixel (of that
    /// function's head) with this probability, else uniform: component-wise exploration,
    /// so that a function gets data at the pixels the policy would click. 0: the reference.
    #[serde(default)]
    pub keep_greedy_pixel: f64,
    /// Break exact ties between greedy values at random instead of taking the first.
    #[serde(default)]
    pub random_ties: bool,
    /// The probability that an exploring step takes the scripted `guide`'s action instead
    /// of a random one: learning off-policy from a demonstrator's actions (as DQfD's
    /// demonstrations do), so that targets the policy would rarely hit by chance, such as
    /// an enemy's pixel, are in the data. 0: the reference.
    #[serde(default)]
    pub guide_share: f64,
    /// The scripted player that guides when `guide_share` > 0.
    #[serde(default = "attack_weakest_nearest")]
    pub guide: Scripted,
}

fn attack_weakest_nearest() -> Scripted {
    Scripted::Awn
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    #[default]
    Exponential,
    Linear,
}

impl ExplorationConfig {
    /// Epsilon after `step` of `total` env steps, the first `warmup` of them random.
    pub fn epsilon(&self, step: u64, total: u64, warmup: u64) -> f64 {
        if step < warmup {
            return 1.0;
        }
        let (step, total) = if self.from_warmup_end {
            (step - warmup, total.saturating_sub(warmup))
        } else {
            (step, total)
        };
        let horizon = (self.anneal_fraction * total as f64).max(1.0);
        let t = (step as f64 / horizon).min(1.0);
        match self.schedule {
            Schedule::Exponential => {
                self.epsilon_start * (self.epsilon_end / self.epsilon_start).powf(t)
            }
            Schedule::Linear => self.epsilon_start + (self.epsilon_end - self.epsilon_start) * t,
        }
    }
}

impl TrainConfig {
    /// Values that deserialise but cannot work: (field, why).
    pub fn check(&self) -> Result<(), (String, String)> {
        let fail = |field: &str, message: &str| Err((field.to_string(), message.to_string()));
        let n = &self.network;
        if !(4..=256).contains(&n.screen_size) {
            return fail("network.screen_size", "must be 4..=256");
        }
        if n.trunk.is_empty()
            || n.trunk
                .iter()
                .any(|b| b.filters == 0 || b.kernels.is_empty())
        {
            return fail("network.trunk", "needs blocks with filters > 0 and kernels");
        }
        if n.trunk.iter().any(|b| b.stride == 0) {
            return fail("network.trunk", "stride must be positive");
        }
        if n.trunk.iter().skip(1).any(|b| b.stride != 1) {
            return fail("network.trunk", "only the first block may have a stride");
        }
        let patch = n.patch();
        let unstrided = n.trunk.iter().filter(|b| b.stride == 1);
        if unstrided.flat_map(|b| &b.kernels).any(|&k| k % 2 == 0) {
            return fail("network.trunk", "kernels must be odd (same padding)");
        }
        if patch > 1 && n.trunk[0].kernels != [patch] {
            return fail(
                "network.trunk",
                "a strided first block has the one kernel size of its stride (one patch)",
            );
        }
        if !(n.screen_size as usize).is_multiple_of(patch) {
            return fail(
                "network.trunk",
                "the first block's stride must divide screen_size",
            );
        }
        let size = n.trunk_size();
        if n.pool == 0 || n.pool > size {
            return fail(
                "network.pool",
                "must be 1..= the trunk's output size (screen_size over the strides)",
            );
        }
        if n.screen_filters == 0 || n.dense.contains(&0) {
            return fail("network.dense", "layer sizes must be positive");
        }
        let l = &self.learning;
        if l.batch_size == 0 || l.train_every == 0 || l.target_update == 0 {
            return fail(
                "learning",
                "batch_size, train_every and target_update must be positive",
            );
        }
        if l.learning_rate.is_nan() || l.learning_rate <= 0.0 || !(0.0..=1.0).contains(&l.discount)
        {
            return fail(
                "learning",
                "learning_rate must be > 0 and discount in 0..=1",
            );
        }
        if self.validation.enabled() && self.validation.episodes == 0 {
            return fail(
                "validation.episodes",
                "must be positive when validation is on",
            );
        }
        if self.replay.capacity < l.batch_size {
            return fail("replay.capacity", "must hold at least one batch");
        }
        let e = &self.exploration;
        if !(0.0 < e.epsilon_end
            && e.epsilon_end <= 1.0
            && 0.0 < e.epsilon_start
            && e.epsilon_start <= 1.0)
        {
            return fail("exploration", "epsilons must be in (0, 1]");
        }
        if !(0.0..1.0).contains(&l.ema_decay) {
            return fail("learning.ema_decay", "must be in 0..1");
        }
        if !(1..=32).contains(&l.n_step) {
            return fail("learning.n_step", "must be 1..=32");
        }
        if !(0.0..=1.0).contains(&e.keep_greedy_pixel) {
            return fail("exploration.keep_greedy_pixel", "must be in 0..=1");
        }
        if !(0.0..=1.0).contains(&e.guide_share) {
            return fail("exploration.guide_share", "must be in 0..=1");
        }
        if self.envs == 0 || self.checkpoint_every == 0 {
            return fail("envs", "envs and checkpoint_every must be positive");
        }
        Ok(())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_is_one_through_the_warm_up_and_the_end_value_from_the_anneal_s_end() {
        let exploration = TrainConfig::cpu().exploration;
        let (total, warmup) = (100_000, 2_000);
        for step in [0, 1, warmup - 1] {
            assert_eq!(exploration.epsilon(step, total, warmup), 1.0);
        }
        let end = (exploration.anneal_fraction * total as f64) as u64;
        for step in [end, end + 1, total] {
            let epsilon = exploration.epsilon(step, total, warmup);
            assert!(
                (epsilon - exploration.epsilon_end).abs() < 1e-12,
                "{step}: {epsilon}"
            );
        }
        let mut before = 1.0;
        for step in (warmup..end).step_by(997) {
            let epsilon = exploration.epsilon(step, total, warmup);
            assert!(
                epsilon <= before && epsilon > exploration.epsilon_end,
                "{step}"
            );
            before = epsilon;
        }
        // Counted from the warm-up's end, the anneal ends that much later.
        let from_warmup = ExplorationConfig {
            from_warmup_end: true,
            schedule: Schedule::Linear,
            ..exploration.clone()
        };
        let shifted = warmup + (from_warmup.anneal_fraction * (total - warmup) as f64) as u64;
        assert_eq!(
            from_warmup.epsilon(warmup, total, warmup),
            from_warmup.epsilon_start
        );
        let at_end = from_warmup.epsilon(shifted, total, warmup);
        assert!((at_end - from_warmup.epsilon_end).abs() < 1e-12);
        assert!(from_warmup.epsilon(shifted - 1_000, total, warmup) > at_end);
    }

    #[test]
    fn beta_rises_from_its_start_to_one_at_the_run_s_end_and_stays() {
        let replay = TrainConfig::reference().replay;
        assert_eq!(replay.beta(0, 1_000), replay.beta_start);
        let half = replay.beta(500, 1_000);
        assert!((half - (replay.beta_start + 1.0) / 2.0).abs() < 1e-12);
        assert_eq!(replay.beta(1_000, 1_000), 1.0);
        assert_eq!(replay.beta(5_000, 1_000), 1.0);
    }
}
