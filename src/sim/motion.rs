//! The two motion primitives of the method, as trajectory generators the world executes one
//! control step at a time:
//! - [`LineMove`]: a straight line to a target pose at constant linear and angular speed
//!   (both finish together), re-targetable at every control step;
//! - [`Twist`]: one step of a stream of end-effector-frame velocities (plus a gripper command),
//!   the primitive that records and replays a demonstration.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::sim::pose::Pose;
use crate::sim::settings::MotionConfig;

/// A straight-line move from a start pose to a target pose: position interpolated linearly,
/// orientation by slerp, at constant speed, with short linear speed ramps (`blend_time`) at the
/// start and the end so that the commanded speed never jumps (a jump kicks the arm off the line).
#[derive(Debug, Clone)]
pub struct LineMove {
    start: Pose,
    target: Pose,
    /// Duration at full speed, s.
    cruise: f64,
    /// Progress along the line, 0..1.
    sigma: f64,
    /// Current speed as a fraction of the full speed, 0..1.
    frac: f64,
    blend: f64,
}

impl LineMove {
    /// A move from `start` to `target` whose linear speed is at most `caps.linear_speed` and
    /// angular speed at most `caps.angular_speed`; the slower of the two sets the duration and
    /// the other is scaled so both arrive together (constant speeds along the way).
    pub fn new(start: Pose, target: Pose, caps: &MotionConfig) -> Self {
        Self::with_speed(start, target, caps, 0.0)
    }

    fn with_speed(start: Pose, target: Pose, caps: &MotionConfig, frac: f64) -> Self {
        let dist = (target.translation.vector - start.translation.vector).norm();
        let ang = start.rotation.angle_to(&target.rotation);
        let cruise = (dist / caps.linear_speed).max(ang / caps.angular_speed);
        LineMove { start, target, cruise, sigma: if cruise > 0.0 { 0.0 } else { 1.0 }, frac, blend: caps.blend_time }
    }

    /// Starts a new line from `from` (normally the current commanded pose) to `target`, keeping
    /// the current speed (no new ramp-up).
    pub fn retarget(&mut self, from: Pose, target: Pose, caps: &MotionConfig) {
        *self = LineMove::with_speed(from, target, caps, self.frac);
    }

    /// Advances by `dt` seconds and returns the pose to command now.
    pub fn advance(&mut self, dt: f64) -> Pose {
        if self.sigma < 1.0 {
            let remaining = 1.0 - self.sigma;
            let (accel, brake) = if self.blend > 0.0 {
                ((self.frac + dt / self.blend).min(1.0), (2.0 * self.cruise * remaining / self.blend).sqrt())
            } else {
                (1.0, 1.0)
            };
            self.frac = accel.min(brake).max(0.0);
            let step = self.frac * dt / self.cruise;
            self.sigma = if step >= remaining { 1.0 } else { self.sigma + step };
        }
        self.at_fraction(self.sigma)
    }

    /// The pose at progress `s` (0 = start, 1 = target).
    pub fn at_fraction(&self, s: f64) -> Pose {
        let s = s.clamp(0.0, 1.0);
        let p = self.start.translation.vector.lerp(&self.target.translation.vector, s);
        let r = self.start.rotation.slerp(&self.target.rotation, s);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// True once the commanded pose has reached the target.
    pub fn done(&self) -> bool {
        self.sigma >= 1.0
    }

    /// Duration at full speed (without the ramps), s.
    pub fn duration(&self) -> f64 {
        self.cruise
    }

    /// Linear speed along the line at full speed, m/s.
    pub fn linear_speed(&self) -> f64 {
        if self.cruise > 0.0 {
            (self.target.translation.vector - self.start.translation.vector).norm() / self.cruise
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
        let dt = 1.0 / 30.0;
        let mut poses = vec![a];
        while !m.done() {
            poses.push(m.advance(dt));
            assert!(poses.len() < 1000);
        }
        let last = poses.last().unwrap();
        assert!((last.translation.vector - b.translation.vector).norm() < 1e-12);
        // Speed: ramps up, cruises at exactly the cap, ramps down; never above the cap.
        let speeds: Vec<f64> =
            poses.windows(2).map(|w| (w[1].translation.vector - w[0].translation.vector).norm() / dt).collect();
        let v = m.linear_speed();
        assert!(speeds.iter().all(|&s| s <= v * (1.0 + 1e-9)));
        let n = speeds.len();
        for s in &speeds[n / 10..n - n / 10] {
            assert!((s - v).abs() < 1e-9, "{s} vs {v}");
        }
        // Total time = cruise + one blend time (ramps of blend/2 average speed each end).
        let t = n as f64 * dt;
        assert!((t - (m.duration() + caps.blend_time)).abs() < 2.0 * dt, "{t}");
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
