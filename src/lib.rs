//! skirmish: StarCraft II-style combat micro for deep reinforcement learning, without
//! StarCraft II.
//!
//! - [`scenario`]: unit types and scenarios as asset files.
//! - [`sim`]: the deterministic headless combat simulator (Bevy ECS + rapier2d).
//! - [`bench`]: the simulation benchmark and its bare-physics baseline.

pub mod bench;
pub mod scenario;
pub mod sim;
