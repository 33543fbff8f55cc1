//! Differential inverse kinematics for the 7-DOF arm: damped least squares on the 6×7 tcp
//! Jacobian with a null-space posture term for the redundant joint. It reports an
//! [`IkOutcome`] (errors, iterations, limits) instead of panicking or erroring.

use nalgebra::{Matrix6, SMatrix, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::sim::pose::Pose;
use crate::sim::robot::{Joints, Kinematics, DOF};

/// Options of the IK solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkOptions {
    /// Damping λ² of the least-squares step (m², rad²); larger is more robust near singularities.
    pub damping: f64,
    /// Maximum iterations per solve.
    pub max_iters: usize,
    /// Converged when the position error is below this (m)...
    pub pos_tol: f64,
    /// ... and the orientation error below this (rad).
    pub rot_tol: f64,
    /// Gain of the null-space pull toward the posture (per iteration, 0..1).
    pub posture_gain: f64,
    /// Largest joint change of one iteration (rad); longer steps are scaled down.
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions { damping: 1e-4, max_iters: 200, pos_tol: 1e-6, rot_tol: 1e-6, posture_gain: 0.05, max_step: 0.3 }
    }
}

impl IkOptions {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), String> {
        use crate::validate::{float, int, non_negative, positive};
        non_negative("ik.damping", self.damping, 1.0)?;
        int("ik.max_iters", self.max_iters, 1, 100_000)?;
        positive("ik.pos_tol", self.pos_tol, 0.01)?;
        positive("ik.rot_tol", self.rot_tol, 0.1)?;
        float("ik.posture_gain", self.posture_gain, 0.0, 1.0, false, false)?;
        positive("ik.max_step", self.max_step, std::f64::consts::PI)
    }
}

/// What an IK solve achieved.
#[derive(Debug, Clone, PartialEq)]
pub struct IkOutcome {
    /// The joint vector found (always within the joint limits).
    pub q: Joints,
    /// Remaining position error, m.
    pub pos_err: f64,
    /// Remaining orientation error, rad.
    pub rot_err: f64,
    /// Iterations used.
    pub iters: usize,
    /// Both tolerances met.
    pub converged: bool,
    /// Some joint ended on a limit.
    pub at_limit: bool,
}

/// The 6-D error (position; rotation vector) that takes `current` to `target`, world frame.
pub fn pose_error(current: &Pose, target: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr: Vector3<f64> = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Solves for joints reaching `target`, starting at `q0`, pulled toward `posture` in the null
/// space. Never fails: read `converged` and the errors.
pub fn solve(kin: &mut Kinematics, q0: &Joints, target: &Pose, posture: &Joints, opt: &IkOptions) -> IkOutcome {
    let mut q = *q0;
    let mut at_limit = false;
    let (mut pos_err, mut rot_err) = (f64::INFINITY, f64::INFINITY);
    let mut iters = 0;
    for it in 0..=opt.max_iters {
        let (pose, j) = kin.fk_jacobian(&q);
        let e = pose_error(&pose, target);
        pos_err = e.fixed_rows::<3>(0).norm();
        rot_err = e.fixed_rows::<3>(3).norm();
        iters = it;
        if (pos_err < opt.pos_tol && rot_err < opt.rot_tol) || it == opt.max_iters {
            break;
        }
        let jjt = j * j.transpose();
        let damped = jjt + Matrix6::identity() * opt.damping;
        let Some(inv) = damped.try_inverse() else { break };
        let jpinv = j.transpose() * inv;
        let mut dq = jpinv * e;
        if opt.posture_gain > 0.0 {
            // Undamped projector onto the Jacobian's null space.
            let proj = match (jjt + Matrix6::identity() * 1e-12).try_inverse() {
                Some(p) => SMatrix::<f64, DOF, DOF>::identity() - j.transpose() * p * j,
                None => SMatrix::<f64, DOF, DOF>::zeros(),
            };
            dq += proj * ((posture - q) * opt.posture_gain);
        }
        let n = dq.amax();
        if n > opt.max_step {
            dq *= opt.max_step / n;
        }
        q += dq;
        at_limit = kin.handles().clamp(&mut q);
    }
    IkOutcome { q, pos_err, rot_err, iters, converged: pos_err < opt.pos_tol && rot_err < opt.rot_tol, at_limit }
}
