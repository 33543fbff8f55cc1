//! The scripted demonstrator and its recorder. A script is a list of segments whose waypoints
//! are named sites in the task's scene (a site's frame is the tcp frame at that waypoint,
//! expressed in the object frame), timed like a person's motion: smooth (minimum-jerk) moves for
//! careful phases, accelerating strikes and flicks for hammer and scoop, gripper ramps to grasp
//! or let go.
//!
//! [`record`] runs a script from the training pose exactly as an episode runs a demo (start at
//! the vertical bottleneck, rotate by R through the physics) and records every control step as
//! the commanded tcp-frame twist `Twist::between(previous command, next command, dt, gripper)`,
//! executing that very twist through [`TaskEnv::step_twist`], so the recording is what a replay
//! will command. The first waypoint is the demo's true first pose: the bottleneck takes its
//! position and heading with a vertical orientation, and R is the rest.

use nalgebra::Isometry3;

use crate::error::{Error, Result};
use crate::sim::pose::{vertical, yaw_of, Pose};
use crate::sim::Twist;
use crate::tasks::conditions::Verdict;
use crate::tasks::demo::Demo;
use crate::tasks::env::{ObjectPose, TaskEnv};
use crate::tasks::episode::{rotate_by, EpisodeOptions};

/// Where a move goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Wp {
    /// The frame of a named site (the tcp pose there, in the object frame).
    Site(&'static str),
    /// The previous waypoint moved by (dx, dy, dz) in the object frame (z up), m.
    Shift([f64; 3]),
    /// The previous waypoint moved by (dx, dy, dz) in its own tcp frame (z = approach), m.
    Tool([f64; 3]),
}

/// Time law of a move (fraction of the path as a function of the fraction of the time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Minimum jerk: starts and ends at rest (a person's point-to-point motion).
    Smooth,
    /// Constant speed.
    Linear,
    /// Starts at rest and accelerates to twice the mean speed at the end (a strike or flick:
    /// the motion is stopped by the contact, or by the next segment).
    Strike,
}

impl Profile {
    fn s(self, tau: f64) -> f64 {
        let t = tau.clamp(0.0, 1.0);
        match self {
            Profile::Smooth => t * t * t * (10.0 - 15.0 * t + 6.0 * t * t),
            Profile::Linear => t,
            Profile::Strike => t * t,
        }
    }
}

/// One segment of a script.
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    /// Move the tcp to a waypoint in `secs` seconds (position along a line, orientation by
    /// slerp), gripper command unchanged.
    Move {
        /// Target.
        to: Wp,
        /// Duration, s.
        secs: f64,
        /// Time law.
        profile: Profile,
    },
    /// Hold the pose while ramping the gripper command linearly to `to` over `secs`.
    Grip {
        /// Final gripper command (finger opening per side, m).
        to: f64,
        /// Duration, s.
        secs: f64,
    },
    /// Hold the pose and gripper for `secs`.
    Wait {
        /// Duration, s.
        secs: f64,
    },
    /// Swing the tcp (position and orientation) about the z axis of a named site by `angle`
    /// (right-handed, rad) in `secs` seconds: following a hinged part held in the gripper.
    Orbit {
        /// Site whose z axis is the rotation axis (e.g. a hinge).
        about: &'static str,
        /// Angle, rad.
        angle: f64,
        /// Duration, s.
        secs: f64,
        /// Time law.
        profile: Profile,
    },
}

/// A scripted demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    /// Site of the demo's true first pose (the bottleneck is its vertical version).
    pub start: &'static str,
    /// Gripper command at the start.
    pub gripper: f64,
    /// The segments, in order.
    pub segs: Vec<Seg>,
}

/// Shortcut: a smooth move to a site.
pub fn to(site: &'static str, secs: f64) -> Seg {
    Seg::Move { to: Wp::Site(site), secs, profile: Profile::Smooth }
}

/// Shortcut: a smooth move by (dx, dy, dz) in the object frame.
pub fn shift(d: [f64; 3], secs: f64) -> Seg {
    Seg::Move { to: Wp::Shift(d), secs, profile: Profile::Smooth }
}

/// The bottleneck and R for a true first pose: same position, vertical with the pose's
/// heading; `first = bottleneck · R`.
pub fn bottleneck_of(first: &Pose) -> (Pose, nalgebra::UnitQuaternion<f64>) {
    let t = first.translation.vector;
    let b = vertical(t.x, t.y, t.z, yaw_of(&first.rotation));
    let r = b.rotation.inverse() * first.rotation;
    (b, r)
}

/// Runs the script at the training pose and records the demo. Returns it with the verdict of
/// the task's success check on the settled final state.
pub fn record(env: &mut TaskEnv, script: &Script, opts: &EpisodeOptions) -> Result<(Demo, Verdict)> {
    let cfg = env.world.settings().clone();
    let dt = cfg.sim.dt();
    let object = ObjectPose::training(&cfg.task_space);
    env.place_object(&object);
    let frame = object.pose();
    // Resolve every waypoint once, at the training pose.
    let first = frame * env.site_in_object(script.start)?;
    // Each segment's end pose, and the rotation axis (a world pose) of orbits.
    let mut targets: Vec<(Pose, Option<Pose>, &Seg)> = Vec::new();
    let mut last = first;
    for seg in &script.segs {
        let mut axis = None;
        match seg {
            Seg::Move { to, .. } => {
                last = match to {
                    Wp::Site(s) => frame * env.site_in_object(s)?,
                    Wp::Shift(d) => {
                        let mut p = last;
                        p.translation.vector += frame.rotation * nalgebra::Vector3::from(*d);
                        p
                    }
                    Wp::Tool(d) => last * Isometry3::translation(d[0], d[1], d[2]),
                };
            }
            Seg::Orbit { about, angle, .. } => {
                let a = frame * env.site_in_object(about)?;
                last = orbit(&a, *angle, &last);
                axis = Some(a);
            }
            _ => {}
        }
        targets.push((last, axis, seg));
    }
    let (b, r) = bottleneck_of(&first);
    env.reset(&object, &b, script.gripper)?;
    rotate_by(env, &r, opts.rotate_speed);
    let mut prev = env.world.commanded_pose();
    let mut gripper = script.gripper;
    let mut twists = Vec::new();
    let mut emit = |env: &mut TaskEnv, prev: &mut Pose, next: Pose, g: f64| {
        let tw = Twist::between(prev, &next, dt, g);
        env.step_twist(&tw);
        *prev = env.world.commanded_pose();
        twists.push(tw);
    };
    for (target, axis, seg) in targets {
        match seg {
            Seg::Orbit { angle, secs, profile, .. } => {
                let (a, p0) = (axis.unwrap_or(frame), prev);
                let n = steps(*secs, dt)?;
                for k in 1..=n {
                    let s = profile.s(k as f64 / n as f64);
                    emit(env, &mut prev, orbit(&a, angle * s, &p0), gripper);
                }
            }
            Seg::Move { secs, profile, .. } => {
                let a = prev;
                let n = steps(*secs, dt)?;
                for k in 1..=n {
                    let s = profile.s(k as f64 / n as f64);
                    emit(env, &mut prev, lerp(&a, &target, s), gripper);
                }
            }
            Seg::Grip { to, secs } => {
                let g0 = gripper;
                let n = steps(*secs, dt)?;
                for k in 1..=n {
                    gripper = g0 + (to - g0) * k as f64 / n as f64;
                    {
                        let here = prev;
                        emit(env, &mut prev, here, gripper);
                    }
                }
            }
            Seg::Wait { secs } => {
                for _ in 0..steps(*secs, dt)? {
                    {
                        let here = prev;
                        emit(env, &mut prev, here, gripper);
                    }
                }
            }
        }
    }
    let settle = (opts.settle_s * cfg.sim.control_hz).round() as usize;
    env.hold(settle);
    let verdict = env.judge();
    let demo = Demo {
        task: env.task().name().to_string(),
        control_hz: cfg.sim.control_hz,
        object_training_pose: object,
        bottleneck_in_object: frame.inverse() * b,
        bottleneck_in_robot: b,
        rotation_r: r,
        twists,
    };
    Ok((demo, verdict))
}

fn steps(secs: f64, dt: f64) -> Result<usize> {
    if !(secs.is_finite() && secs > 0.0) {
        return Err(Error::Invalid(format!("script segment duration must be > 0 s (got {secs})")));
    }
    Ok((secs / dt).round().max(1.0) as usize)
}

/// `p` rotated by `angle` about the z axis of the frame `axis`.
fn orbit(axis: &Pose, angle: f64, p: &Pose) -> Pose {
    let r = Isometry3::rotation(nalgebra::Vector3::z() * angle);
    axis * r * axis.inverse() * p
}

fn lerp(a: &Pose, b: &Pose, s: f64) -> Pose {
    let p = a.translation.vector.lerp(&b.translation.vector, s);
    let r = a.rotation.try_slerp(&b.rotation, s, 1e-9).unwrap_or(b.rotation);
    Isometry3::from_parts(p.into(), r)
}
