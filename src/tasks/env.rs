//! A task's world: the arm's [`World`] over the task's scene plus what the task adds to it,
//! with the scene conventions every task scene follows (names are the contract):
//! - `fixture`: a mocap body whose frame is the task frame (the object pose: x, y on the table
//!   plane, yaw about the vertical). Static fixtures are its geoms; compliant or moving parts
//!   (the socket's slides, the screw's and the lid's hinges, the nail's slide) are child bodies
//!   with joints, so they move with it and reset with the model.
//! - `tool` (optional): the held tool, a free body whose frame is its grasp frame: while held it
//!   coincides with the tcp. The weld equality `grasp` (hand ↔ tool, `relpose` = the tcp in the
//!   hand frame, `active="false"`) holds it; contacts between the hand/fingers and the tool are
//!   excluded in the scene, so the weld alone is the grasp. At reset the tool is put in the hand
//!   and the weld switched on; it is switched off, for good, the first time the gripper command
//!   opens more than [`RELEASE_MARGIN`] beyond the task's grip opening (the demo's "let go").
//! - loose parts: every other free body (the scoop's bag). Their pose in the scene file is read
//!   as relative to the fixture's pose in the file, and they are re-placed relative to the task
//!   frame at every reset.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::pose::{from_mujoco, to_mujoco_quat, Pose};
use crate::sim::settings::{TaskSpace, WorldSettings};
use crate::sim::world::StepReport;
use crate::sim::{scene, Twist, World};
use crate::tasks::conditions::{Condition, Names, Verdict};
use crate::tasks::{Grip, Task, TaskSpec};

/// The gripper command must open this much (m) past the grip opening to release a held tool.
pub const RELEASE_MARGIN: f64 = 0.003;

/// An object pose on the table: position of the task frame and its yaw about the vertical.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectPose {
    /// x in the robot frame, m.
    pub x: f64,
    /// y in the robot frame, m.
    pub y: f64,
    /// Yaw about the vertical, rad.
    pub yaw: f64,
}

impl ObjectPose {
    /// The training pose: the task space's centre, yaw 0.
    pub fn training(ts: &TaskSpace) -> ObjectPose {
        ObjectPose { x: ts.center_x, y: ts.center_y, yaw: 0.0 }
    }

    /// The task frame T_RO (on the table top, z = 0).
    pub fn pose(&self) -> Pose {
        Isometry3::from_parts(
            Translation3::new(self.x, self.y, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
        )
    }
}

#[derive(Debug, Clone)]
struct Tool {
    body: usize,
    qpos: usize,
    dof: usize,
    weld: usize,
    grip: Grip,
}

#[derive(Debug, Clone)]
struct Loose {
    qpos: usize,
    dof: usize,
    /// Pose relative to the task frame.
    rel: Pose,
}

/// Loads a task's scene with the configured time step (shareable between worlds).
pub fn load_model(task: &dyn Task, cfg: &WorldSettings) -> Result<Arc<MjModel>> {
    let mut model = scene::load_file(&scene::path(task.name())?)?;
    let m = Arc::get_mut(&mut model).ok_or_else(|| Error::Invalid("freshly loaded model is shared".into()))?;
    // SAFETY: the model is not shared yet; only the time step is written.
    unsafe { m.ffi_mut().opt.timestep = cfg.sim.timestep };
    Ok(model)
}

/// A task's world: the arm, the fixture placed at an object pose, the held tool and loose parts.
pub struct TaskEnv {
    /// The arm's world (model, state, controller).
    pub world: World,
    task: &'static dyn Task,
    spec: TaskSpec,
    fixture_body: usize,
    fixture_mocap: usize,
    tool: Option<Tool>,
    loose: Vec<Loose>,
    object_bodies: Vec<usize>,
    success: Condition,
    object: ObjectPose,
    released: bool,
}

impl TaskEnv {
    /// Loads the task's scene and resolves every name the task uses.
    pub fn new(task: &'static dyn Task, cfg: &WorldSettings) -> Result<TaskEnv> {
        Self::with_model(task, load_model(task, cfg)?, cfg)
    }

    /// A world over an already loaded scene of `task` (see [`load_model`]).
    pub fn with_model(task: &'static dyn Task, model: Arc<MjModel>, cfg: &WorldSettings) -> Result<TaskEnv> {
        let world = World::new(model.clone(), cfg)?;
        let m: &MjModel = &model;
        let names = Names::new(m, task.name());
        let spec = task.spec();
        let fixture_body = names.body("fixture")?;
        let mocap = m.body_mocapid()[fixture_body];
        if mocap < 0 {
            return Err(Error::Invalid(format!("scene {}: body 'fixture' must be mocap=\"true\"", task.name())));
        }
        let tool = match spec.grip {
            None => None,
            Some(grip) => {
                let body = names.body("tool")?;
                let weld = names.equality("grasp")?;
                let free = free_joint(m, body)
                    .ok_or_else(|| Error::Invalid(format!("scene {}: body 'tool' needs a free joint", task.name())))?;
                Some(Tool {
                    body,
                    qpos: m.jnt_qposadr()[free] as usize,
                    dof: m.jnt_dofadr()[free] as usize,
                    weld,
                    grip,
                })
            }
        };
        // The fixture's pose in the file: loose parts are placed relative to it.
        let f0 = Isometry3::from_parts(
            Translation3::from(Vector3::from(m.body_pos()[fixture_body])),
            quat_from_mujoco(&m.body_quat()[fixture_body]),
        );
        let mut loose = Vec::new();
        let mut object_bodies = Vec::new();
        let nbody = m.ffi().nbody as usize;
        for b in 1..nbody {
            if m.body_rootid()[b] as usize == fixture_body {
                object_bodies.push(b);
            }
            if tool.as_ref().is_some_and(|t| t.body == b) {
                continue;
            }
            if let Some(j) = free_joint(m, b) {
                let a = m.jnt_qposadr()[j] as usize;
                let q = m.qpos0();
                let p0 = Isometry3::from_parts(
                    Translation3::new(q[a], q[a + 1], q[a + 2]),
                    quat_from_mujoco(&[q[a + 3], q[a + 4], q[a + 5], q[a + 6]]),
                );
                loose.push(Loose { qpos: a, dof: m.jnt_dofadr()[j] as usize, rel: f0.inverse() * p0 });
                object_bodies.push(b);
            }
        }
        let success = task.success(&names)?;
        let object = ObjectPose::training(&cfg.task_space);
        let mut env = TaskEnv {
            world,
            task,
            spec,
            fixture_body,
            fixture_mocap: mocap as usize,
            tool,
            loose,
            object_bodies,
            success,
            object,
            released: false,
        };
        env.place_object(&object);
        Ok(env)
    }

    /// The task.
    pub fn task(&self) -> &'static dyn Task {
        self.task
    }

    /// The task's fixed facts.
    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    /// The current object pose.
    pub fn object(&self) -> ObjectPose {
        self.object
    }

    /// Whether a held tool has been let go since the last reset.
    pub fn released(&self) -> bool {
        self.released
    }

    /// Resets the world, puts the fixture (and loose parts) at `object` without touching the
    /// arm, and updates positions. Used to read the scene at an object pose.
    pub fn place_object(&mut self, object: &ObjectPose) {
        self.world.reset();
        self.object = *object;
        let frame = object.pose();
        self.world.data.mocap_pos_mut()[self.fixture_mocap] = [object.x, object.y, 0.0];
        self.world.data.mocap_quat_mut()[self.fixture_mocap] = to_mujoco_quat(&frame.rotation);
        for l in &self.loose {
            let p = frame * l.rel;
            write_free(&mut self.world.data, l.qpos, l.dof, &p);
        }
        self.released = false;
        self.world.data.forward();
    }

    /// Resets everything for an episode: the object at `object`, the gripper command at
    /// `gripper`, the tcp teleported (kinematically) to `tcp`, and the held tool, if any, in
    /// the hand with the weld on.
    pub fn reset(&mut self, object: &ObjectPose, tcp: &Pose, gripper: f64) -> Result<()> {
        self.place_object(object);
        self.world.set_gripper(gripper);
        self.world.teleport(tcp)?;
        if let Some(t) = &self.tool {
            let p = self.world.true_tcp_pose();
            write_free(&mut self.world.data, t.qpos, t.dof, &p);
            self.world.data.eq_active_mut()[t.weld] = true;
        }
        self.world.data.forward();
        Ok(())
    }

    fn apply_release(&mut self) {
        if let Some(t) = &self.tool {
            if !self.released && self.world.gripper() > t.grip.opening + RELEASE_MARGIN {
                self.world.data.eq_active_mut()[t.weld] = false;
                self.released = true;
            }
        }
    }

    /// Sets the gripper command (releasing a held tool if it opens past the grip).
    pub fn set_gripper(&mut self, opening: f64) {
        self.world.set_gripper(opening);
        self.apply_release();
    }

    /// One control step toward `target` (see [`World::step_toward`]).
    pub fn step_toward(&mut self, target: &Pose) -> StepReport {
        self.world.step_toward(target)
    }

    /// One control step of a tcp-frame twist with its gripper command.
    pub fn step_twist(&mut self, twist: &Twist) -> StepReport {
        self.set_gripper(twist.gripper);
        self.world.step_twist(twist)
    }

    /// Holds the commanded pose for `steps` control steps.
    pub fn hold(&mut self, steps: usize) {
        for _ in 0..steps {
            let p = self.world.commanded_pose();
            self.world.step_toward(&p);
        }
    }

    /// Judges the task's success condition on the current state.
    pub fn judge(&self) -> Verdict {
        self.success.judge(self.world.model(), &self.world.data)
    }

    /// The pose of a site in the task frame, in the current state.
    pub fn site_in_object(&self, site: &str) -> Result<Pose> {
        let names = Names::new(self.world.model(), self.task.name());
        let id = names.site(site)?;
        let p = from_mujoco(&self.world.data.site_xpos()[id], &self.world.data.site_xmat()[id]);
        Ok(self.object.pose().inverse() * p)
    }

    /// The pose of the held tool's frame (its grasp frame), if the task has one.
    pub fn tool_pose(&self) -> Option<Pose> {
        self.tool.as_ref().map(|t| from_mujoco(&self.world.data.xpos()[t.body], &self.world.data.xmat()[t.body]))
    }

    /// Highest point (m above the table) of the object: the fixture's subtree and loose parts.
    pub fn object_top(&self) -> f64 {
        self.object_bodies.iter().map(|&b| self.body_extent(b).1).fold(f64::NEG_INFINITY, f64::max)
    }

    /// Largest horizontal distance (m) from the task frame's origin of any point of the object
    /// (the fixture's subtree and loose parts; geom bounding boxes), in the current state.
    pub fn object_radius(&self) -> f64 {
        let m = self.world.model();
        let d = &self.world.data;
        let o = self.object.pose().translation.vector;
        let mut r: f64 = 0.0;
        for &b in &self.object_bodies {
            let (start, n) = (m.body_geomadr()[b], m.body_geomnum()[b]);
            if start < 0 {
                continue;
            }
            for g in start as usize..(start + n) as usize {
                if m.geom_group()[g] > 2 {
                    continue;
                }
                let x = d.geom_xmat()[g];
                let rot = Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]);
                let a = m.geom_aabb()[g];
                for corner in 0..8 {
                    let sgn = |k: usize| if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
                    let local = Vector3::new(a[0] + sgn(0) * a[3], a[1] + sgn(1) * a[4], a[2] + sgn(2) * a[5]);
                    let p = Vector3::from(d.geom_xpos()[g]) + rot * local - o;
                    r = r.max(p.x.hypot(p.y));
                }
            }
        }
        r
    }

    /// Lowest point (m above the table) of the held tool, if any.
    pub fn tool_bottom(&self) -> Option<f64> {
        self.tool.as_ref().map(|t| self.body_extent(t.body).0)
    }

    /// The fixture's outline on the table, in the task frame (its subtree's geoms; the test
    /// poses' "inside" reading).
    pub fn fixture_outline(&self) -> crate::sim::outline::Outline {
        crate::sim::outline::Outline::of_body(self.world.model(), self.fixture_body)
    }

    /// The fixture body id.
    pub fn fixture_body(&self) -> usize {
        self.fixture_body
    }

    /// (lowest, highest) world z of a body's collision and visual geoms (groups 0–2).
    fn body_extent(&self, b: usize) -> (f64, f64) {
        let m = self.world.model();
        let d = &self.world.data;
        let start = m.body_geomadr()[b];
        let n = m.body_geomnum()[b];
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        if start < 0 {
            return (lo, hi);
        }
        for g in start as usize..(start + n) as usize {
            if m.geom_group()[g] > 2 {
                continue;
            }
            let x = d.geom_xmat()[g];
            let r = Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]);
            let aabb = m.geom_aabb()[g];
            let c = Vector3::from(d.geom_xpos()[g]) + r * Vector3::new(aabb[0], aabb[1], aabb[2]);
            let ext = r[(2, 0)].abs() * aabb[3] + r[(2, 1)].abs() * aabb[4] + r[(2, 2)].abs() * aabb[5];
            lo = lo.min(c.z - ext);
            hi = hi.max(c.z + ext);
        }
        (lo, hi)
    }
}

fn free_joint(m: &MjModel, body: usize) -> Option<usize> {
    let n = m.body_jntnum()[body];
    let a = m.body_jntadr()[body];
    if n < 1 || a < 0 {
        return None;
    }
    (a as usize..(a + n) as usize).find(|&j| m.jnt_type()[j] == MjtJoint::mjJNT_FREE)
}

fn quat_from_mujoco(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn write_free(data: &mut MjData<Arc<MjModel>>, qpos: usize, dof: usize, p: &Pose) {
    let q = to_mujoco_quat(&p.rotation);
    let t = p.translation.vector;
    let qp = data.qpos_mut();
    qp[qpos..qpos + 3].copy_from_slice(&[t.x, t.y, t.z]);
    qp[qpos + 3..qpos + 7].copy_from_slice(&q);
    data.qvel_mut()[dof..dof + 6].iter_mut().for_each(|v| *v = 0.0);
}
