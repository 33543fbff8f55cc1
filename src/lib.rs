//! c2f: a MuJoCo benchmark harness reproducing *Coarse-to-Fine Imitation Learning: Robot
//! Manipulation from a Single Demonstration* (Johns, ICRA 2021).
//!
//! Layers, with dependencies pointing one way (`sim` ← `tasks` ← `learn` ← `bench` ← `report`;
//! `estimate` depends on nothing of ours; `files`, `hash` and `cache` are utilities every layer
//! may use; only `cli` sees everything):
//! - [`sim`]: the MuJoCo world, the 7-DOF arm, IK, motion primitives, wrist camera.
//! - [`tasks`]: the eight imitation tasks and seven reaching objects, and their [`tasks::setup`].
//! - [`learn`]: datasets D and E, the CNNs f and g in candle, with fast CPU convolution layers.
//! - [`estimate`]: bottleneck estimators (pure math, no MuJoCo).
//! - [`bench`]: the experiment engine (units, seeds, shards) and the runs behind Tables I and II.
//! - [`report`]: the result files (one writer for both tables), the paper's numbers, the figure.
//! - [`envs`]: the tasks and reaching objects as step-able environments (the Python package's
//!   Gymnasium environments wrap them).
//! - [`config`]: typed configuration with defaults, read from YAML.
//! - [`cache`]: the one verified, locked cache of work units.
//! - [`files`]: atomic writes of everything the harness produces; [`hash`]: keys and sub-seeds;
//!   [`validate`]: range checks of configuration values; [`paths`]: where the data is found.
//! - [`cli`]: the `c2f` command line.

pub mod bench;
pub mod cache;
pub mod cli;
pub mod config;
pub mod envs;
pub mod error;
pub mod estimate;
pub mod files;
pub mod hash;
pub mod learn;
pub mod par;
pub mod paths;
pub mod report;
pub mod seeds;
pub mod sim;
pub mod tasks;
pub mod validate;

pub use error::{Error, Result};
