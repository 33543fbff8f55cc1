//! `plate`: the gripper holds a plate upright by its rim and inserts it into one specific slot
//! (the 4th of 5) of a dish rack, then lets go and withdraws.
//!
//! Tolerances (scenes/plate.xml): plate 4 mm thick, 180 mm across; slots 12 mm wide between
//! 4 mm dividers (16 mm pitch), 70 mm deep, so 4 mm clearance per side; a start 8 mm off across
//! the slots lands on a divider, 16 mm off in the neighbouring slot. Success: the plate's lowest
//! rim point rests in the target slot (within its width, ≤ 20 mm above the rack floor) and the
//! plate's centre is ≥ 85 mm above the table (standing), after release.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names};
use crate::tasks::script::{shift, to, Script, Seg};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the 4 mm plate (0.5 mm squeeze).
const GRIP: f64 = 0.002;

/// The plate task.
pub struct Plate;

impl Task for Plate {
    fn name(&self) -> &'static str {
        "plate"
    }

    fn summary(&self) -> &'static str {
        "insert a held plate into one specific slot of a dish rack"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.105,
            grip: Some(Grip { opening: GRIP }),
            high_precision: false,
            tolerances: &[
                ("plate", "4 mm thick, 180 mm diameter"),
                ("slot", "12 mm wide (16 mm pitch, 4 mm dividers), 70 mm deep: 4 mm clearance per side"),
            ],
            success: "plate's lowest point in the target (4th) slot, ≤ 20 mm above the floor, centre ≥ 85 mm high, after release",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                to("insert", 1.6),
                Seg::Wait { secs: 0.2 },
                Seg::Grip { to: 0.02, secs: 0.3 },
                shift([0.0, 0.0, 0.05], 0.7),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Ok(Condition::All(vec![
            Condition::site_in_region(n, "plate in the target slot", "plate_bottom", "slot_bottom")?,
            Condition::site_above(n, "plate standing", "plate_center", 0.085)?,
        ]))
    }
}
