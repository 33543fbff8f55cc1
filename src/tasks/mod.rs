//! Tasks and objects: the eight everyday imitation tasks (one file each, registered in one list)
//! and the seven target-reaching objects, with their scenes, demos and success checks.
//!
//! An imitation task is one small file (`bottle.rs` … `plug.rs`) implementing [`Task`] plus its
//! scene `scenes/NAME.xml`, listed once in [`registry`]. The pieces every task shares:
//! - [`env::TaskEnv`]: a [`World`](crate::sim::World) over the task's scene with the task frame
//!   (a mocap body `fixture`), the held tool (body `tool`, weld `grasp`) and loose parts placed
//!   at reset;
//! - [`script`]: the scripted demonstrator (waypoints are named sites in the object frame) and
//!   the recorder that turns its run into a [`demo::Demo`];
//! - [`demo`]: the demonstration file (YAML) the harness uses afterwards, never the script;
//! - [`episode`]: one interaction episode from any start (the oracle's true bottleneck or an
//!   estimate), judged from the final state;
//! - [`conditions`]: the reusable success predicates.

pub mod conditions;
pub mod demo;
pub mod env;
pub mod episode;
pub mod poses;
pub mod script;
pub mod setup;

pub mod reach;

pub mod bottle;
pub mod hammer;
pub mod knife;
pub mod lid;
pub mod plate;
pub mod plug;
pub mod scoop;
pub mod screwdriver;

use crate::error::{Error, Result};
use conditions::{Condition, Names};
use script::Script;

/// How a held tool is attached while the demo runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grip {
    /// Gripper command (finger opening per side, m) that closes the fingers on the tool.
    pub opening: f64,
}

/// A task's fixed facts: placement margin, grip, precision class and the stated tolerances.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    /// Radius (m) of a circle about the task frame's origin that holds the whole fixture at any
    /// yaw; object positions are sampled this far inside the task space's edges.
    pub footprint: f64,
    /// `Some` when the task starts with a tool in the hand (body `tool`, weld `grasp`).
    pub grip: Option<Grip>,
    /// High-precision task: a start 2 cm off the bottleneck must fail (null check).
    pub high_precision: bool,
    /// The physical clearances and tolerances, as (what, value) rows for the report.
    pub tolerances: &'static [(&'static str, &'static str)],
    /// The success check in words, with its thresholds.
    pub success: &'static str,
}

/// One imitation task: its scene, demonstrator and success check.
pub trait Task: Send + Sync {
    /// Registered name; also the scene name (`scenes/NAME.xml`) and the demo file's stem.
    fn name(&self) -> &'static str;
    /// One line saying what the task is.
    fn summary(&self) -> &'static str;
    /// Placement margin, grip, precision class and tolerances.
    fn spec(&self) -> TaskSpec;
    /// The scripted demonstrator (used only by `record-demo`).
    fn script(&self) -> Script;
    /// The success check, its names resolved once against the scene.
    fn success(&self, names: &Names) -> Result<Condition>;
}

static REGISTRY: [&dyn Task; 8] = [
    &bottle::Bottle,
    &plate::Plate,
    &screwdriver::Screwdriver,
    &lid::Lid,
    &hammer::Hammer,
    &scoop::Scoop,
    &knife::Knife,
    &plug::Plug,
];

/// Every imitation task, in the paper's order (Table II).
pub fn registry() -> &'static [&'static dyn Task] {
    &REGISTRY
}

/// Every task name, in registry order.
pub fn names() -> Vec<String> {
    registry().iter().map(|t| t.name().to_string()).collect()
}

/// The task called `name`; an unknown name is an error listing the registered ones.
pub fn find(name: &str) -> Result<&'static dyn Task> {
    registry()
        .iter()
        .copied()
        .find(|t| t.name() == name)
        .ok_or_else(|| Error::UnknownTask { name: name.to_string(), available: names() })
}

/// Parses a comma-separated task list (`all` or empty = every task), in the order given; a
/// task listed twice is an error (it would count its poses twice).
pub fn parse_list(list: &str) -> Result<Vec<&'static dyn Task>> {
    let list = list.trim();
    if list.is_empty() || list == "all" {
        return Ok(registry().to_vec());
    }
    let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
    unique(&names, "--tasks")?;
    names.iter().map(|s| find(s)).collect()
}

/// Errors if a name is listed twice in a selection (`what`: the option, e.g. `--tasks`).
pub fn unique(names: &[String], what: &str) -> Result<()> {
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(Error::Invalid(format!("{what} lists '{n}' twice; list each once")));
        }
    }
    Ok(())
}
