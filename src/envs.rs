//! The eight tasks and the reaching objects as step-able environments, for the Python package's
//! Gymnasium environments (`python/`): a seeded reset that puts the object at exactly the pose
//! the benches draw for that seed and index, the wrist observation, one control step of a
//! tcp-frame twist (the demo's own action), and one coarse-to-fine trial from a bottleneck
//! estimate (a straight-line approach, then the demo's replay) as a single step.
//!
//! Nothing here is new physics: a reset is the benches' own reset (object pose, start pose,
//! realism), and a trial is the benches' own interaction, so a Python user measures the same
//! thing the tables do.

use std::path::PathBuf;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::Pose2;
use crate::sim::motion::Twist;
use crate::sim::pose::{reach_error, vertical, xyz_yaw, yaw_of, Pose};
use crate::sim::{Camera, World};
use crate::tasks::demo::Demo;
use crate::tasks::env::{ObjectPose, TaskEnv};
use crate::tasks::episode::{check_demo, finish_episode, sample_object_poses, EpisodeOptions, PoseChecks};
use crate::tasks::poses::{DrawnPoses, PoseRange};
use crate::tasks::reach::{self, ReachObject};
use crate::tasks::setup::{ReachSetup, Setup, TaskSetup};

/// How an environment is built (every field has the benches' default).
#[derive(Debug, Clone)]
pub struct EnvOptions {
    /// The configuration (the benches' own when default).
    pub config: Config,
    /// Which reading of the paper's test poses a reset draws from.
    pub pose_range: PoseRange,
    /// The run seed of the reaching objects' artificial bottleneck (`bench reaching --seed`).
    pub bottleneck_seed: u64,
    /// Directory of the demo files.
    pub demos: PathBuf,
    /// A user's own reaching object (MJCF), instead of a named scene.
    pub object_file: Option<PathBuf>,
    /// Where the wrapper scene of a user's object is written (default: the cache's `objects/`).
    pub wrappers: PathBuf,
    /// Size of the third-person view (width, height).
    pub scene_size: (usize, usize),
    /// Reaching: the tcp counts as at the bottleneck within this distance (mm) …
    pub success_mm: f64,
    /// … and this yaw error (deg). Table I reports errors, not success; these tolerances are the
    /// environment's, for `is_success`.
    pub success_deg: f64,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions {
            config: Config::default(),
            pose_range: PoseRange::default(),
            bottleneck_seed: 0,
            demos: crate::paths::data("assets/demos"),
            object_file: None,
            wrappers: crate::cache::default_dir().join("objects"),
            scene_size: (320, 240),
            success_mm: 10.0,
            success_deg: 5.0,
        }
    }
}

/// What the environment holds: a reaching object or a task.
enum Kind {
    Reach { world: Box<World>, setup: ReachSetup, b_obj: Pose },
    Task { env: Box<TaskEnv>, setup: TaskSetup },
}

impl Kind {
    fn world(&self) -> &World {
        match self {
            Kind::Reach { world, .. } => world,
            Kind::Task { env, .. } => &env.world,
        }
    }

    fn world_mut(&mut self) -> &mut World {
        match self {
            Kind::Reach { world, .. } => world,
            Kind::Task { env, .. } => &mut env.world,
        }
    }
}

/// One observation: the wrist image and the arm's own state.
#[derive(Debug, Clone)]
pub struct Observation {
    /// The wrist image, row-major, `size × size × channels` bytes.
    pub image: Vec<u8>,
    /// Its side, pixels.
    pub size: usize,
    /// Bytes per pixel (3: RGB, 4: RGB-D).
    pub channels: usize,
    /// The tcp pose as the robot believes it: x, y, z (m), quaternion w, x, y, z.
    pub tcp: [f64; 7],
    /// The gripper command (finger opening per side, m).
    pub gripper: f64,
}

/// What a step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// The task succeeded (reaching: the tcp is at the bottleneck within the tolerances).
    pub success: bool,
    /// The episode is over (success, or the end of a trial).
    pub terminated: bool,
    /// Why it failed, when it did (the benches' own reasons).
    pub reason: Option<String>,
    /// Measured values: the task's metrics, and for every step the tcp's error to the true
    /// bottleneck (`error_mm`, `error_h_mm`, `error_deg`).
    pub metrics: Vec<(String, f64)>,
}

/// A task or reaching object as an environment.
pub struct Env {
    name: String,
    opts: EnvOptions,
    kind: Kind,
    wrist: Camera,
    scene_cam: Option<Camera>,
    /// The last draw: (seed, poses).
    drawn: Option<(u64, DrawnPoses)>,
    seed: u64,
    index: usize,
    object: ObjectPose,
    truth: Pose,
    steps: usize,
}

/// Every environment name: the eight tasks, then the reaching objects.
pub fn names() -> Result<Vec<String>> {
    let mut v: Vec<String> = crate::tasks::names();
    v.extend(ReachObject::all()?.iter().map(|o| o.name().to_string()));
    Ok(v)
}

/// The collection setup of a task (with its demo from `demos`) or a reaching object (its
/// artificial bottleneck seeded by `seed`, as `bench reaching --seed` does): what datasets D and
/// E are collected from.
pub fn setup(name: &str, cfg: &Config, seed: u64, demos: &std::path::Path) -> Result<Box<dyn Setup>> {
    if let Ok(task) = crate::tasks::find(name) {
        let path = demos.join(format!("{}.yaml", task.name()));
        let demo = Demo::load(&path, Some(task.name()), &cfg.world())?;
        return Ok(Box::new(TaskSetup::new(task, demo, &path)));
    }
    let obj = ReachObject::named(name).map_err(|_| {
        Error::Invalid(format!(
            "no task or reaching object named '{name}' (expected one of: {})",
            names().map(|n| n.join(", ")).unwrap_or_default()
        ))
    })?;
    Ok(Box::new(ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(seed, name))?))
}

impl Env {
    /// The task or reaching object `name` (see [`names`]); `name` is ignored when
    /// `opts.object_file` is set.
    pub fn new(name: &str, opts: EnvOptions) -> Result<Env> {
        let cfg = &opts.config;
        let (kind, name) = if let Some(file) = &opts.object_file {
            let obj = ReachObject::from_object_file(file, &opts.wrappers)?;
            Self::reach(obj, &opts)?
        } else if let Ok(task) = crate::tasks::find(name) {
            let path = opts.demos.join(format!("{}.yaml", task.name()));
            let demo = Demo::load(&path, Some(task.name()), &cfg.world())?;
            let mut env = TaskEnv::new(task, &cfg.world())?;
            check_demo(&mut env, &demo)?;
            (Kind::Task { env: Box::new(env), setup: TaskSetup::new(task, demo, &path) }, task.name().to_string())
        } else {
            match ReachObject::named(name) {
                Ok(obj) => Self::reach(obj, &opts)?,
                Err(_) => {
                    return Err(Error::Invalid(format!(
                        "no task or reaching object named '{name}' (expected one of: {})",
                        names()?.join(", ")
                    )))
                }
            }
        };
        let world = kind.world();
        let wrist = Camera::wrist_for(world.model(), &world.arm, cfg.camera.wrist_size, cfg.train.net.input)?;
        let object = ObjectPose::training(&cfg.task_space);
        let truth = Pose::identity();
        let mut env =
            Env { name, opts, kind, wrist, scene_cam: None, drawn: None, seed: 0, index: 0, object, truth, steps: 0 };
        env.reset(0, 0)?;
        Ok(env)
    }

    fn reach(obj: ReachObject, opts: &EnvOptions) -> Result<(Kind, String)> {
        let cfg = &opts.config;
        let name = obj.name().to_string();
        let world = obj.load(&cfg.world())?;
        reach::check_size(&name, &reach::extent(&world)?, &cfg.task_space)?;
        let setup = ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(opts.bottleneck_seed, &name))?;
        let b_obj = reach::object_pose(&world)?.inverse() * setup.bottleneck();
        Ok((Kind::Reach { world: Box::new(world), setup, b_obj }, name))
    }

    /// The environment's name (the task's or the object's).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether this is one of the eight tasks (false: a reaching object).
    pub fn is_task(&self) -> bool {
        matches!(self.kind, Kind::Task { .. })
    }

    /// The world.
    pub fn world(&self) -> &World {
        self.kind.world()
    }

    fn world_mut(&mut self) -> &mut World {
        self.kind.world_mut()
    }

    /// The options it was built with.
    pub fn options(&self) -> &EnvOptions {
        &self.opts
    }

    /// The test poses of `seed` up to index `index`, drawn as the benches draw them (pose i is
    /// the i-th draw that passes the benches' checks, so the prefix does not depend on how many
    /// are drawn); the last draw is kept.
    fn pose(&mut self, seed: u64, index: usize) -> Result<ObjectPose> {
        let have = self.drawn.as_ref().is_some_and(|(s, d)| *s == seed && d.poses.len() > index);
        if !have {
            let n =
                (index + 1).max(self.drawn.as_ref().filter(|(s, _)| *s == seed).map_or(0, |(_, d)| 2 * d.poses.len()));
            let cfg = self.opts.config.clone();
            let range = self.opts.pose_range;
            let drawn = match &mut self.kind {
                Kind::Reach { world, setup, b_obj } => {
                    let margin = reach::footprint(world).map(|f| f.radius()).unwrap_or(0.0);
                    let name = setup.name();
                    crate::bench::reaching::test_poses(world, &cfg.task_space, &name, n, seed, range, margin, b_obj)?
                }
                Kind::Task { env, setup } => {
                    sample_object_poses(env, &setup.demo, &cfg.task_space, n, seed, range, PoseChecks::Oracle)?
                }
            };
            self.drawn = Some((seed, drawn));
        }
        Ok(self.drawn.as_ref().map(|(_, d)| d.poses[index]).expect("drawn above"))
    }

    /// Resets to test pose `index` of seed `seed` (the pose `bench … --seed SEED` runs as pose
    /// `index`), with the arm at the benches' start pose and the episode's realism errors.
    pub fn reset(&mut self, seed: u64, index: usize) -> Result<()> {
        let object = self.pose(seed, index)?;
        let cfg = self.opts.config.clone();
        let ts = &cfg.task_space;
        let name = self.name.clone();
        let truth = match &mut self.kind {
            Kind::Reach { world, setup, b_obj } => {
                let start = crate::bench::approach::test_start(ts, &setup.bottleneck());
                cfg.realism.begin_episode(world, &mut self.wrist, seed, &name, index);
                world.reset();
                reach::set_object_pose(world, object.x, object.y, object.yaw)?;
                let truth = reach::object_pose(world)? * *b_obj;
                world.teleport(&start)?;
                world.settle();
                truth
            }
            Kind::Task { env, setup } => {
                let demo = &setup.demo;
                let start = crate::bench::approach::test_start(ts, &demo.bottleneck_in_robot);
                cfg.realism.begin_episode(&mut env.world, &mut self.wrist, seed, &name, index);
                env.reset(&object, &start, demo.initial_gripper())?;
                env.world.settle();
                demo.bottleneck(&object)
            }
        };
        (self.seed, self.index, self.object, self.truth, self.steps) = (seed, index, object, truth, 0);
        Ok(())
    }

    /// The seed and pose index of the current episode.
    pub fn episode(&self) -> (u64, usize) {
        (self.seed, self.index)
    }

    /// The object's pose (x, y m, yaw rad).
    pub fn object_pose(&self) -> ObjectPose {
        self.object
    }

    /// The true bottleneck of this episode (robot frame): x, y, z (m), yaw (rad).
    pub fn bottleneck(&self) -> [f64; 4] {
        xyz_yaw(&self.truth)
    }

    /// The training bottleneck (the demo's first pose, or the object's artificial one).
    pub fn training_bottleneck(&self) -> [f64; 4] {
        xyz_yaw(&match &self.kind {
            Kind::Reach { setup, .. } => setup.bottleneck(),
            Kind::Task { setup, .. } => setup.demo.bottleneck_in_robot,
        })
    }

    /// Control steps since the reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The demo's control steps (tasks), for a time limit.
    pub fn demo_steps(&self) -> usize {
        match &self.kind {
            Kind::Reach { .. } => 0,
            Kind::Task { setup, .. } => setup.demo.twists.len(),
        }
    }

    /// The wrist image and the arm's state now.
    pub fn observe(&mut self) -> Result<Observation> {
        let mut image = vec![0u8; self.wrist.image_len()];
        let (size, _) = self.wrist.size();
        let channels = self.wrist.channels().count();
        let world = self.kind.world_mut();
        self.wrist.render_into(&mut world.data, &mut image)?;
        let p = world.tcp_pose();
        let (t, q) = (p.translation.vector, p.rotation.into_inner());
        Ok(Observation { image, size, channels, tcp: [t.x, t.y, t.z, q.w, q.i, q.j, q.k], gripper: world.gripper() })
    }

    /// The third-person view (RGB, `scene_size`).
    pub fn render_scene(&mut self) -> Result<(Vec<u8>, usize, usize)> {
        if self.scene_cam.is_none() {
            let (w, h) = self.opts.scene_size;
            let world = self.world();
            self.scene_cam = Some(Camera::scene(world.model(), &world.arm, w, h)?);
        }
        let world = self.kind.world_mut();
        let cam = self.scene_cam.as_mut().expect("made above");
        let img = cam.render(&mut world.data)?;
        let (w, h) = cam.size();
        Ok((img.rgb, w, h))
    }

    /// The tcp's error to the true bottleneck: (3-D mm, horizontal mm, yaw deg).
    fn error(&self) -> (f64, f64, f64) {
        reach_error(&xyz_yaw(&self.world().true_tcp_pose()), &xyz_yaw(&self.truth))
    }

    fn error_metrics(&self) -> Vec<(String, f64)> {
        let (mm, h_mm, deg) = self.error();
        vec![("error_mm".into(), mm), ("error_h_mm".into(), h_mm), ("error_deg".into(), deg)]
    }

    fn at_bottleneck(&self) -> bool {
        let (mm, _, deg) = self.error();
        mm <= self.opts.success_mm && deg <= self.opts.success_deg
    }

    /// One control step of a tcp-frame twist with its gripper command (the demo's action).
    /// A task succeeds as soon as its condition holds; a reaching object when the tcp is at the
    /// bottleneck within the tolerances.
    pub fn step_twist(&mut self, twist: &Twist) -> Result<StepOutcome> {
        if !twist.v.iter().chain(&twist.w).chain([&twist.gripper]).all(|x| x.is_finite()) {
            return Err(Error::Invalid(format!("the twist action must be finite, got {twist:?}")));
        }
        self.steps += 1;
        let (success, reason, mut metrics) = match &mut self.kind {
            Kind::Reach { world, .. } => {
                world.step_twist(twist);
                (false, None, Vec::new())
            }
            Kind::Task { env, .. } => {
                env.step_twist(twist);
                let v = env.judge();
                (v.ok, v.reason, v.metrics)
            }
        };
        let success = if self.is_task() { success } else { self.at_bottleneck() };
        metrics.extend(self.error_metrics());
        Ok(StepOutcome { success, terminated: success, reason: if success { None } else { reason }, metrics })
    }

    /// One trial of the paper's protocol from a bottleneck estimate (x, y m, yaw rad, robot
    /// frame): a straight-line move from the current pose to the estimate at the true
    /// bottleneck height h, then (tasks) the demo's replay and the task's judgement, or
    /// (reaching) the error at the end. Ends the episode.
    pub fn attempt(&mut self, estimate: Pose2) -> Result<StepOutcome> {
        if !(estimate.x.is_finite() && estimate.y.is_finite() && estimate.yaw.is_finite()) {
            return Err(Error::Invalid(format!("the bottleneck estimate must be finite, got {estimate:?}")));
        }
        let ts = &self.opts.config.task_space;
        let b = crate::bench::approach::ApproachOptions::bounds_around(ts, crate::tasks::poses::APPROACH_MARGIN);
        let h = self.truth.translation.z;
        let target = vertical(estimate.x.clamp(b[0], b[1]), estimate.y.clamp(b[2], b[3]), h, estimate.yaw);
        let steps = self.world_mut().move_line(&target);
        self.steps += steps;
        // The errors at h, before a task's replay moves the arm on.
        let at_h = self.error_metrics();
        if let Kind::Task { env, setup } = &mut self.kind {
            let o = finish_episode(env, &setup.demo, &EpisodeOptions::default());
            self.steps += o.steps;
            let mut metrics = o.metrics;
            metrics.extend(at_h);
            return Ok(StepOutcome { success: o.success, terminated: true, reason: o.reason, metrics });
        }
        let success = self.at_bottleneck();
        let reason = (!success).then(|| {
            let (mm, _, deg) = self.error();
            format!(
                "ended {mm:.1} mm and {deg:.1}° from the bottleneck (tolerances {} mm, {}°)",
                self.opts.success_mm, self.opts.success_deg
            )
        });
        let out = StepOutcome { success, terminated: true, reason, metrics: at_h };
        Ok(out)
    }

    /// The tcp's yaw now (belief), rad.
    pub fn tcp_yaw(&self) -> f64 {
        yaw_of(&self.world().tcp_pose().rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reset_puts_the_object_where_the_bench_draws_it() {
        let mut env = Env::new("mug", EnvOptions::default()).unwrap();
        let cfg = Config::default();
        let obj = ReachObject::named("mug").unwrap();
        let mut w = obj.load(&cfg.world()).unwrap();
        let setup = ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(0, "mug")).unwrap();
        let b_obj = reach::object_pose(&w).unwrap().inverse() * setup.bottleneck();
        let margin = reach::footprint(&w).map(|f| f.radius()).unwrap_or(0.0);
        let drawn =
            crate::bench::reaching::test_poses(&mut w, &cfg.task_space, "mug", 5, 3, PoseRange::Inside, margin, &b_obj)
                .unwrap();
        for i in [4, 0, 2] {
            env.reset(3, i).unwrap();
            assert_eq!(env.object_pose(), drawn.poses[i], "pose {i}");
        }
        let obs = env.observe().unwrap();
        assert_eq!(obs.image.len(), 64 * 64 * 3);
        assert!((obs.tcp[2] - cfg.task_space.start_height).abs() < 0.01);
    }

    #[test]
    fn a_trial_at_the_true_bottleneck_succeeds_and_one_far_off_fails() {
        let mut env = Env::new("mug", EnvOptions::default()).unwrap();
        env.reset(0, 1).unwrap();
        let b = env.bottleneck();
        let ok = env.attempt(Pose2::new(b[0], b[1], b[3])).unwrap();
        assert!(ok.success && ok.terminated, "{ok:?}");
        env.reset(0, 1).unwrap();
        let off = env.attempt(Pose2::new(b[0] + 0.05, b[1], b[3])).unwrap();
        assert!(!off.success && off.reason.as_deref().unwrap_or("").contains("mm"), "{off:?}");
        assert!(env.attempt(Pose2::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    #[test]
    fn unknown_names_list_the_known_ones() {
        let e = Env::new("mugg", EnvOptions::default()).err().unwrap().to_string();
        assert!(e.contains("knife") && e.contains("mug"), "{e}");
    }
}
