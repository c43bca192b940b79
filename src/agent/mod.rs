//! The learning agent: component-action double dueling DQN with prioritized replay, in
//! burn (SPEC §6). The device (GPU through wgpu, or the CPU) is picked at run time.
//!
//! - [`action`]: action components, masks, masked argmax.
//! - [`network`]: the Q network.
//! - [`learner`]: targets, the three loss formulas, the optimizer step.
//! - [`replay`]: replay memory with a sum tree.
//! - [`policy`]: epsilon-greedy acting; the trained policy as a `Player`.
//! - [`train`]: the training loop; [`run`]: run directories and checkpoints.

pub mod action;
pub mod config;
pub mod device;
pub mod learner;
pub mod network;
pub mod policy;
pub mod replay;
pub mod run;
pub mod train;

pub use config::{LossFormula, PRESETS, TrainConfig};
pub use device::DeviceChoice;
pub use run::Model;
pub use train::{TrainOptions, Trainer, evaluate_policy};
