//! `hammer`: the gripper holds a hammer and knocks a nail into a hole in a wooden block with
//! one strike: from the raised hammer, a fast straight strike (the velocity replay the paper
//! found well suited to such motions), then back up.
//!
//! Physics (scenes/hammer.xml): the nail slides down its hole on a slide joint with 30 N of
//! dry friction (stiffened so that it does not creep under a smaller load) and 5 N·s/m damping.
//! The strike's commanded path goes only 10 mm past the nail head's starting height, so the
//! quasi-static push of the position-servoed arm is small; the strike's momentum (0.8 kg head
//! at about 0.6 m/s) does the rest. Measured over 20 seeded poses: the strike drives the nail
//! 13–17 mm; the same path at a quarter of the speed (a slow push, `tests/tasks.rs`) 7–9 mm.
//! The handle is held turned 35° in the hand so that the wrist camera sees the block beside it.
//! Tolerances: 24 × 24 mm face on a 16 × 16 mm nail head. Success: nail driven ≥ 10 mm.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names, Unit};
use crate::tasks::script::{to, Profile, Script, Seg, Wp};
use crate::tasks::{Grip, Task, TaskSpec};

/// Gripper command holding the 12 mm handle.
const GRIP: f64 = 0.006;

/// The hammer task.
pub struct Hammer;

impl Task for Hammer {
    fn name(&self) -> &'static str {
        "hammer"
    }

    fn summary(&self) -> &'static str {
        "knock a nail into a hole with a held hammer (one strike)"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.051,
            grip: Some(Grip { opening: GRIP }),
            high_precision: false,
            tolerances: &[
                ("hammer", "0.8 kg head, 24 × 24 mm face, 100 mm from the grip (handle turned 35° in the hand)"),
                ("nail", "16 × 16 mm head, 20 mm proud; slide with 30 N dry friction, 5 N·s/m damping"),
                (
                    "strike",
                    "commanded 10 mm past the nail head at ≈ 0.6 m/s; a quarter-speed push of the same path fails",
                ),
            ],
            success: "nail driven ≥ 10 mm (of its 20 mm)",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: GRIP,
            segs: vec![
                Seg::Wait { secs: 0.2 },
                Seg::Move { to: Wp::Site("strike"), secs: 0.35, profile: Profile::Strike },
                to("above", 0.6),
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Condition::joint_past(n, "nail driven ≥ 10 mm", "nail", 1.0, 0.010, Unit::Millimetres)
    }
}
