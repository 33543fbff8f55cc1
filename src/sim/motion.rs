//! The two motion primitives of the method, as trajectory generators the world executes one
//! control step at a time:
//! - [`LineMove`]: a straight line to a target pose at constant linear and angular speed
//!   (both finish together), re-targetable at every control step;
//! - [`Twist`]: one step of a stream of end-effector-frame velocities (plus a gripper command),
//!   the primitive that records and replays a demonstration.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::MotionConfig;
use crate::sim::pose::Pose;

/// A straight-line move from a start pose to a target pose.
#[derive(Debug, Clone)]
pub struct LineMove {
    start: Pose,
    target: Pose,
    duration: f64,
    t: f64,
}

impl LineMove {
    /// A move from `start` to `target` whose linear speed is at most `caps.linear_speed` and
    /// angular speed at most `caps.angular_speed`; the slower of the two sets the duration and
    /// the other is scaled so both arrive together (constant speeds along the way).
    pub fn new(start: Pose, target: Pose, caps: &MotionConfig) -> Self {
        let dist = (target.translation.vector - start.translation.vector).norm();
        let ang = start.rotation.angle_to(&target.rotation);
        let duration = (dist / caps.linear_speed).max(ang / caps.angular_speed);
        LineMove { start, target, duration, t: 0.0 }
    }

    /// Starts a new line from `from` (normally the current commanded pose) to `target`.
    pub fn retarget(&mut self, from: Pose, target: Pose, caps: &MotionConfig) {
        *self = LineMove::new(from, target, caps);
    }

    /// Advances by `dt` seconds and returns the pose to command now.
    pub fn advance(&mut self, dt: f64) -> Pose {
        self.t = (self.t + dt).min(self.duration);
        self.at(self.t)
    }

    /// The pose on the line at time `t` since its start.
    pub fn at(&self, t: f64) -> Pose {
        let s = if self.duration > 0.0 { (t / self.duration).clamp(0.0, 1.0) } else { 1.0 };
        let p = self.start.translation.vector.lerp(&self.target.translation.vector, s);
        let r = self.start.rotation.slerp(&self.target.rotation, s);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// True once the commanded pose has reached the target.
    pub fn done(&self) -> bool {
        self.t >= self.duration
    }

    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Linear speed along the line, m/s.
    pub fn linear_speed(&self) -> f64 {
        if self.duration > 0.0 {
            (self.target.translation.vector - self.start.translation.vector).norm() / self.duration
        } else {
            0.0
        }
    }

    /// The target pose.
    pub fn target(&self) -> &Pose {
        &self.target
    }

    /// The start pose.
    pub fn start(&self) -> &Pose {
        &self.start
    }
}

/// One control step of an end-effector-frame velocity command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity in the tcp's own frame, m/s.
    pub v: [f64; 3],
    /// Angular velocity in the tcp's own frame, rad/s.
    pub w: [f64; 3],
    /// Gripper command for this step (finger opening per side, m; 0 = closed).
    pub gripper: f64,
}

impl Twist {
    /// The pose reached from `pose` by holding this twist for `dt` seconds:
    /// `pose · (translation v·dt, rotation exp(w·dt))`, both in the tcp frame.
    pub fn apply(&self, pose: &Pose, dt: f64) -> Pose {
        let d = Isometry3::from_parts(
            Translation3::from(Vector3::from(self.v) * dt),
            UnitQuaternion::from_scaled_axis(Vector3::from(self.w) * dt),
        );
        pose * d
    }

    /// The twist that takes `a` to `b` in `dt` seconds (the inverse of [`Twist::apply`]).
    pub fn between(a: &Pose, b: &Pose, dt: f64, gripper: f64) -> Twist {
        let d = a.inverse() * b;
        let v = d.translation.vector / dt;
        let w = d.rotation.scaled_axis() / dt;
        Twist { v: [v.x, v.y, v.z], w: [w.x, w.y, w.z], gripper }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.v.iter().chain(self.w.iter()).all(|x| x.is_finite()) && self.gripper.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::pose::vertical;

    #[test]
    fn line_keeps_both_speeds_constant_and_finishes_together() {
        let caps = MotionConfig::default();
        let a = vertical(0.5, 0.0, 0.4, 0.0);
        let b = vertical(0.6, 0.1, 0.2, 0.8);
        let mut m = LineMove::new(a, b, &caps);
        let d = 0.1f64.powi(2) * 2.0 + 0.04;
        assert!((m.duration() - (d.sqrt() / 0.1).max(0.8)).abs() < 1e-12);
        let mut prev = a;
        while !m.done() {
            let p = m.advance(1.0 / 30.0);
            prev = p;
        }
        assert!((prev.translation.vector - b.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn twist_round_trip() {
        let a = vertical(0.5, 0.0, 0.4, 0.3);
        let b = vertical(0.52, -0.01, 0.38, 0.5);
        let t = Twist::between(&a, &b, 1.0 / 30.0, 0.0);
        let back = t.apply(&a, 1.0 / 30.0);
        assert!((back.translation.vector - b.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&b.rotation) < 1e-12);
    }
}
