//! The simulation layer's configuration sections (physics timing, motion caps, cameras, the task
//! space) and [`WorldSettings`], the part of them a [`World`](crate::sim::World) keeps. The top
//! level [`Config`](crate::config::Config) composes these with the learning sections.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::ik::IkOptions;
use crate::validate::{float, int, non_negative, positive};

/// What a world, and everything that runs in one, needs to know: physics timing, motion caps,
/// IK, and the task space the objects are placed in.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WorldSettings {
    /// Physics and control timing.
    pub sim: SimConfig,
    /// Speed caps of the motion primitives.
    pub motion: MotionConfig,
    /// Differential inverse kinematics.
    pub ik: IkOptions,
    /// The task space.
    pub task_space: TaskSpace,
    /// What a real robot adds (all off by default).
    pub realism: crate::sim::realism::RealismConfig,
}

/// Physics and control timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Control rate in Hz (the paper's robot runs at 30 Hz).
    pub control_hz: f64,
    /// Physics time step in seconds; 1/(control_hz · timestep) must be a whole number of steps.
    pub timestep: f64,
    /// Control steps to wait, at most, for the arm to settle after a move.
    pub settle_steps: usize,
    /// The arm counts as settled when every joint moves slower than this (rad/s).
    pub settle_qvel: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { control_hz: 30.0, timestep: 1.0 / 480.0, settle_steps: 60, settle_qvel: 1e-3 }
    }
}

impl SimConfig {
    /// Physics steps per control step.
    pub fn substeps(&self) -> Result<usize> {
        let n = 1.0 / (self.control_hz * self.timestep);
        let r = n.round();
        if !(self.control_hz > 0.0 && self.timestep > 0.0) || r < 1.0 || (n - r).abs() > 1e-6 * n {
            return Err(Error::Config {
                source_name: "sim".into(),
                message: format!(
                    "sim.control_hz = {} and sim.timestep = {} give {n:.4} physics steps per control \
                     step; choose values whose ratio is a whole number (e.g. 30 Hz and 1/480 s)",
                    self.control_hz, self.timestep
                ),
            });
        }
        Ok(r as usize)
    }
    /// The control period in seconds.
    pub fn dt(&self) -> f64 {
        1.0 / self.control_hz
    }
}

/// Speed caps of the motion primitives (the author's code: 0.1 m/s and 1 rad/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Linear speed of straight-line moves, m/s.
    pub linear_speed: f64,
    /// Angular speed of straight-line moves, rad/s.
    pub angular_speed: f64,
    /// Joint speed limits are scaled by this factor (1 = Sawyer's datasheet limits).
    pub joint_speed_scale: f64,
    /// Straight-line moves ramp their speed up from rest and down to rest over this time, s
    /// (0 = speed jumps; constant speed in between either way).
    pub blend_time: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig { linear_speed: 0.1, angular_speed: 1.0, joint_speed_scale: 1.0, blend_time: 0.2 }
    }
}

/// Camera settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Wrist image width and height in pixels (the paper: 64).
    pub wrist_size: usize,
    /// Third-person image width.
    pub scene_width: usize,
    /// Third-person image height.
    pub scene_height: usize,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig { wrist_size: 64, scene_width: 640, scene_height: 480 }
    }
}

/// The 40×40 cm task space in the robot base frame (the paper's protocol).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSpace {
    /// Centre x in the robot base frame, metres.
    pub center_x: f64,
    /// Centre y in the robot base frame, metres.
    pub center_y: f64,
    /// Side length, metres.
    pub size: f64,
    /// Height above the table where approaches and data collection start, metres.
    pub start_height: f64,
}

impl Default for TaskSpace {
    fn default() -> Self {
        TaskSpace { center_x: 0.6, center_y: 0.0, size: 0.4, start_height: 0.5 }
    }
}

impl SimConfig {
    /// Checks every value (the ratio of the two rates must be whole: [`SimConfig::substeps`]).
    pub fn validate(&self) -> std::result::Result<(), String> {
        positive("sim.control_hz", self.control_hz, 1000.0)?;
        positive("sim.timestep", self.timestep, 0.1)?;
        // The message itself, not the error's "configuration error in sim: …" (the caller names
        // the file).
        self.substeps().map_err(|e| match e {
            Error::Config { message, .. } => message,
            other => other.to_string(),
        })?;
        int("sim.settle_steps", self.settle_steps, 0, 100_000)?;
        positive("sim.settle_qvel", self.settle_qvel, 10.0)
    }
}

impl MotionConfig {
    /// Checks every value.
    pub fn validate(&self) -> std::result::Result<(), String> {
        // Lower bounds a tenth of the defaults' and below: slower, one 50 cm approach would take
        // longer than the episode's 60 s limit (or hours of collection), which reads as a hang.
        let slow = |r: Result<(), String>, what: &str| {
            r.map_err(|e| format!("{e}; slower than that, {what} would not finish in an episode's 60 s"))
        };
        slow(float("motion.linear_speed", self.linear_speed, 0.01, 2.0, false, false), "a 50 cm move")?;
        slow(float("motion.angular_speed", self.angular_speed, 0.05, 10.0, false, false), "a 90° turn")?;
        slow(float("motion.joint_speed_scale", self.joint_speed_scale, 0.05, 1.0, false, false), "the arm's moves")?;
        non_negative("motion.blend_time", self.blend_time, 10.0)
    }
}

impl CameraConfig {
    /// Checks every value; `net_input` is the side of the images the networks take.
    pub fn validate(&self, net_input: usize) -> std::result::Result<(), String> {
        if self.wrist_size != net_input {
            return Err(format!(
                "camera.wrist_size is {} but the networks f and g take {net_input}×{net_input} images; set \
                 camera.wrist_size: {net_input}",
                self.wrist_size
            ));
        }
        int("camera.scene_width", self.scene_width, 16, 640)?;
        int("camera.scene_height", self.scene_height, 16, 480)
    }
}

impl TaskSpace {
    /// Checks every value (the task space must lie in front of the arm, on the table).
    pub fn validate(&self) -> std::result::Result<(), String> {
        float("task_space.center_x", self.center_x, 0.3, 0.9, false, false)?;
        float("task_space.center_y", self.center_y, -0.5, 0.5, false, false)?;
        positive("task_space.size", self.size, 0.6)?;
        float("task_space.start_height", self.start_height, 0.05, 0.8, false, false)
    }
}
