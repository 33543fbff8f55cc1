//! The simulated world: one model (shared, `Arc`) and one state, stepped at the control rate
//! (16 physics steps of 1/480 s per 30 Hz control step by default). The arm moves through the
//! physics: each control step solves IK for the commanded tcp pose, limits joint speeds, and
//! hands the joint targets to the position servos.

use std::sync::Arc;

use mujoco_rs::prelude::*;

use crate::error::{Error, Result};
use crate::sim::ik::{self, IkOutcome};
use crate::sim::motion::{LineMove, Twist};
use crate::sim::pose::Pose;
use crate::sim::robot::{ArmHandles, Joints, Kinematics, DOF, GRIPPER_OPEN, HOME, JOINT_SPEED};
use crate::sim::scene;
use crate::sim::settings::WorldSettings;

/// What one commanded control step achieved.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// The IK outcome for the commanded pose.
    pub ik: IkOutcome,
    /// Some joint's speed limit cut the step short.
    pub speed_limited: bool,
    /// The largest joint speed the step asked for, as a multiple of that joint's limit (≤ 1:
    /// within the limits).
    pub speed_demand: f64,
}

/// What a recorded state holds: MuJoCo's whole integration state (`mjSTATE_INTEGRATION`:
/// positions, velocities, mocap poses, controls, …), enough to redraw the scene exactly.
pub const RECORDED_STATE: u32 = mujoco_rs::mujoco_c::mjtState::mjSTATE_INTEGRATION as u32;

/// States kept for a video while the world runs: one every `every` control steps (and at
/// [`World::snapshot`]). Recording only copies numbers; it never changes the simulation.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    every: u64,
    /// The states, in order, [`RECORDED_STATE`] each.
    pub states: Vec<Vec<f64>>,
}

/// A MuJoCo model and state with the arm's controller.
pub struct World {
    model: Arc<MjModel>,
    /// The simulation state.
    pub data: MjData<Arc<MjModel>>,
    /// The arm's names, looked up once.
    pub arm: ArmHandles,
    kin: Kinematics,
    cfg: WorldSettings,
    substeps: usize,
    q_cmd: Joints,
    q_prev: Joints,
    lead: Joints,
    pose_cmd: Pose,
    gripper_cmd: f64,
    control_steps: u64,
    recording: Option<Recording>,
    /// Where the tcp lands relative to where the arm believes it is (`None`: exactly there).
    tcp_error: Option<Pose>,
}

impl World {
    /// Loads a named scene.
    pub fn load(name: &str, cfg: &WorldSettings) -> Result<World> {
        Self::from_file(&scene::path(name)?, cfg)
    }

    /// Loads an MJCF file (which must include `common/robot.xml`).
    pub fn from_file(path: &std::path::Path, cfg: &WorldSettings) -> Result<World> {
        let mut model = scene::load_file(path)?;
        if let Some(m) = Arc::get_mut(&mut model) {
            // SAFETY: the model is not shared yet; only the time step is written.
            unsafe { m.ffi_mut().opt.timestep = cfg.sim.timestep };
        }
        Self::new(model, cfg)
    }

    /// A world over an already loaded model (whose time step must match `cfg.sim.timestep`).
    pub fn new(model: Arc<MjModel>, cfg: &WorldSettings) -> Result<World> {
        let substeps = cfg.sim.substeps()?;
        let ts = model.ffi().opt.timestep;
        if (ts - cfg.sim.timestep).abs() > 1e-9 {
            return Err(Error::Config {
                source_name: "sim".into(),
                message: format!("model time step {ts} differs from sim.timestep {}", cfg.sim.timestep),
            });
        }
        let arm = ArmHandles::new(&model)?;
        let kin = Kinematics::new(model.clone(), arm.clone());
        let data = MjData::new(model.clone());
        // Velocity feed-forward: a position servo's force is kp·(ctrl − q) − kv·q̇, so at a
        // constant joint speed it lags by (kv/kp)·q̇; commanding q + (kv/kp)·q̇ removes the lag.
        let lead = Joints::from_fn(|i, _| {
            let b = model.actuator_biasprm()[arm.act[i]];
            if b[1] < 0.0 {
                b[2] / b[1]
            } else {
                0.0
            }
        });
        let mut w = World {
            model,
            data,
            arm,
            kin,
            cfg: cfg.clone(),
            substeps,
            q_cmd: Joints::from(HOME),
            q_prev: Joints::from(HOME),
            lead,
            pose_cmd: Pose::identity(),
            gripper_cmd: GRIPPER_OPEN,
            control_steps: 0,
            recording: None,
            tcp_error: None,
        };
        w.reset();
        Ok(w)
    }

    /// The shared model.
    pub fn model(&self) -> &Arc<MjModel> {
        &self.model
    }

    /// The settings the world was built with.
    pub fn settings(&self) -> &WorldSettings {
        &self.cfg
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.cfg.sim.dt()
    }

    /// Physics steps per control step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Control steps taken since the last reset.
    pub fn control_steps(&self) -> u64 {
        self.control_steps
    }

    /// Resets the state to the model's defaults with the arm at home, gripper open.
    pub fn reset(&mut self) {
        self.data.reset();
        self.gripper_cmd = GRIPPER_OPEN;
        let home = Joints::from(HOME);
        self.teleport_joints(&home);
        self.control_steps = 0;
    }

    /// Kinematic teleport: puts the arm at `q` at rest, with the servos holding it there.
    /// For setting initial states only; motions go through [`World::step_toward`].
    pub fn teleport_joints(&mut self, q: &Joints) {
        {
            let qpos = self.data.qpos_mut();
            for i in 0..DOF {
                qpos[self.arm.qpos[i]] = q[i];
            }
            qpos[self.arm.finger_qpos[0]] = self.gripper_cmd;
            qpos[self.arm.finger_qpos[1]] = self.gripper_cmd;
        }
        let qvel = self.data.qvel_mut();
        qvel.iter_mut().for_each(|v| *v = 0.0);
        self.q_cmd = *q;
        self.q_prev = *q;
        self.write_ctrl(1.0);
        self.data.forward();
        self.pose_cmd = self.tcp_pose();
    }

    /// Sets the actuation error of the coming trajectory or episode
    /// ([`crate::sim::realism::RealismConfig::actuation_error`]): from now on the tcp lands at
    /// `belief · error` when commanded to `belief`, and [`World::tcp_pose`] reports the belief.
    /// `None` puts the arm back exactly where it is told. Set it before the teleport.
    pub fn set_tcp_error(&mut self, error: Option<Pose>) {
        self.tcp_error = error;
    }

    /// Where the tcp physically lands when commanded to `belief`.
    fn landing(&self, belief: &Pose) -> Pose {
        match &self.tcp_error {
            Some(e) => belief * e,
            None => *belief,
        }
    }

    /// Kinematic teleport of the tcp to `pose` (IK from home). Errors if IK does not converge.
    pub fn teleport(&mut self, pose: &Pose) -> Result<IkOutcome> {
        let home = Joints::from(HOME);
        let landing = self.landing(pose);
        let out = ik::solve(&mut self.kin, &home, &landing, &home, &self.cfg.ik);
        if !out.converged {
            return Err(Error::Motion(format!(
                "IK cannot reach {:?} (error {:.2} mm, {:.3}°)",
                pose.translation.vector.as_slice(),
                out.pos_err * 1e3,
                out.rot_err.to_degrees()
            )));
        }
        self.teleport_joints(&out.q);
        self.pose_cmd = *pose;
        Ok(out)
    }

    /// Servo targets at fraction `s` of the control period: the joint command interpolated from
    /// the previous one, plus velocity feed-forward.
    fn write_ctrl(&mut self, s: f64) {
        let dt = self.dt();
        let ctrl = self.data.ctrl_mut();
        for i in 0..DOF {
            let qd = (self.q_cmd[i] - self.q_prev[i]) / dt;
            let q = self.q_prev[i] + s * (self.q_cmd[i] - self.q_prev[i]);
            ctrl[self.arm.act[i]] = q + self.lead[i] * qd;
        }
        ctrl[self.arm.gripper] = self.gripper_cmd;
    }

    /// Runs one control period of physics, the servo targets moving from the previous joint
    /// command to the current one.
    pub fn step(&mut self) {
        for k in 0..self.substeps {
            self.write_ctrl((k + 1) as f64 / self.substeps as f64);
            self.data.step();
        }
        self.q_prev = self.q_cmd;
        self.control_steps += 1;
        if self.recording.as_ref().is_some_and(|r| self.control_steps.is_multiple_of(r.every)) {
            self.snapshot();
        }
    }

    /// Starts keeping a state every `every` control steps (and now) for a video; replaces a
    /// recording under way.
    pub fn start_recording(&mut self, every: usize) {
        self.recording = Some(Recording { every: every.max(1) as u64, states: Vec::new() });
        self.snapshot();
    }

    /// Keeps the current state now, if recording (e.g. after a teleport).
    pub fn snapshot(&mut self) {
        if let Some(r) = self.recording.as_mut() {
            let mut state = vec![0.0; self.model.state_size(RECORDED_STATE)];
            self.data.read_state_into(RECORDED_STATE, &mut state);
            r.states.push(state);
        }
    }

    /// States kept so far (0 when not recording).
    pub fn recorded(&self) -> usize {
        self.recording.as_ref().map_or(0, |r| r.states.len())
    }

    /// Ends the recording and returns it (empty if none was under way).
    pub fn stop_recording(&mut self) -> Recording {
        self.recording.take().unwrap_or_default()
    }

    /// Commands the tcp pose `target` for this control step (IK from the previous command,
    /// joint speeds limited) and steps the physics once.
    pub fn step_toward(&mut self, target: &Pose) -> StepReport {
        let posture = Joints::from(HOME);
        let landing = self.landing(target);
        let out = ik::solve(&mut self.kin, &self.q_cmd, &landing, &posture, &self.cfg.ik);
        let dt = self.dt();
        let mut dq = out.q - self.q_cmd;
        // One common scale for every joint keeps the tcp on its path (to first order) while the
        // joint speed limits hold.
        let mut scale: f64 = 1.0;
        for i in 0..DOF {
            let cap = JOINT_SPEED[i] * self.cfg.motion.joint_speed_scale * dt;
            if dq[i].abs() > cap {
                scale = scale.min(cap / dq[i].abs());
            }
        }
        let speed_limited = scale < 1.0;
        dq *= scale;
        self.q_cmd += dq;
        self.pose_cmd = *target;
        self.step();
        StepReport { ik: out, speed_limited, speed_demand: 1.0 / scale }
    }

    /// Follows one twist (tcp frame) for one control step from the commanded pose.
    pub fn step_twist(&mut self, twist: &Twist) -> StepReport {
        self.gripper_cmd = twist.gripper;
        let target = twist.apply(&self.pose_cmd, self.dt());
        self.step_toward(&target)
    }

    /// Executes a whole straight-line move to `target`, then waits for the arm to settle.
    /// Returns the number of control steps taken.
    pub fn move_line(&mut self, target: &Pose) -> usize {
        let mut mv = LineMove::new(self.pose_cmd, *target, &self.cfg.motion);
        let mut n = 0;
        while !mv.done() {
            let p = mv.advance(self.dt());
            self.step_toward(&p);
            n += 1;
        }
        n + self.settle()
    }

    /// Holds the current command until every arm joint is slower than `sim.settle_qvel` (or
    /// `sim.settle_steps` control steps pass). Returns the steps waited.
    pub fn settle(&mut self) -> usize {
        for n in 0..self.cfg.sim.settle_steps {
            if self.arm.joint_speeds(&self.data).amax() < self.cfg.sim.settle_qvel {
                return n;
            }
            let p = self.pose_cmd;
            self.step_toward(&p);
        }
        self.cfg.sim.settle_steps
    }

    /// Sets the gripper command (finger opening per side, m).
    pub fn set_gripper(&mut self, opening: f64) {
        self.gripper_cmd = opening;
    }

    /// The gripper command.
    pub fn gripper(&self) -> f64 {
        self.gripper_cmd
    }

    /// The measured tcp pose T_RE: what the arm believes (its encoders and kinematics), the
    /// truth unless an actuation error is set ([`World::set_tcp_error`]).
    pub fn tcp_pose(&self) -> Pose {
        match &self.tcp_error {
            Some(e) => self.arm.tcp_pose(&self.data) * e.inverse(),
            None => self.arm.tcp_pose(&self.data),
        }
    }

    /// The tcp's true pose, where it physically is: [`World::tcp_pose`] unless an actuation
    /// error is set. Errors against the truth are measured on this.
    pub fn true_tcp_pose(&self) -> Pose {
        self.arm.tcp_pose(&self.data)
    }

    /// The commanded tcp pose (what the controller is steering to).
    pub fn commanded_pose(&self) -> Pose {
        self.pose_cmd
    }

    /// The commanded joint vector.
    pub fn commanded_joints(&self) -> Joints {
        self.q_cmd
    }

    /// The measured joint vector.
    pub fn joints(&self) -> Joints {
        self.arm.joints(&self.data)
    }

    /// Forward kinematics at any joint vector, without touching the state.
    pub fn fk(&mut self, q: &Joints) -> Pose {
        self.kin.fk(q)
    }

    /// Solves IK from `q0` (for checks; does not move the arm).
    pub fn solve_ik(&mut self, q0: &Joints, target: &Pose) -> IkOutcome {
        let home = Joints::from(HOME);
        ik::solve(&mut self.kin, q0, target, &home, &self.cfg.ik)
    }

    /// Contacts between two arm bodies that are not parent and child (self-collision), as body
    /// name pairs.
    pub fn self_contacts(&self) -> Vec<(String, String)> {
        let m = &self.model;
        let mut out = Vec::new();
        let n = self.data.ncon() as usize;
        for c in self.data.contact().iter().take(n) {
            let b1 = m.geom_bodyid()[c.geom[0] as usize] as usize;
            let b2 = m.geom_bodyid()[c.geom[1] as usize] as usize;
            if self.arm.arm_bodies.contains(&b1) && self.arm.arm_bodies.contains(&b2) && c.dist < 0.0 {
                let name = |b: usize| m.id_to_name(MjtObjBase::mjOBJ_BODY, b).unwrap_or("?").to_string();
                out.push((name(b1), name(b2)));
            }
        }
        out
    }
}
