//! Benchmarks: each measures one thing and returns a report that prints as a line of
//! text (`Display`) or as JSON (`Serialize`).
//!
//! - [`sim`]: simulation speed beside a bare-physics baseline.
//! - [`env`]: environment speed, observations included.
//! - [`train`]: training speed at a preset.
//! - [`soak`]: resident memory over a long run.
//! - [`checkpoint`]: a resumable checkpoint's size and write / read time.

pub mod checkpoint;
pub mod env;
pub mod sim;
pub mod soak;
pub mod train;

pub use checkpoint::{CheckpointReport, bench_checkpoint};
pub use env::{EnvBenchReport, bench_env};
pub use sim::{SimBenchReport, bench_sim};
pub use soak::{SoakReport, resident_mib, soak_env, soak_train};
pub use train::{TrainBenchReport, bench_train};
