//! What data collection and the benches need to know about a scene: [`Scene`] (a live world
//! plus its reset) and [`Setup`] (how to build it with the object at its training pose, where
//! the bottleneck is, and a fingerprint of the files that shape its images), with the two
//! setups the harness has: a reaching object ([`ReachSetup`]) and an imitation task
//! ([`TaskSetup`]).

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::hash::sha256_hex;
use crate::sim::pose::Pose;
use crate::sim::settings::WorldSettings;
use crate::sim::World;
use crate::tasks::demo::Demo;
use crate::tasks::env::TaskEnv;
use crate::tasks::reach::{self, ReachObject};
use crate::tasks::Task;

/// A live scene: a world plus whatever the scene must do on a reset (place the object, put a
/// held tool in the hand).
pub trait Scene: Send {
    /// The world.
    fn world(&mut self) -> &mut World;
    /// Resets to the training state (object at its training pose) with the tcp teleported to
    /// `tcp` (and any held tool in the hand).
    fn reset_at(&mut self, tcp: &Pose) -> Result<()>;
}

/// A plain world (a reaching object): reset, then teleport.
impl Scene for World {
    fn world(&mut self) -> &mut World {
        self
    }
    fn reset_at(&mut self, tcp: &Pose) -> Result<()> {
        self.reset();
        self.teleport(tcp)?;
        Ok(())
    }
}

/// A scene with the object at its training pose and the bottleneck known.
pub trait Setup: Sync {
    /// Name used for cache directories and messages.
    fn name(&self) -> String;
    /// A fresh scene with the object at its training pose.
    fn new_scene(&self, cfg: &WorldSettings) -> Result<Box<dyn Scene>>;
    /// The bottleneck T_RB at the training pose (vertical).
    fn bottleneck(&self) -> Pose;
    /// The object's training pose on the table (x, y m, yaw rad).
    fn object_pose(&self) -> [f64; 3];
    /// A fingerprint of every file that changes the scene's images or physics (the scene, its
    /// shared parts, textures and meshes, the demo or the user's object file), for cache keys.
    fn fingerprint(&self) -> String;
    /// The source files (under `src/`) whose code shapes this scene beyond the shared task
    /// machinery: the task's own file, or the reaching-object module.
    fn code(&self) -> Vec<String>;
}

/// Hash of the files that shape a scene's images: the scene, `scenes/common/*`, the textures
/// and meshes under `assets/`, and `extra` (e.g. a demo or a user's object file).
pub fn scene_fingerprint(scene: &Path, extra: Option<&Path>) -> String {
    let mut files = vec![scene.to_path_buf()];
    if let Some(e) = extra {
        files.push(e.to_path_buf());
    }
    for dir in [
        crate::sim::scene::scenes_dir().join("common"),
        crate::paths::data("assets/textures"),
        crate::paths::data("assets/meshes"),
    ] {
        if let Ok(rd) = std::fs::read_dir(&dir) {
            let mut v: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
            v.sort();
            files.extend(v);
        }
    }
    let mut all = Vec::new();
    for f in files {
        all.extend_from_slice(f.file_name().and_then(|s| s.to_str()).unwrap_or("").as_bytes());
        all.extend_from_slice(&std::fs::read(&f).unwrap_or_default());
    }
    sha256_hex(&all)[..16].to_string()
}

/// A reaching object at its training pose with its seeded artificial bottleneck.
pub struct ReachSetup {
    obj: ReachObject,
    bottleneck: Pose,
    object_pose: [f64; 3],
    fingerprint: String,
}

impl ReachSetup {
    /// Loads the object once to place its artificial bottleneck (seeded by `bottleneck_seed`).
    pub fn new(obj: ReachObject, cfg: &WorldSettings, bottleneck_seed: u64) -> Result<ReachSetup> {
        let world = obj.load(cfg)?;
        let bottleneck = reach::bottleneck_in_world(&world, bottleneck_seed)?;
        let fingerprint = scene_fingerprint(obj.scene(), obj.source());
        let o = reach::object_pose(&world)?;
        let t = o.translation.vector;
        let object_pose = [t.x, t.y, crate::sim::pose::yaw_of(&o.rotation)];
        Ok(ReachSetup { obj, bottleneck, object_pose, fingerprint })
    }

    /// The object.
    pub fn object(&self) -> &ReachObject {
        &self.obj
    }

    /// A fresh world of the object at its training pose.
    pub fn new_world(&self, cfg: &WorldSettings) -> Result<World> {
        self.obj.load(cfg)
    }
}

impl Setup for ReachSetup {
    fn name(&self) -> String {
        self.obj.name().to_string()
    }
    fn new_scene(&self, cfg: &WorldSettings) -> Result<Box<dyn Scene>> {
        Ok(Box::new(self.obj.load(cfg)?))
    }
    fn bottleneck(&self) -> Pose {
        self.bottleneck
    }
    fn object_pose(&self) -> [f64; 3] {
        self.object_pose
    }
    fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }
    fn code(&self) -> Vec<String> {
        vec!["src/tasks/reach.rs".into()]
    }
}

/// A task scene for data collection.
pub struct TaskScene {
    /// The task's world.
    pub env: TaskEnv,
    demo: Demo,
}

impl Scene for TaskScene {
    fn world(&mut self) -> &mut World {
        &mut self.env.world
    }
    fn reset_at(&mut self, tcp: &Pose) -> Result<()> {
        self.env.reset(&self.demo.object_training_pose, tcp, self.demo.initial_gripper())
    }
}

/// An imitation task with its demonstration.
pub struct TaskSetup {
    /// The task.
    pub task: &'static dyn Task,
    /// Its demonstration.
    pub demo: Demo,
    fingerprint: String,
}

impl TaskSetup {
    /// The task with the demo read from `demo_path`.
    pub fn new(task: &'static dyn Task, demo: Demo, demo_path: &Path) -> TaskSetup {
        let scene: PathBuf = crate::sim::scene::scenes_dir().join(format!("{}.xml", task.name()));
        let fingerprint = scene_fingerprint(&scene, Some(demo_path));
        TaskSetup { task, demo, fingerprint }
    }

    /// A fresh task environment.
    pub fn env(&self, cfg: &WorldSettings) -> Result<TaskEnv> {
        TaskEnv::new(self.task, cfg)
    }
}

impl Setup for TaskSetup {
    fn name(&self) -> String {
        self.task.name().to_string()
    }
    fn new_scene(&self, cfg: &WorldSettings) -> Result<Box<dyn Scene>> {
        Ok(Box::new(TaskScene { env: self.env(cfg)?, demo: self.demo.clone() }))
    }
    fn bottleneck(&self) -> Pose {
        self.demo.bottleneck_in_robot
    }
    fn object_pose(&self) -> [f64; 3] {
        let o = &self.demo.object_training_pose;
        [o.x, o.y, o.yaw]
    }
    fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }
    fn code(&self) -> Vec<String> {
        vec![format!("src/tasks/{}.rs", self.task.name())]
    }
}
