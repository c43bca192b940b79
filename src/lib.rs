//! skirmish: StarCraft II-style combat micro for deep reinforcement learning, without
//! StarCraft II.
//!
//! - [`agent`]: the component-action DQN in burn (network, replay, learning, training).
//! - [`scenario`]: unit types and scenarios as asset files.
//! - [`sim`]: the deterministic headless combat simulator (Bevy ECS + rapier2d).
//! - [`env`]: the PySC2-shaped environment (feature layers, actions, reward, `VecEnv`).
//! - [`players`]: the `Player` trait and the scripted baselines.
//! - [`eval`]: score tables of players on scenarios.
//! - [`experiment`]: experiment files, their jobs (here or on a cluster) and reports.
//! - [`bench`]: benchmarks of the simulation, environment, training, memory and checkpoints.
//! - [`fuzz`]: random and malformed actions with the invariants checked after every step.
//! - [`recording`]: episode files that replay bit-exactly.
//! - [`stable_hash`]: the hash of everything stored or compared across runs.
//! - `viewer` (feature `viewer`): the windowed viewer (`watch`, `replay`).

pub mod agent;
pub mod bench;
pub mod env;
pub mod eval;
pub mod experiment;
pub mod fuzz;
pub mod players;
pub mod recording;
pub mod scenario;
pub mod sim;
pub mod stable_hash;
#[cfg(feature = "viewer")]
pub mod viewer;
