//! The arm as the code sees it: names looked up once ([`ArmHandles`]), Sawyer's joint speed
//! limits and home posture, and a kinematic twin ([`Kinematics`]) that evaluates forward
//! kinematics T_RE and the tcp Jacobian at any joint vector without touching the simulation.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use nalgebra::{SMatrix, SVector};

/// The 6×7 tcp Jacobian.
pub type Jacobian = SMatrix<f64, 6, DOF>;

use crate::error::{Error, Result};
use crate::sim::pose::{from_mujoco, Pose};

/// Number of arm joints.
pub const DOF: usize = 7;
/// A joint vector of the arm.
pub type Joints = SVector<f64, DOF>;

/// Joint names in the MJCF, base to hand.
pub const JOINT_NAMES: [&str; DOF] = ["j0", "j1", "j2", "j3", "j4", "j5", "j6"];
/// Sawyer's joint velocity limits (rad/s), from its URDF.
pub const JOINT_SPEED: [f64; DOF] = [1.74, 1.328, 1.957, 1.957, 3.485, 3.485, 4.545];
/// Home posture: the common Sawyer home with the last joint turned by −π, so that yaw ±90°
/// about the nominal stays inside j6's ±270° range; the tcp then points down over the table.
pub const HOME: [f64; DOF] = [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 0.17453];
/// Gripper command: fully open (finger travel per side, m).
pub const GRIPPER_OPEN: f64 = 0.045;
/// Gripper command: closed.
pub const GRIPPER_CLOSED: f64 = 0.0;

/// Indices of everything the controller touches, looked up once per model.
#[derive(Debug, Clone)]
pub struct ArmHandles {
    /// qpos address of each arm joint.
    pub qpos: [usize; DOF],
    /// dof (qvel) address of each arm joint.
    pub dof: [usize; DOF],
    /// Joint limits (lower, upper) in rad.
    pub range: [(f64, f64); DOF],
    /// Actuator id of each arm servo.
    pub act: [usize; DOF],
    /// Actuator id of the gripper.
    pub gripper: usize,
    /// qpos address of the driven finger joint.
    pub finger_qpos: [usize; 2],
    /// The tool-centre-point site.
    pub tcp: usize,
    /// The wrist camera.
    pub wrist_cam: usize,
    /// The third-person camera.
    pub scene_cam: usize,
    /// Body ids of the arm (base … fingers), for self-collision checks.
    pub arm_bodies: Vec<usize>,
}

fn id(model: &MjModel, kind: MjtObjBase, kind_name: &'static str, name: &str) -> Result<usize> {
    model.name_to_id(kind, name).ok_or_else(|| Error::MissingName {
        model: "scene".into(),
        kind: kind_name,
        name: name.to_string(),
    })
}

impl ArmHandles {
    /// Looks up the arm's names in a model that includes `scenes/common/robot.xml`.
    pub fn new(model: &MjModel) -> Result<Self> {
        let mut qpos = [0; DOF];
        let mut dof = [0; DOF];
        let mut range = [(0.0, 0.0); DOF];
        let mut act = [0; DOF];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let j = id(model, MjtObjBase::mjOBJ_JOINT, "joint", name)?;
            qpos[i] = model.jnt_qposadr()[j] as usize;
            dof[i] = model.jnt_dofadr()[j] as usize;
            let r = model.jnt_range()[j];
            range[i] = (r[0], r[1]);
            act[i] = id(model, MjtObjBase::mjOBJ_ACTUATOR, "actuator", name)?;
        }
        let fl = id(model, MjtObjBase::mjOBJ_JOINT, "joint", "finger_l")?;
        let fr = id(model, MjtObjBase::mjOBJ_JOINT, "joint", "finger_r")?;
        let mut arm_bodies = Vec::new();
        for b in ["base", "l0", "l1", "l2", "l3", "l4", "l5", "l6", "hand", "finger_l", "finger_r"] {
            arm_bodies.push(id(model, MjtObjBase::mjOBJ_BODY, "body", b)?);
        }
        Ok(ArmHandles {
            qpos,
            dof,
            range,
            act,
            gripper: id(model, MjtObjBase::mjOBJ_ACTUATOR, "actuator", "gripper")?,
            finger_qpos: [model.jnt_qposadr()[fl] as usize, model.jnt_qposadr()[fr] as usize],
            tcp: id(model, MjtObjBase::mjOBJ_SITE, "site", "tcp")?,
            wrist_cam: id(model, MjtObjBase::mjOBJ_CAMERA, "camera", "wrist")?,
            scene_cam: id(model, MjtObjBase::mjOBJ_CAMERA, "camera", "scene")?,
            arm_bodies,
        })
    }

    /// The arm's joint vector in `data`.
    pub fn joints<M: ModelType>(&self, data: &MjData<M>) -> Joints {
        let q = data.qpos();
        Joints::from_fn(|i, _| q[self.qpos[i]])
    }

    /// The arm's joint velocities in `data`.
    pub fn joint_speeds<M: ModelType>(&self, data: &MjData<M>) -> Joints {
        let v = data.qvel();
        Joints::from_fn(|i, _| v[self.dof[i]])
    }

    /// The tcp pose T_RE in `data` (after `forward` or a step).
    pub fn tcp_pose<M: ModelType>(&self, data: &MjData<M>) -> Pose {
        from_mujoco(&data.site_xpos()[self.tcp], &data.site_xmat()[self.tcp])
    }

    /// Clamps a joint vector into the joint limits.
    pub fn clamp(&self, q: &mut Joints) -> bool {
        let mut hit = false;
        for i in 0..DOF {
            let (lo, hi) = self.range[i];
            if q[i] <= lo {
                q[i] = lo;
                hit = true;
            } else if q[i] >= hi {
                q[i] = hi;
                hit = true;
            }
        }
        hit
    }
}

/// A private copy of the model's state for evaluating kinematics at arbitrary joint vectors.
pub struct Kinematics {
    data: MjData<Arc<MjModel>>,
    handles: ArmHandles,
}

impl Kinematics {
    /// A kinematic twin of `model`.
    pub fn new(model: Arc<MjModel>, handles: ArmHandles) -> Self {
        let data = MjData::new(model);
        Kinematics { data, handles }
    }

    /// The handles this twin was built with.
    pub fn handles(&self) -> &ArmHandles {
        &self.handles
    }

    fn set(&mut self, q: &Joints) {
        let qpos = self.data.qpos_mut();
        for i in 0..DOF {
            qpos[self.handles.qpos[i]] = q[i];
        }
        self.data.kinematics();
    }

    /// Forward kinematics: T_RE at `q`.
    pub fn fk(&mut self, q: &Joints) -> Pose {
        self.set(q);
        self.handles.tcp_pose(&self.data)
    }

    /// T_RE at `q` and the 6×7 tcp Jacobian (rows: linear x y z, angular x y z; world frame).
    pub fn fk_jacobian(&mut self, q: &Joints) -> (Pose, Jacobian) {
        self.set(q);
        self.data.com_pos();
        let pose = self.handles.tcp_pose(&self.data);
        let (jp, jr) = self.data.jac_site(true, true, self.handles.tcp);
        let nv = self.data.model().ffi().nv as usize;
        let j = Jacobian::from_fn(|r, c| {
            let col = self.handles.dof[c];
            if r < 3 {
                jp[r * nv + col]
            } else {
                jr[(r - 3) * nv + col]
            }
        });
        (pose, j)
    }
}
