//! `plug`: the gripper holds a two-pin plug and inserts it into a socket that can slide
//! compliantly on the table (as in the paper), then lets go and withdraws.
//!
//! Tolerances (scenes/plug.xml): round pins 4 mm in diameter with rounded tips (as on European
//! plugs), 15 mm long, 19 mm apart; square holes 5 × 5 mm, 20 mm deep, no chamfer, so 0.5 mm
//! clearance per side; the socket slides ±10 mm in x and y on 300 N/m springs with 8 N·s/m
//! damping and 0.3 N friction, so a pin tip landing on a hole's edge pushes the socket into line
//! (starts up to 2 mm off succeed, 5 mm off fail). Success: both pin tips at least 10 mm deep
//! inside their holes on the final, released state.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names};
use crate::tasks::script::{shift, to, Script, Seg};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the plug's 20 mm housing (0.5 mm squeeze).
const GRIP: f64 = 0.010;

/// The plug task.
pub struct Plug;

impl Task for Plug {
    fn name(&self) -> &'static str {
        "plug"
    }

    fn summary(&self) -> &'static str {
        "insert a held two-pin plug into a compliant socket"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.065,
            grip: Some(Grip { opening: GRIP }),
            high_precision: true,
            tolerances: &[
                ("pins", "round, 4 mm diameter, rounded tips, 15 mm long, 19 mm apart"),
                ("holes", "5 × 5 mm square, 20 mm deep, no chamfer: 0.5 mm clearance per side"),
                ("socket compliance", "slides ±10 mm in x, y; 300 N/m, 8 N·s/m, 0.3 N friction"),
            ],
            success: "both pin tips ≥ 10 mm deep inside their holes after release",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                to("insert", 1.2),
                Seg::Wait { secs: 0.3 },
                Seg::Grip { to: 0.03, secs: 0.3 },
                shift([0.0, 0.0, 0.06], 0.8),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Ok(Condition::All(vec![
            Condition::site_in_region(n, "pin_l inserted ≥ 10 mm", "pin_l_tip", "hole_l_deep")?,
            Condition::site_in_region(n, "pin_r inserted ≥ 10 mm", "pin_r_tip", "hole_r_deep")?,
        ]))
    }
}
