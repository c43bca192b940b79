//! The PySC2-shaped environment over one simulation: feature-layer observations,
//! function + screen-point actions, available-action masks, LTD2 reward, `TimeStep`s.
//! Knows nothing of learning frameworks: tensors are plain `Vec<f32>`.
//!
//! - `screen`, `features`: the camera, rasterised feature layers, their channels;
//! - `action`: PySC2's functions and screen points, validated;
//! - `reward`: LTD2 and its variants;
//! - `environment`: [`Env`], one simulation stepped as PySC2 steps;
//! - `vec_env`, `lockstep`: [`VecEnv`], environments stepped together, each share of them
//!   on the same thread every call.

mod action;
mod environment;
mod features;
mod lockstep;
mod reward;
mod screen;
mod vec_env;

pub use action::{Action, ActionError, FunctionId, Point};
pub use environment::{Env, Observation, StepType, TimeStep};
pub use features::{CompactState, SparseState, channels, patch_position};
pub use reward::RewardScale;
pub use screen::{
    Camera, Layer, PLAYER_ENEMY, PLAYER_SELF, PixelMap, display_points, feature_layers,
};
pub use vec_env::{VecEnv, env_seed};
