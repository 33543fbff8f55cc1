//! `screwdriver`: the gripper holds a toy screwdriver, inserts its blade into the slotted head
//! of a screw on a toy aeroplane and twists the screw by 90° (clockwise seen from above), then
//! withdraws. The screw turns on a hinge with friction; the blade drives it only through contact
//! with the walls of the head's slot.
//!
//! Tolerances (scenes/screwdriver.xml): blade 1.2 mm thick (its tip edge rounded), 5 mm wide;
//! slot 2 mm wide, 3 mm deep, 16 mm long, so 0.4 mm clearance per side and about 9° of free
//! play before the blade bites; screw friction 0.05 N·m. The demo twists 100° so the screw turns about 90°. Success:
//! screw turned ≥ 80° clockwise on the final state.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names, Unit};
use crate::tasks::script::{shift, to, Script, Seg};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the 22 mm handle.
const GRIP: f64 = 0.011;

/// The screwdriver task.
pub struct Screwdriver;

impl Task for Screwdriver {
    fn name(&self) -> &'static str {
        "screwdriver"
    }

    fn summary(&self) -> &'static str {
        "insert a held screwdriver into a screw on a toy aeroplane and turn it 90°"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.12,
            grip: Some(Grip { opening: GRIP }),
            high_precision: true,
            tolerances: &[
                ("blade", "1.2 mm thick, 5 mm wide, tip edge rounded (r 0.6 mm)"),
                ("slot", "2 mm wide, 3 mm deep, 16 mm long: 0.4 mm clearance per side (≈ 9° free play)"),
                ("screw", "hinge with 0.05 N·m friction; driven only by blade–slot contact"),
            ],
            success: "screw turned ≥ 80° clockwise (the demo twists 100°)",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                to("insert", 0.8),
                Seg::Wait { secs: 0.2 },
                to("twisted", 1.2),
                Seg::Wait { secs: 0.2 },
                shift([0.0, 0.0, 0.04], 0.6),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Condition::joint_past(n, "screw turned ≥ 80°", "screw", -1.0, 80f64.to_radians(), Unit::Degrees)
    }
}
