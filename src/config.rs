//! The harness' parameters, composed at the top from the sections each layer owns (the
//! simulation's in [`crate::sim::settings`], collection's in [`crate::learn::collect`],
//! training's in [`crate::learn::train`]), read from YAML (`--config FILE.yaml`; unknown keys are
//! rejected) and printed by `c2f config`. Lower layers never see [`Config`]: they take their
//! sections ([`Config::world`], [`Config::collect_settings`]).
//!
//! Every field has a doc line; the defaults reproduce the paper's protocol where it states one
//! (protocol.md) and are chosen for this simulation where it is silent.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{Error, Result};
use crate::learn::collect::{CollectConfig, CollectSettings};
use crate::learn::train::TrainConfig;
use crate::sim::ik::IkOptions;
use crate::sim::settings::{CameraConfig, MotionConfig, SimConfig, TaskSpace, WorldSettings};

// The defaults of collection and training live here, outside the code that every cache unit
// fingerprints: a unit's key already hashes the values of its configuration section, so a new
// default invalidates exactly the units whose settings it changes (a dataset's own `collect`
// fields, a network's `train` section), and leaves the rest reusable.

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig {
            trajectories_d: 50,
            trajectories_e: 50,
            d_start: crate::learn::collect::DStart::Square,
            d_start_yaw_deg: 45.0,
            d_target_pos: 0.05,
            d_target_yaw_deg: 5.0,
            // Chosen by g's error at h against f's on the same held-out views (the at-h check),
            // never by success (issue 11, docs/robot-and-learning.md, "Learning f and g"): against the earlier ±6 cm /
            // ±30° starts, ±2 cm / ±20° targets and one move, this E lowered g's mean error at h
            // on all eight tasks (2.1–4.1 mm against 2.4–4.3 mm), and against the same region
            // with one move on seven of eight.
            e_start_pos: 0.03,
            e_start_yaw_deg: 15.0,
            e_target_pos: 0.015,
            e_target_yaw_deg: 10.0,
            e_moves: 3,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            net: Default::default(),
            adam: Default::default(),
            batch_size: 32,
            // Chosen on the reaching objects only (issue 11, docs/robot-and-learning.md, "Learning f and g"):
            // against 30 epochs / patience 6 / LR patience 2 on the raw validation loss, this
            // lowered every Table I method's mean position error (Visual Servoing −2.6 mm, p = 0.01;
            // Best Image (Dropout) −2.9 mm, p = 0.003) at about twice the training time.
            max_epochs: 60,
            patience: 10,
            lr_patience: 4,
            smoothing: 0.3,
            val_fraction: 0.2,
            jitter: 0.1,
            predicted: Default::default(),
        }
    }
}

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
    /// What a real robot adds to the simulator: image noise, camera and actuation error (all
    /// off by default).
    pub realism: crate::sim::realism::RealismConfig,
}

impl Config {
    /// The settings a world keeps (simulation, motion, IK, task space).
    pub fn world(&self) -> WorldSettings {
        WorldSettings {
            sim: self.sim.clone(),
            motion: self.motion.clone(),
            ik: self.ik.clone(),
            task_space: self.task_space.clone(),
            realism: self.realism.clone(),
        }
    }

    /// The settings data collection needs.
    pub fn collect_settings(&self) -> CollectSettings {
        CollectSettings {
            world: self.world(),
            collect: self.collect.clone(),
            wrist_size: self.camera.wrist_size,
            channels: self.train.net.input,
        }
    }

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
            serde_yaml::from_str(text).map_err(|e| {
                let mut message = e.to_string();
                // `{a: 1 b: 2}` reads as the key `a` with the string "1 b: 2"…
                if message.contains("invalid type: string") && message.contains(' ') {
                    message.push_str(
                        "; if that line is a flow map (`{key: value, ...}`), a comma is probably missing between its \
                         entries",
                    );
                }
                Error::Config { source_name: source_name.to_string(), message }
            })?
        };
        cfg.validate().map_err(|message| Error::Config { source_name: source_name.into(), message })?;
        Ok(cfg)
    }

    /// The configuration as YAML.
    pub fn to_yaml(&self) -> String {
        serde_yaml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every value (finite and in range) and that the sections agree with each other
    /// (the wrist image is the networks' input).
    pub fn validate(&self) -> std::result::Result<(), String> {
        self.sim.validate()?;
        self.motion.validate()?;
        self.ik.validate()?;
        self.camera.validate(crate::learn::net::IMAGE_SIZE)?;
        self.task_space.validate()?;
        self.collect.validate()?;
        self.realism.validate()?;
        self.train.validate()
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
