//! `scoop`: the gripper holds a scoop and scoops up a small bag lying on the table. The demo
//! starts with the scoop pitched 12° (leading edge down: the demo's R) 10 cm above the table,
//! the tcp beyond the bag so that the wrist camera sees the bag past the blade; it moves back
//! behind the bag, lowers the edge to just above the table, thrusts it under the bag with a quick forward push (peak
//! ≈ 0.5 m/s), tips the scoop back with a flick and lifts it 10 cm.
//!
//! Physics (scenes/scoop.xml): the bag is a rigid bean bag of six 11 mm spheres (58 × 40 ×
//! 22 mm, 40 g), a loose free body placed relative to the task frame at reset; friction
//! bag–scoop 0.4, bag–table 0.8. A low wooden backstop lies 3 mm beyond the bag, as one scoops
//! against the side of a tray: without it the thrust pushed the bag along the table in about a
//! quarter of the object poses (measured while building this task), with it the bag rides up
//! the blade. Tolerances: the edge passes 1.5 mm above the table (2 mm blade). Success: the bag
//! touches the scoop and its centre is ≥ 50 mm above the table.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names};
use crate::tasks::script::{to, Script};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the 12 mm handle.
const GRIP: f64 = 0.006;

/// The scoop task.
pub struct Scoop;

impl Task for Scoop {
    fn name(&self) -> &'static str {
        "scoop"
    }

    fn summary(&self) -> &'static str {
        "scoop up a small bag from the table with a held scoop"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.095,
            grip: Some(Grip { opening: GRIP }),
            high_precision: false,
            tolerances: &[
                ("scoop", "2 mm blade, 110 × 60 mm, 22 mm walls on three sides; pitched 12° (R) for the thrust"),
                ("edge", "passes 1.5 mm above the table"),
                ("bag", "six 11 mm spheres, 58 × 40 × 22 mm, 40 g; backstop 3 mm beyond it"),
            ],
            success: "bag touching the scoop with its centre ≥ 50 mm above the table",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![to("behind", 0.9), to("down", 0.5), to("thrust", 0.3), to("tilt", 0.3), to("lift", 0.8)],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Ok(Condition::All(vec![
            Condition::contact(n, "bag resting on the scoop", "bag", "tool")?,
            Condition::site_above(n, "bag lifted", "bag_center", 0.05)?,
        ]))
    }
}
