//! `knife`: the gripper holds a wooden knife and inserts it into the middle slot of a knife
//! rack, then lets go and withdraws. The rack is one uniform colour, as in the paper.
//!
//! Tolerances (scenes/knife.xml): blade 2 mm thick, 20 mm wide, 100 mm long; slots 5 mm wide,
//! 30 mm long, 80 mm deep, so 1.5 mm clearance per side across the blade and 5 mm per end
//! along it. Success: the blade tip at least 50 mm deep inside the middle slot after release.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names};
use crate::tasks::script::{shift, to, Script, Seg};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the 16 mm handle.
const GRIP: f64 = 0.008;

/// The knife task.
pub struct Knife;

impl Task for Knife {
    fn name(&self) -> &'static str {
        "knife"
    }

    fn summary(&self) -> &'static str {
        "insert a held knife into the middle slot of a uniformly coloured rack"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.062,
            grip: Some(Grip { opening: GRIP }),
            high_precision: true,
            tolerances: &[
                ("blade", "2 mm thick, 20 mm wide, 100 mm long"),
                ("slot", "5 mm wide, 30 mm long, 80 mm deep: 1.5 mm clearance per side across, 5 mm per end along"),
            ],
            success: "blade tip ≥ 50 mm deep inside the middle slot after release",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                to("insert", 1.5),
                Seg::Wait { secs: 0.2 },
                Seg::Grip { to: 0.025, secs: 0.3 },
                shift([0.0, 0.0, 0.06], 0.8),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Condition::site_in_region(n, "knife in the middle slot, tip ≥ 50 mm deep", "tip", "slot_deep")
    }
}
