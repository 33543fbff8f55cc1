//! Test object poses for both benches, under both readings of the paper's "placed randomly within
//! the task space" ([`PoseRange`]: the whole object inside it, or its centre anywhere in it), yaw
//! over the paper's 90°, with physically impossible poses redrawn and counted.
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
use crate::sim::outline::Outline;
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

/// Where object positions are drawn from: the two readings of the paper's "placed randomly
/// within the 40 × 40 cm task space".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseRange {
    /// The whole object inside the task space (the literal reading; the default): the centre
    /// uniform over the task space and the yaw over ±45°, a draw kept only when every corner of
    /// the object's outline on the table ([`Outline`]: the convex hull of its mesh vertices and
    /// other geoms' box corners, in its own frame), turned by the drawn yaw and placed at the drawn
    /// centre, lies inside the square. So the poses are uniform over the poses that hold the
    /// object inside.
    #[default]
    Inside,
    /// The object's centre anywhere in the task space (the stress reading; `full` before): objects
    /// near the edges stick out of it.
    #[serde(alias = "full")]
    Centre,
}

impl PoseRange {
    /// Both readings, the default first.
    pub const ALL: [PoseRange; 2] = [PoseRange::Inside, PoseRange::Centre];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            PoseRange::Inside => "inside",
            PoseRange::Centre => "centre",
        }
    }

    /// What the reading draws, in words.
    pub fn describe(self) -> &'static str {
        match self {
            PoseRange::Inside => "the whole object inside the task space (its outline at the drawn yaw)",
            PoseRange::Centre => "the object's centre anywhere in the task space (objects may stick out)",
        }
    }

    /// The suffix of a report's file stem for this reading: none for the default.
    pub fn stem_suffix(self) -> &'static str {
        match self {
            PoseRange::Inside => "",
            PoseRange::Centre => "-centre",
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
            "inside" => Ok(PoseRange::Inside),
            "centre" | "center" | "full" => Ok(PoseRange::Centre),
            "inset" => Err("--pose-range inset (the task space shrunk by a footprint radius) was replaced by \
                            inside, which keeps the object's exact outline inside the task space"
                .into()),
            other => Err(format!(
                "unknown pose range '{other}': use inside (the whole object inside the task space, the default) or \
                 centre (the object's centre anywhere in it)"
            )),
        }
    }
}

/// Drawn test poses and how many draws were replaced, by reason.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DrawnPoses {
    /// The poses, in order.
    pub poses: Vec<ObjectPose>,
    /// (reason, count) of the redrawn (impossible) poses, in first-seen order.
    pub redrawn: Vec<(String, usize)>,
    /// Draws outside the reading's support (under [`PoseRange::Inside`], the object sticking out
    /// of the task space), replaced before any other check: the definition of the distribution,
    /// not an impossibility.
    #[serde(default)]
    pub outside: usize,
}

impl DrawnPoses {
    /// Redrawn poses in all.
    pub fn redrawn_total(&self) -> usize {
        self.redrawn.iter().map(|(_, n)| n).sum()
    }
}

/// Draws `n` poses of an object with outline `outline` from `rng` under reading `range`: centre
/// uniform over the task space, yaw within ±[`YAW_RANGE`]; under [`PoseRange::Inside`] a draw
/// whose outline leaves the task space is replaced (counted in `outside`); then a draw for which
/// `impossible` gives a reason is replaced by the next (an error from `impossible` ends the draw).
pub fn draw(
    rng: &mut ChaCha8Rng,
    ts: &TaskSpace,
    range: PoseRange,
    outline: &Outline,
    n: usize,
    what: &str,
    mut impossible: impl FnMut(&ObjectPose) -> Result<Option<String>>,
) -> Result<DrawnPoses> {
    if range == PoseRange::Inside
        && ![0.0, YAW_RANGE, -YAW_RANGE].iter().any(|&y| outline.inside(ts, ts.center_x, ts.center_y, y))
    {
        return Err(Error::Invalid(format!(
            "{what}: the object (outline radius {:.0} mm) does not fit inside the {:.0} cm task space at the centre; \
             scale it down, or draw with --pose-range centre",
            outline.radius() * 1e3,
            ts.size * 100.0
        )));
    }
    let mut out = DrawnPoses::default();
    let budget = 1000 + 100 * n;
    let outside_budget = 100_000 + 10_000 * n;
    let mut tries = 0usize;
    let h = ts.size / 2.0;
    while out.poses.len() < n {
        let mut u = |h: f64| if h > 0.0 { rng.gen_range(-h..=h) } else { 0.0 };
        let p = ObjectPose { x: ts.center_x + u(h), y: ts.center_y + u(h), yaw: u(YAW_RANGE) };
        if range == PoseRange::Inside && !outline.inside(ts, p.x, p.y, p.yaw) {
            out.outside += 1;
            if out.outside > outside_budget {
                return Err(Error::Invalid(format!(
                    "{what}: only {} of {n} poses hold the object inside the task space after {} draws; the object \
                     barely fits: scale it down, or draw with --pose-range centre",
                    out.poses.len(),
                    out.outside
                )));
            }
            continue;
        }
        tries += 1;
        if tries > budget {
            return Err(Error::Invalid(format!(
                "{what}: only {} of {n} test poses are possible after {budget} draws (redrawn: {}); the task \
                 space or the object does not suit this robot",
                out.poses.len(),
                reasons_text(&out.redrawn)
            )));
        }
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

/// The larger of an object's offsets (x, y) from the task space's centre, m: the ring a pose
/// falls in ([`RINGS`]).
pub fn offset(ts: &TaskSpace, x: f64, y: f64) -> f64 {
    (x - ts.center_x).abs().max((y - ts.center_y).abs())
}

/// The rings reports split every finding by: (label, lower, upper bound of [`offset`], m).
pub const RINGS: [(&str, f64, f64); 3] =
    [("offset < 8 cm", 0.0, 0.08), ("offset 8–16 cm", 0.08, 0.16), ("offset ≥ 16 cm", 0.16, f64::INFINITY)];

/// The index into [`RINGS`] of an offset.
pub fn ring(offset: f64) -> usize {
    RINGS.iter().position(|r| offset < r.2).unwrap_or(RINGS.len() - 1)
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

    fn bar() -> Outline {
        // A 16 × 4 cm bar.
        let p = [[-0.08, -0.02], [0.08, -0.02], [0.08, 0.02], [-0.08, 0.02]];
        Outline::of(&p.iter().map(|p| nalgebra::Point3::new(p[0], p[1], 0.0)).collect::<Vec<_>>())
    }

    #[test]
    fn centre_spans_the_task_space_and_inside_keeps_the_outline_in_it() {
        let ts = TaskSpace::default();
        let o = bar();
        let d = draw(&mut ChaCha8Rng::seed_from_u64(1), &ts, PoseRange::Centre, &o, 400, "t", |_| Ok(None)).unwrap();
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
        assert_eq!(d.outside, 0);
        assert!(d.poses.iter().any(|p| !o.inside(&ts, p.x, p.y, p.yaw)), "centre poses stick out near the edges");
        let i = draw(&mut ChaCha8Rng::seed_from_u64(1), &ts, PoseRange::Inside, &o, 400, "t", |_| Ok(None)).unwrap();
        assert!(i.poses.iter().all(|p| o.inside(&ts, p.x, p.y, p.yaw)));
        assert!(i.outside > 100, "a 16 cm bar sticks out of a 40 cm square often: {}", i.outside);
        // The inside poses still reach the edges along the bar's short side, yaw ±45° included.
        let reach = i.poses.iter().map(|p| offset(&ts, p.x, p.y)).fold(0.0, f64::max);
        assert!(reach > 0.14, "{reach}");
        assert!(i.poses.iter().any(|p| p.yaw.abs() > 0.9 * YAW_RANGE));
    }

    #[test]
    fn an_object_that_cannot_fit_is_named_before_any_draw() {
        let ts = TaskSpace { size: 0.1, ..TaskSpace::default() };
        let e = draw(&mut rng_for(0, "bar"), &ts, PoseRange::Inside, &bar(), 3, "object 'bar'", |_| Ok(None))
            .unwrap_err()
            .to_string();
        assert!(e.contains("object 'bar'") && e.contains("does not fit") && e.contains("centre"), "{e}");
        assert!(draw(&mut rng_for(0, "bar"), &ts, PoseRange::Centre, &bar(), 3, "b", |_| Ok(None)).is_ok());
    }

    #[test]
    fn rings_split_by_the_larger_offset() {
        let ts = TaskSpace::default();
        assert_eq!(ring(offset(&ts, ts.center_x + 0.05, ts.center_y - 0.07)), 0);
        assert_eq!(ring(offset(&ts, ts.center_x + 0.05, ts.center_y - 0.09)), 1);
        assert_eq!(ring(offset(&ts, ts.center_x - 0.19, ts.center_y)), 2);
    }

    #[test]
    fn impossible_draws_are_replaced_and_counted_and_the_sequence_is_prefix_stable() {
        let ts = TaskSpace::default();
        let far = |p: &ObjectPose| Ok((p.x > ts.center_x + 0.1).then(|| "far".to_string()));
        let o = Outline { corners: vec![[0.0, 0.0]] };
        let a = draw(&mut rng_for(3, "x"), &ts, PoseRange::Centre, &o, 50, "t", far).unwrap();
        assert!(a.poses.iter().all(|p| p.x <= ts.center_x + 0.1));
        assert!(a.redrawn_total() > 5, "about a quarter of the draws are far: {:?}", a.redrawn);
        assert_eq!(a.redrawn[0].0, "far");
        let b = draw(&mut rng_for(3, "x"), &ts, PoseRange::Centre, &o, 20, "t", far).unwrap();
        assert_eq!(b.poses[..], a.poses[..20]);
        let none = draw(&mut rng_for(3, "x"), &ts, PoseRange::Centre, &o, 3, "obj", |_| Ok(Some("never".into())));
        let e = none.unwrap_err().to_string();
        assert!(e.contains("obj") && e.contains("never"), "{e}");
    }

    #[test]
    fn range_names_parse() {
        assert_eq!("inside".parse::<PoseRange>(), Ok(PoseRange::Inside));
        assert_eq!("centre".parse::<PoseRange>(), Ok(PoseRange::Centre));
        assert_eq!("full".parse::<PoseRange>(), Ok(PoseRange::Centre), "the old name of the centre reading");
        assert!("inset".parse::<PoseRange>().unwrap_err().contains("inside"));
        assert!("wide".parse::<PoseRange>().unwrap_err().contains("centre"));
        let old: PoseRange = serde_json::from_str("\"full\"").unwrap();
        assert_eq!(old, PoseRange::Centre, "older runs' JSON reads as the centre reading");
    }
}
