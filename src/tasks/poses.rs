//! Test object poses for both benches: position uniform over the whole task space and yaw over
//! the paper's 90° (or, as an explicit option, the old inset range), with physically impossible
//! poses redrawn and counted.
//!
//! A pose is *impossible* when no method could succeed there for reasons of the robot, not of
//! vision: the fixture reaches into the robot's base, the bottleneck lies outside the region the
//! approach may go to, or the arm cannot reach the bottleneck (or, for a task, a pose along the
//! demonstration's replay) within its joint limits. The checks are kinematic and use no outcome of
//! any method, so redrawing does not select easy poses. Pose `i` is the `i`-th possible draw of
//! the seeded sequence: a run with more poses shares its first poses with a shorter one.

use std::fmt;
use std::str::FromStr;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::pose::Pose;
use crate::sim::robot::Joints;
use crate::sim::settings::TaskSpace;
use crate::sim::World;
use crate::tasks::demo::Demo;
use crate::tasks::env::ObjectPose;

/// Object yaw is uniform within this many radians of the training yaw (±45°: the paper's 90°).
pub const YAW_RANGE: f64 = std::f64::consts::FRAC_PI_4;

/// The approach may go this far (m) outside the task space (the estimators' bounds).
pub const APPROACH_MARGIN: f64 = 0.1;

/// No part of a fixture may come closer than this (m) to the robot base's axis: the base
/// cylinder (9 cm radius) plus 3 cm.
pub const BASE_CLEARANCE: f64 = 0.12;

/// Where object positions are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseRange {
    /// Uniform over the whole task space (the paper: "randomly within the 40 × 40 cm task space").
    #[default]
    Full,
    /// The task space shrunk by the object's footprint radius, so the whole fixture stays inside
    /// it at any yaw (this harness's behaviour before; easier, centred poses).
    Inset,
}

impl PoseRange {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            PoseRange::Full => "full",
            PoseRange::Inset => "inset",
        }
    }

    /// Half-width of the position range for an object of footprint radius `footprint`, m.
    pub fn half_width(self, ts: &TaskSpace, footprint: f64) -> f64 {
        match self {
            PoseRange::Full => ts.size / 2.0,
            PoseRange::Inset => (ts.size / 2.0 - footprint).max(0.0),
        }
    }
}

impl fmt::Display for PoseRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PoseRange {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "full" => Ok(PoseRange::Full),
            "inset" => Ok(PoseRange::Inset),
            other => Err(format!(
                "unknown pose range '{other}': use full (the whole task space, the paper's) or inset (shrunk by \
                 the object's footprint)"
            )),
        }
    }
}

/// Drawn test poses and how many impossible draws were replaced, by reason.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DrawnPoses {
    /// The poses, in order.
    pub poses: Vec<ObjectPose>,
    /// (reason, count) of the redrawn poses, in first-seen order.
    pub redrawn: Vec<(String, usize)>,
}

impl DrawnPoses {
    /// Redrawn poses in all.
    pub fn redrawn_total(&self) -> usize {
        self.redrawn.iter().map(|(_, n)| n).sum()
    }
}

/// Draws `n` poses from `rng`: position uniform within ±`half` of the task space's centre, yaw
/// within ±[`YAW_RANGE`]; a draw for which `impossible` gives a reason is replaced by the next
/// (an error from `impossible` ends the draw).
pub fn draw(
    rng: &mut ChaCha8Rng,
    ts: &TaskSpace,
    half: f64,
    n: usize,
    what: &str,
    mut impossible: impl FnMut(&ObjectPose) -> Result<Option<String>>,
) -> Result<DrawnPoses> {
    let mut out = DrawnPoses::default();
    let budget = 1000 + 100 * n;
    let mut tries = 0usize;
    while out.poses.len() < n {
        tries += 1;
        if tries > budget {
            return Err(Error::Invalid(format!(
                "{what}: only {} of {n} test poses are possible after {budget} draws (redrawn: {}); the task \
                 space or the object does not suit this robot",
                out.poses.len(),
                reasons_text(&out.redrawn)
            )));
        }
        let mut u = |h: f64| if h > 0.0 { rng.gen_range(-h..=h) } else { 0.0 };
        let p = ObjectPose { x: ts.center_x + u(half), y: ts.center_y + u(half), yaw: u(YAW_RANGE) };
        match impossible(&p)? {
            None => out.poses.push(p),
            Some(reason) => match out.redrawn.iter_mut().find(|(r, _)| *r == reason) {
                Some((_, k)) => *k += 1,
                None => out.redrawn.push((reason, 1)),
            },
        }
    }
    Ok(out)
}

/// "3 (bottleneck unreachable: 2, …)" or "none".
pub fn reasons_text(redrawn: &[(String, usize)]) -> String {
    if redrawn.is_empty() {
        return "none".into();
    }
    redrawn.iter().map(|(r, k)| format!("{r}: {k}")).collect::<Vec<_>>().join(", ")
}

/// The seeded pose sequence of a scene: the same for every method, network and training seed.
pub fn rng_for(seed: u64, scene: &str) -> ChaCha8Rng {
    crate::seeds::Seed::root(seed).child("poses").child(scene).rng()
}

/// The kinematic and geometric checks of one pose (see the module docs); `path` holds the tcp
/// poses the interaction would command after the bottleneck (empty for reaching).
pub fn impossible(
    world: &mut World,
    ts: &TaskSpace,
    object: &ObjectPose,
    footprint: f64,
    bottleneck: &Pose,
    path: &[Pose],
) -> Option<String> {
    if object.x.hypot(object.y) - footprint < BASE_CLEARANCE {
        return Some("fixture reaches into the robot base".into());
    }
    let b = bottleneck.translation.vector;
    let h = ts.size / 2.0 + APPROACH_MARGIN;
    if (b.x - ts.center_x).abs() > h || (b.y - ts.center_y).abs() > h {
        return Some("bottleneck outside the approach region".into());
    }
    let home = Joints::from(crate::sim::robot::HOME);
    let at_b = world.solve_ik(&home, bottleneck);
    if !at_b.converged {
        return Some("bottleneck unreachable".into());
    }
    let mut q = at_b.q;
    for p in path {
        let out = world.solve_ik(&q, p);
        if !out.converged {
            return Some("demonstration's path unreachable".into());
        }
        q = out.q;
    }
    None
}

/// The tcp poses a demo's interaction commands from the bottleneck `b`: R, then every
/// `stride`-th pose of the replayed twists, and the last.
pub fn demo_path(demo: &Demo, b: &Pose, dt: f64, stride: usize) -> Vec<Pose> {
    let mut p = b * nalgebra::Isometry3::from_parts(nalgebra::Translation3::identity(), demo.rotation_r);
    let mut out = vec![p];
    let n = demo.twists.len();
    for (i, t) in demo.twists.iter().enumerate() {
        p = t.apply(&p, dt);
        if (i + 1) % stride.max(1) == 0 || i + 1 == n {
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn full_range_spans_the_task_space_and_inset_does_not() {
        let ts = TaskSpace::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let d = draw(&mut rng, &ts, PoseRange::Full.half_width(&ts, 0.1), 400, "t", |_| Ok(None)).unwrap();
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for p in &d.poses {
            for (k, v) in [p.x - ts.center_x, p.y - ts.center_y, p.yaw].into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
        // 400 uniform draws: each extreme within 2 % of its bound (p ≈ 1e-3 of failing).
        for k in 0..2 {
            assert!(lo[k] < -0.19 && hi[k] > 0.19, "axis {k}: [{}, {}]", lo[k], hi[k]);
        }
        assert!(lo[2] < -0.97 * YAW_RANGE && hi[2] > 0.97 * YAW_RANGE);
        assert!((PoseRange::Inset.half_width(&ts, 0.1) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn impossible_draws_are_replaced_and_counted_and_the_sequence_is_prefix_stable() {
        let ts = TaskSpace::default();
        let far = |p: &ObjectPose| Ok((p.x > ts.center_x + 0.1).then(|| "far".to_string()));
        let a = draw(&mut rng_for(3, "x"), &ts, 0.2, 50, "t", far).unwrap();
        assert!(a.poses.iter().all(|p| p.x <= ts.center_x + 0.1));
        assert!(a.redrawn_total() > 5, "about a quarter of the draws are far: {:?}", a.redrawn);
        assert_eq!(a.redrawn[0].0, "far");
        let b = draw(&mut rng_for(3, "x"), &ts, 0.2, 20, "t", far).unwrap();
        assert_eq!(b.poses[..], a.poses[..20]);
        let none = draw(&mut rng_for(3, "x"), &ts, 0.2, 3, "obj", |_| Ok(Some("never".into())));
        let e = none.unwrap_err().to_string();
        assert!(e.contains("obj") && e.contains("never"), "{e}");
    }

    #[test]
    fn range_names_parse() {
        assert_eq!("full".parse::<PoseRange>(), Ok(PoseRange::Full));
        assert_eq!("inset".parse::<PoseRange>(), Ok(PoseRange::Inset));
        assert!("wide".parse::<PoseRange>().unwrap_err().contains("full"));
    }
}
