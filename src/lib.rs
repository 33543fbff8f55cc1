//! c2f: a MuJoCo benchmark harness reproducing *Coarse-to-Fine Imitation Learning: Robot
//! Manipulation from a Single Demonstration* (Johns, ICRA 2021).
//!
//! Layers, with dependencies pointing one way (`sim` ← `tasks` ← `learn`, `bench`; `estimate`
//! depends on nothing of ours; only `cli` sees everything):
//! - [`sim`]: the MuJoCo world, the 7-DOF arm, IK, motion primitives, wrist camera.
//! - [`learn`]: the CNNs f and g in candle, with fast CPU convolution layers.
//! - [`estimate`]: bottleneck estimators (pure math, no MuJoCo).
//! - [`config`]: typed configuration with defaults, read from YAML.
//! - [`cli`]: the `c2f` command line.

pub mod cli;
pub mod config;
pub mod error;
pub mod estimate;
pub mod learn;
pub mod sim;

pub use error::{Error, Result};
