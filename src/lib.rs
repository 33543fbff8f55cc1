//! c2f: a MuJoCo benchmark harness reproducing *Coarse-to-Fine Imitation Learning: Robot
//! Manipulation from a Single Demonstration* (Johns, ICRA 2021).
//!
//! Layers, with dependencies pointing one way (`sim` ← `tasks` ← `learn`, `bench`; `estimate`
//! depends on nothing of ours; only `cli` sees everything):
//! - [`sim`]: the MuJoCo world, the 7-DOF arm, IK, motion primitives, wrist camera.
//! - [`learn`]: the CNNs f and g in candle, with fast CPU convolution layers.
//! - [`tasks`]: the eight imitation tasks and seven reaching objects.
//! - [`estimate`]: bottleneck estimators (pure math, no MuJoCo).
//! - [`config`]: typed configuration with defaults, read from YAML.
//! - [`files`]: atomic writes of everything the harness produces.
//! - [`bench`]: the benchmarks that regenerate Tables I and II.
//! - [`cli`]: the `c2f` command line.

pub mod bench;
pub mod cli;
pub mod config;
pub mod error;
pub mod estimate;
pub mod files;
pub mod learn;
pub mod sim;
pub mod tasks;

pub use error::{Error, Result};

/// Derives a sub-seed from a run seed and a name (objects, tasks, episodes), so that every part
/// of a run has its own reproducible random stream.
pub fn cli_seed(seed: u64, name: &str) -> u64 {
    name.bytes().fold(seed ^ 0xB0771E, |h, b| h.wrapping_mul(0x100000001B3).wrapping_add(b as u64))
}
