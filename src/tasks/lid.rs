//! `lid`: the gripper lifts the hinged lid of a box to upright. It grasps a fin on the lid's
//! top (the fingers close on it: friction, no weld), swings it 100° about the hinge in 3 s (a
//! person lifting a lid by its edge; the tcp follows the lid's arc and ends pointing
//! horizontally, away from the robot), lets go and withdraws; the lid, past vertical, falls
//! open onto its stop at 110°. The box sits turned −45° in the task frame: turned 0°, the swing
//! passed close to the arm's wrist singularity for object yaws near +30°, where the joint speed
//! limits made the hand lag and lose the fin (about 2 % of poses); turned −45°, 600 of 600
//! seeded poses succeeded.
//!
//! Tolerances (scenes/lid.xml): fin 12 mm thick, 40 mm wide, 24 mm tall; the open fingers
//! leave 13.5 mm per side around it and close on it with about 2 N; hinge friction 0.01 N·m.
//! Success: lid angle ≥ 70° on the final state.

use crate::error::Result;
use crate::tasks::conditions::{Condition, Names, Unit};
use crate::tasks::script::{to, Profile, Script, Seg, Wp};
use crate::tasks::{Task, TaskSpec};

/// The lid task.
pub struct Lid;

impl Task for Lid {
    fn name(&self) -> &'static str {
        "lid"
    }

    fn summary(&self) -> &'static str {
        "lift the hinged lid of a box to upright"
    }

    fn spec(&self) -> TaskSpec {
        TaskSpec {
            footprint: 0.12,
            grip: None,
            high_precision: false,
            tolerances: &[
                ("fin", "12 mm thick, 40 mm wide, 24 mm tall; open fingers leave 13.5 mm per side"),
                ("hinge", "0 … 110°, 0.01 N·m friction; lid 0.12 kg"),
            ],
            success: "lid angle ≥ 70°",
        }
    }

    fn script(&self) -> Script {
        Script {
            start: "start",
            gripper: 0.02,
            segs: vec![
                to("grasp", 0.6),
                Seg::Grip { to: 0.0, secs: 0.3 },
                Seg::Orbit { about: "hinge_axis", angle: 100f64.to_radians(), secs: 3.0, profile: Profile::Smooth },
                Seg::Grip { to: 0.02, secs: 0.3 },
                Seg::Move { to: Wp::Tool([0.0, 0.0, -0.05]), secs: 0.6, profile: Profile::Smooth },
            ],
        }
    }

    fn success(&self, n: &Names) -> Result<Condition> {
        Condition::joint_past(n, "lid lifted ≥ 70°", "lid", 1.0, 70f64.to_radians(), Unit::Degrees)
    }
}
