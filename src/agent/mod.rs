//! The learning agent: component-action double dueling DQN with prioritized replay, in
//! burn. The device (GPU through wgpu, or the CPU) is picked at run time. Read
//! [`train`] first: it opens with the algorithm and names the function of each step.
//!
//! - [`action`]: action components, masks, screen heads.
//! - [`network`]: the Q network.
//! - [`greedy`]: the greedy action, one rule for acting and for the target.
//! - [`batch`]: tensors from states and transitions.
//! - [`learner`]: targets, the three loss formulas, the optimizer step.
//! - [`replay`]: replay memory with a sum tree.
//! - [`policy`]: epsilon-greedy acting; the trained policy as a `Player`.
//! - [`metrics`]: what `metrics.csv` records per episode, diagnostics included.
//! - [`train`]: the training loop; [`run`]: run directories and checkpoints;
//!   [`resume`]: what a checkpoint keeps to continue an interrupted run exactly.

pub mod action;
pub mod batch;
pub mod config;
pub mod device;
pub mod greedy;
pub mod learner;
pub mod metrics;
pub mod network;
pub mod policy;
pub mod replay;
pub mod resume;
pub mod run;
pub mod train;

pub use config::{LossFormula, PRESETS, TrainConfig};
pub use device::DeviceChoice;
pub use run::Model;
pub use train::{Resumed, TrainOptions, Trainer, evaluate_policy, resume};
