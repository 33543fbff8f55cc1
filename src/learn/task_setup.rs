//! [`Setup`] for an imitation task: its scene with the object at the demo's training pose and the
//! held tool in the hand, and the demo's bottleneck.

use std::path::{Path, PathBuf};

use crate::config::Config;
use crate::error::Result;
use crate::learn::collect::{Scene, Setup};
use crate::learn::setups::scene_fingerprint;
use crate::sim::pose::Pose;
use crate::sim::World;
use crate::tasks::demo::Demo;
use crate::tasks::env::TaskEnv;
use crate::tasks::Task;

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
    pub fn env(&self, cfg: &Config) -> Result<TaskEnv> {
        TaskEnv::new(self.task, cfg)
    }
}

impl Setup for TaskSetup {
    fn name(&self) -> String {
        self.task.name().to_string()
    }
    fn new_scene(&self, cfg: &Config) -> Result<Box<dyn Scene>> {
        Ok(Box::new(TaskScene { env: self.env(cfg)?, demo: self.demo.clone() }))
    }
    fn bottleneck(&self) -> Pose {
        self.demo.bottleneck_in_robot
    }
    fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }
}
