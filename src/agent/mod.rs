//! The learning agent: component-action double dueling DQN with prioritized replay, in
//! burn. The device (GPU through wgpu, or the CPU) is picked at run time. Read
//! [`train`] first: it opens with the algorithm and names the function of each step.
//!
//! - [`action`]: action components, masks, screen heads.
//! - [`network`]: the Q network; [`kernels`]: its convolutions, pooling and gradient
//!   scaling on the CPU.
//! - [`greedy`]: the greedy action, one rule for acting and for the target.
//! - [`batch`]: tensors from states and transitions.
//! - [`learner`]: targets, the three loss formulas, the optimizer step.
//! - [`replay`]: replay memory with a sum tree; n-step returns.
//! - [`policy`]: epsilon-greedy acting; the trained policy as a `Player`.
//! - [`metrics`]: what `metrics.csv` records per episode, diagnostics included.
//! - [`config`]: the training configuration, its presets and TOML overrides.
//! - [`timing`]: where a training step's time goes.
//! - [`learners`]: independent learners side by side, the best-validated delivered.
//! - [`train`]: the training loop, with `options` (what a run is given), `lane` (an
//!   environment's episode in flight), `checkpoint` (saving, restoring, [`resume()`]) and
//!   `evaluation` ([`evaluate_policy`]); [`run`]: run directories and checkpoint files;
//!   [`mod@resume`]: what a checkpoint keeps to continue an interrupted run exactly.

pub mod action;
pub mod batch;
mod checkpoint;
pub mod config;
pub mod device;
mod evaluation;
pub mod greedy;
pub mod kernels;
mod lane;
pub mod learner;
pub mod learners;
pub mod metrics;
pub mod network;
mod options;
pub mod policy;
pub mod replay;
pub mod resume;
pub mod run;
#[cfg(test)]
mod test_support;
pub mod timing;
pub mod train;

pub use checkpoint::{Resumed, resume};
pub use config::{LossFormula, PRESETS, TrainConfig};
pub use device::DeviceChoice;
pub use evaluation::{Validation, evaluate_policy, validate_policy};
pub use options::TrainOptions;
pub use run::Model;
pub use train::Trainer;
