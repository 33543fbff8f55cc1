//! One interaction episode, the method's fine phase: from a start pose at the bottleneck height
//! (the true bottleneck for the oracle, or wherever an estimator's approach ended), rotate by R
//! through the physics, replay the demo's twists U open loop with [`World::step_twist`], let the
//! scene settle, and judge the task from the final state.
//!
//! [`run_episode`] does all of it from a reset; a learned method that has run its own approach
//! in a [`TaskEnv`] calls [`finish_episode`] instead. [`evaluate`] runs many object poses in
//! parallel (one world per worker; every episode starts from a full reset, so results do not
//! depend on the schedule).
//!
//! [`World::step_twist`]: crate::sim::World::step_twist

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::sim::pose::Pose;
use crate::sim::settings::{TaskSpace, WorldSettings};
use crate::tasks::demo::Demo;
use crate::tasks::env::{load_model, ObjectPose, TaskEnv};
use crate::tasks::poses::{self, DrawnPoses, PoseRange};
use crate::tasks::Task;

/// Where the interaction starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EpisodeStart {
    /// The true bottleneck T_RO · T_OB (the paper's Oracle: reveals controller error only).
    Oracle,
    /// A given tcp pose (normally vertical, at the bottleneck height): an estimate.
    Pose(Pose),
    /// The true bottleneck shifted by this vector in the robot frame, m (null checks).
    Offset([f64; 3]),
}

/// Episode settings.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeOptions {
    /// Time the scene is left to settle after the replay, s (arm holding its last command).
    pub settle_s: f64,
    /// Angular speed of the rotation by R at the bottleneck, rad/s.
    pub rotate_speed: f64,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        EpisodeOptions { settle_s: 1.0, rotate_speed: 0.5 }
    }
}

/// What an episode achieved.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The success check held on the final state.
    pub success: bool,
    /// Why not, when it failed ("plug pins inserted ≥ 10 mm: ...").
    pub reason: Option<String>,
    /// The success check's measured values on the final state.
    pub metrics: Vec<(String, f64)>,
    /// The tcp pose the interaction started from (before R).
    pub start: Pose,
    /// The true bottleneck for this object pose.
    pub bottleneck: Pose,
    /// Control steps of the interaction (R, replay, settle).
    pub steps: usize,
}

/// Rotates the tcp by `r` (in its own frame) from the commanded pose, at `speed` rad/s.
/// Returns the control steps taken.
pub fn rotate_by(env: &mut TaskEnv, r: &UnitQuaternion<f64>, speed: f64) -> usize {
    let a = env.world.commanded_pose();
    let b = a * Isometry3::from_parts(Translation3::identity(), *r);
    let angle = r.angle();
    if angle < 1e-9 {
        return 0;
    }
    let n = (angle / (speed * env.world.dt())).ceil().max(1.0) as usize;
    for k in 1..=n {
        let p = a.lerp_slerp(&b, k as f64 / n as f64);
        env.step_toward(&p);
    }
    n
}

/// The interaction from wherever the tcp is now: rotate by R, replay U, settle. Returns the
/// control steps taken.
pub fn interact(env: &mut TaskEnv, demo: &Demo, opts: &EpisodeOptions) -> usize {
    let mut steps = rotate_by(env, &demo.rotation_r, opts.rotate_speed);
    for t in &demo.twists {
        env.step_twist(t);
    }
    steps += demo.twists.len();
    let settle = (opts.settle_s * env.world.settings().sim.control_hz).round() as usize;
    env.hold(settle);
    steps + settle
}

/// Finishes an episode whose approach has already brought the tcp to its start pose:
/// [`interact`], then judge.
pub fn finish_episode(env: &mut TaskEnv, demo: &Demo, opts: &EpisodeOptions) -> Outcome {
    let start = env.world.commanded_pose();
    let bottleneck = demo.bottleneck(&env.object());
    let steps = interact(env, demo, opts);
    let v = env.judge();
    Outcome { success: v.ok, reason: v.reason, metrics: v.metrics, start, bottleneck, steps }
}

/// One episode from a reset: the object at `object`, the tcp (and held tool) at `start`.
pub fn run_episode(
    env: &mut TaskEnv,
    demo: &Demo,
    object: &ObjectPose,
    start: &EpisodeStart,
    opts: &EpisodeOptions,
) -> Result<Outcome> {
    let b = demo.bottleneck(object);
    let p = match start {
        EpisodeStart::Oracle => b,
        EpisodeStart::Pose(p) => *p,
        EpisodeStart::Offset(d) => {
            Isometry3::from_parts(Translation3::from(b.translation.vector + Vector3::from(*d)), b.rotation)
        }
    };
    env.reset(object, &p, demo.initial_gripper())?;
    Ok(finish_episode(env, demo, opts))
}

/// Checks a demo against its task's scene: it starts no lower than the object's highest point,
/// a held tool's lowest point is above it too (the approach must be collision free), and its
/// replay from the training bottleneck stays within the arm's joint speed limits (a faster demo
/// could not be replayed as recorded: the controller would cut it short, and a physics blow-up
/// would read as an ordinary task failure).
pub fn check_demo(env: &mut TaskEnv, demo: &Demo) -> Result<()> {
    check_demo_geometry(env, demo)?;
    let object = demo.object_training_pose;
    env.reset(&object, &demo.bottleneck_in_robot, demo.initial_gripper())?;
    rotate_by(env, &demo.rotation_r, EpisodeOptions::default().rotate_speed);
    for (k, t) in demo.twists.iter().enumerate() {
        let d = env.step_twist(t).speed_demand;
        if d > MAX_SPEED_DEMAND {
            return Err(Error::Invalid(format!(
                "demo of '{}': row twists[{k}] asks a joint for {d:.1}× its speed limit (motion.joint_speed_scale × \
                 Sawyer's limits) at that point of the replay; the arm cannot follow it as recorded: record it more \
                 slowly",
                demo.task
            )));
        }
    }
    Ok(())
}

/// How far past a joint's speed limit a demo row may ask. The controller slows such a step down
/// and catches up over the next ones: the recorded scoop flick asks for up to 1.48× for four steps
/// and its oracle replay still succeeds 20/20; at 3× the replay is no longer the demo.
pub const MAX_SPEED_DEMAND: f64 = 3.0;

fn check_demo_geometry(env: &mut TaskEnv, demo: &Demo) -> Result<()> {
    let object = demo.object_training_pose;
    env.reset(&object, &demo.bottleneck_in_robot, demo.initial_gripper()).map_err(|e| match e {
        Error::Motion(m) => Error::Invalid(format!(
            "demo of '{}': its bottleneck (bottleneck_in_robot, {:?} m; bottleneck_in_object placed at \
             object_training_pose) is out of the arm's reach ({m}): record the demo with its first pose within \
             reach, above the task space",
            demo.task,
            demo.bottleneck_in_robot.translation.vector.as_slice()
        )),
        e => e,
    })?;
    let top = env.object_top();
    let z = demo.bottleneck_in_robot.translation.z;
    if z < top {
        return Err(Error::Invalid(format!(
            "demo of '{}' starts at z = {:.1} mm, below the object's highest point ({:.1} mm); the paper requires \
             the demonstration to start no lower than it",
            demo.task,
            z * 1e3,
            top * 1e3
        )));
    }
    if let Some(bottom) = env.tool_bottom() {
        if bottom < top {
            return Err(Error::Invalid(format!(
                "demo of '{}': the held tool's lowest point ({:.1} mm) is below the object's highest point \
                 ({:.1} mm) at the bottleneck",
                demo.task,
                bottom * 1e3,
                top * 1e3
            )));
        }
    }
    Ok(())
}

/// Why a pose is redrawn when the demo replayed from the true bottleneck fails there.
pub const ORACLE_FAILS: &str = "the demo replayed from the true bottleneck fails";

/// Which poses [`sample_object_poses`] redraws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseChecks {
    /// Physically impossible whatever the method: the base, the approach region, the arm's
    /// reach at the bottleneck and along the demo's replay ([`poses::impossible`]).
    Kinematic,
    /// Those, and poses on which the demo replayed from the true bottleneck fails (an oracle
    /// episode per pose; the benches' poses, so the Oracle row measures nothing but the sim).
    Oracle,
}

/// `n` test poses for the task of `env` with its `demo`, seeded by `seed` and the task's name (so
/// a task's poses do not depend on which other tasks run), drawn over `range` of the task space
/// (see [`poses`]); poses that fail `checks` are redrawn and counted. Pose i is the i-th draw
/// that passes, so more poses extend fewer.
pub fn sample_object_poses(
    env: &mut TaskEnv,
    demo: &Demo,
    ts: &TaskSpace,
    n: usize,
    seed: u64,
    range: PoseRange,
    checks: PoseChecks,
) -> Result<DrawnPoses> {
    sample_object_poses_with(env, demo, ts, n, seed, range, checks, &|| {})
}

/// [`sample_object_poses`], calling `on_pose` after each pose it keeps (the benches' progress:
/// with [`PoseChecks::Oracle`] every candidate costs an episode, so thousands of poses take
/// minutes, and a run must show that it is moving).
#[allow(clippy::too_many_arguments)]
pub fn sample_object_poses_with(
    env: &mut TaskEnv,
    demo: &Demo,
    ts: &TaskSpace,
    n: usize,
    seed: u64,
    range: PoseRange,
    checks: PoseChecks,
    on_pose: &(dyn Fn() + Sync),
) -> Result<DrawnPoses> {
    let (name, footprint) = (env.task().name().to_string(), env.task().spec().footprint);
    let outline = env.fixture_outline();
    let mut rng = crate::tasks::poses::rng_for(seed, &name);
    let dt = 1.0 / demo.control_hz;
    let opts = EpisodeOptions::default();
    poses::draw(&mut rng, ts, range, &outline, n, &format!("task '{name}'"), |p| {
        let b = demo.bottleneck(p);
        if let Some(why) = poses::impossible(&mut env.world, ts, p, footprint, &b, &poses::demo_path(demo, &b, dt, 10))
        {
            return Ok(Some(why));
        }
        if checks == PoseChecks::Oracle && !run_episode(env, demo, p, &EpisodeStart::Oracle, &opts)?.success {
            return Ok(Some(ORACLE_FAILS.into()));
        }
        on_pose();
        Ok(None)
    })
}

/// Results of one task over many object poses.
#[derive(Debug, Clone)]
pub struct TaskReport {
    /// Task name.
    pub task: String,
    /// Each object pose with its outcome, in order.
    pub results: Vec<(ObjectPose, Outcome)>,
    /// Wall time of the whole evaluation, s.
    pub wall_s: f64,
}

impl TaskReport {
    /// Successful episodes.
    pub fn successes(&self) -> usize {
        self.results.iter().filter(|(_, o)| o.success).count()
    }
}

/// Runs `demo` on every object pose from the start `start`, in parallel over the current rayon
/// pool (one world per worker).
pub fn evaluate(
    task: &'static dyn Task,
    demo: &Demo,
    cfg: &WorldSettings,
    poses: &[ObjectPose],
    start: EpisodeStart,
    opts: &EpisodeOptions,
) -> Result<TaskReport> {
    let t0 = Instant::now();
    let model = load_model(task, cfg)?;
    let workers = rayon::current_num_threads().max(1);
    let chunk = poses.len().div_ceil(workers).max(1);
    let parts: Vec<Result<Vec<(ObjectPose, Outcome)>>> = poses
        .par_chunks(chunk)
        .map(|part| {
            let mut env = TaskEnv::with_model(task, model.clone(), cfg)?;
            part.iter().map(|p| Ok((*p, run_episode(&mut env, demo, p, &start, opts)?))).collect()
        })
        .collect();
    let mut results = Vec::with_capacity(poses.len());
    for p in parts {
        results.extend(p?);
    }
    Ok(TaskReport { task: task.name().to_string(), results, wall_s: t0.elapsed().as_secs_f64() })
}
