//! The harness' parameters as typed structs with defaults in code, read from YAML
//! (`--config FILE.yaml`; unknown keys are rejected) and printed by `c2f config`.
//!
//! Every field has a doc line; the defaults reproduce the paper's protocol where it states one
//! (protocol.md) and are chosen for this simulation where it is silent.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{Error, Result};
use crate::learn::collect::CollectConfig;
use crate::learn::train::TrainConfig;
use crate::sim::ik::IkOptions;

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Physics and control timing.
    pub sim: SimConfig,
    /// Speed caps of the motion primitives.
    pub motion: MotionConfig,
    /// Differential inverse kinematics.
    pub ik: IkOptions,
    /// Wrist and third-person cameras.
    pub camera: CameraConfig,
    /// The task space the objects are placed in.
    pub task_space: TaskSpace,
    /// Self-supervised data collection (datasets D and E).
    pub collect: CollectConfig,
    /// Training of f and g.
    pub train: TrainConfig,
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

impl Config {
    /// Reads a YAML file; a missing key takes its default, an unknown key is an error naming it.
    pub fn from_yaml_file(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(Error::io("reading", path))?;
        Self::from_yaml_str(&text, &path.display().to_string())
    }

    /// Parses YAML text; `source_name` names it in errors.
    pub fn from_yaml_str(text: &str, source_name: &str) -> Result<Config> {
        let cfg: Config = if text.trim().is_empty() {
            Config::default()
        } else {
            serde_yaml::from_str(text)
                .map_err(|e| Error::Config { source_name: source_name.to_string(), message: e.to_string() })?
        };
        cfg.validate().map_err(|message| Error::Config { source_name: source_name.into(), message })?;
        Ok(cfg)
    }

    /// The configuration as YAML.
    pub fn to_yaml(&self) -> String {
        serde_yaml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks values that parse but make no sense.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be > 0 (got {v})"))
            }
        };
        pos("sim.control_hz", self.sim.control_hz)?;
        pos("sim.timestep", self.sim.timestep)?;
        self.sim.substeps().map_err(|e| e.to_string())?;
        pos("motion.linear_speed", self.motion.linear_speed)?;
        pos("motion.angular_speed", self.motion.angular_speed)?;
        pos("motion.joint_speed_scale", self.motion.joint_speed_scale)?;
        if !(self.motion.blend_time >= 0.0 && self.motion.blend_time.is_finite()) {
            return Err(format!("motion.blend_time must be >= 0 (got {})", self.motion.blend_time));
        }
        pos("task_space.size", self.task_space.size)?;
        pos("task_space.start_height", self.task_space.start_height)?;
        if self.camera.wrist_size == 0 || self.camera.wrist_size > 640 {
            return Err(format!("camera.wrist_size must be in 1..=640 (got {})", self.camera.wrist_size));
        }
        if self.camera.scene_width == 0
            || self.camera.scene_width > 640
            || self.camera.scene_height == 0
            || self.camera.scene_height > 480
        {
            return Err("camera.scene_width/scene_height must be within 640×480 (the scenes' offscreen buffer)".into());
        }
        self.ik.validate()?;
        self.collect.validate()?;
        self.train.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_yaml() {
        let c = Config::default();
        let back = Config::from_yaml_str(&c.to_yaml(), "test").unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Config::from_yaml_str("sim:\n  control_hz: 30\n  bogus: 1\n", "f.yaml").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("bogus") && s.contains("line"), "{s}");
    }

    #[test]
    fn bad_value_is_rejected() {
        let e = Config::from_yaml_str("motion:\n  linear_speed: -1\n", "f.yaml").unwrap_err();
        assert!(e.to_string().contains("motion.linear_speed"), "{e}");
        let e = Config::from_yaml_str("sim:\n  control_hz: 7\n", "f.yaml").unwrap_err();
        assert!(e.to_string().contains("whole number"), "{e}");
    }
}
