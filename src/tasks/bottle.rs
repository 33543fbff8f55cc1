//! `bottle`: the gripper holds a lid (a cap) and places it onto a bottle's neck, then lets go
//! and withdraws.
//!
//! Tolerances (scenes/bottle.xml): neck radius 12 mm; the cap's 12-sided bore has a 14.5 mm
//! flat-to-flat radius, so 2.5 mm radial clearance; bore 17 mm deep. Success: the cap's centre
//! within 3 mm horizontally of the neck axis and within 2 mm of its seated height (resting on
//! the neck top), after release.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names};
use crate::tasks::script::{shift, to, Script, Seg};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the cap's 35 mm outer width.
const GRIP: f64 = 0.0175;

/// The bottle task.
pub struct Bottle;

impl Task for Bottle {
    fn name(&self) -> &'static str {
        "bottle"
    }

    fn summary(&self) -> &'static str {
        "place a held lid onto a bottle's neck and let go"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.051,
            grip: Some(Grip { opening: GRIP }),
            high_precision: false,
            tolerances: &[
                ("neck", "radius 12 mm"),
                ("cap bore", "radius 14.5 mm (12-sided, flat to flat), 17 mm deep: 2.5 mm radial clearance"),
            ],
            success:
                "cap centre within 3 mm (horizontal) of the neck axis and 2 mm of its seated height, after release",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                to("place", 1.0),
                Seg::Wait { secs: 0.2 },
                Seg::Grip { to: 0.035, secs: 0.3 },
                shift([0.0, 0.0, 0.05], 0.7),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Condition::site_in_region(n, "cap seated on the neck", "cap_center", "cap_seated")
    }
}
