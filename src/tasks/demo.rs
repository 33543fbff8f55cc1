//! The single demonstration as a file: what the paper records from a person (the initial tcp
//! pose, turned into the bottleneck and R, and the tcp-frame velocities U at the control rate
//! with gripper commands), in YAML that a user can replace with their own recording. After
//! recording, the harness uses only this file, never the scripted demonstrator.
//!
//! Format `c2f-demo-v1` (every key required; unknown keys are errors; `#` comments allowed):
//! ```yaml
//! format: c2f-demo-v1
//! task: plug                      # registered task name
//! control_hz: 30                  # rate of the twists; must equal sim.control_hz
//! object_training_pose: {x: 0.6, y: 0.0, yaw: 0.0}   # task frame during the demo (m, rad)
//! bottleneck_in_object:           # T_OB: the bottleneck in the task frame (vertical: tcp z down)
//!   position: [x, y, z]           # m
//!   quaternion: [w, x, y, z]
//! bottleneck_in_robot:            # T_RB = T_RO(training) · T_OB, for the training pose
//!   position: [x, y, z]
//!   quaternion: [w, x, y, z]
//! rotation_r: [w, x, y, z]        # R: the demo's true first pose is T_RB · R (bottleneck frame)
//! twists:                         # U: one row per control step, from the first pose on
//!   - [vx, vy, vz, wx, wy, wz, gripper]   # m/s and rad/s in the tcp frame; gripper: finger
//!                                          # opening per side, m (0 closed … 0.045 open)
//! ```
//! A twist row is held for one control period: pose ← pose · (v·dt, exp(w·dt)) (see
//! [`Twist::apply`]). Opening the gripper past the task's grip releases a held tool.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::sim::pose::Pose;
use crate::sim::robot::GRIPPER_OPEN;
use crate::sim::settings::WorldSettings;
use crate::sim::Twist;
use crate::tasks::env::ObjectPose;

/// The format tag of demo files this version reads and writes.
pub const FORMAT: &str = "c2f-demo-v1";

/// One demonstration: the bottleneck (in the task frame and for the training pose), R, and U.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// Task name.
    pub task: String,
    /// Rate of the twists, Hz.
    pub control_hz: f64,
    /// The task frame during the demonstration.
    pub object_training_pose: ObjectPose,
    /// T_OB: the bottleneck in the task frame (vertical orientation).
    pub bottleneck_in_object: Pose,
    /// T_RB for the training pose.
    pub bottleneck_in_robot: Pose,
    /// R: rotation from the bottleneck to the demo's true first pose, in the bottleneck frame.
    pub rotation_r: UnitQuaternion<f64>,
    /// U: tcp-frame velocities and gripper commands, one per control step.
    pub twists: Vec<Twist>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    position: [f64; 3],
    quaternion: [f64; 4],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DemoFile {
    format: String,
    task: String,
    control_hz: f64,
    object_training_pose: ObjectPose,
    bottleneck_in_object: PoseFile,
    bottleneck_in_robot: PoseFile,
    rotation_r: [f64; 4],
    twists: Vec<[f64; 7]>,
}

const COLUMNS: [&str; 7] = ["vx", "vy", "vz", "wx", "wy", "wz", "gripper"];

fn finite(field: &str, v: &[f64]) -> std::result::Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) if v.len() > 1 => Err(format!("field `{field}[{i}]` is not a finite number ({})", v[i])),
        Some(_) => Err(format!("field `{field}` is not a finite number ({})", v[0])),
        None => Ok(()),
    }
}

fn unit_quat(field: &str, q: [f64; 4]) -> std::result::Result<UnitQuaternion<f64>, String> {
    finite(field, &q)?;
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 1e-3 {
        return Err(format!("field `{field}` is not a unit quaternion [w, x, y, z] (norm {n:.6})"));
    }
    Ok(UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])))
}

fn pose(field: &str, p: &PoseFile) -> std::result::Result<Pose, String> {
    finite(&format!("{field}.position"), &p.position)?;
    let r = unit_quat(&format!("{field}.quaternion"), p.quaternion)?;
    Ok(Isometry3::from_parts(Translation3::from(Vector3::from(p.position)), r))
}

/// The fastest tcp speed a demo row may ask for, m/s (Sawyer's joint speed limits allow about
/// this much at full reach; the hammer's strike, the fastest demo, is 0.6 m/s).
pub const MAX_TCP_SPEED: f64 = 1.5;
/// The fastest tcp rotation a demo row may ask for, rad/s.
pub const MAX_TCP_RATE: f64 = 6.0;

impl Demo {
    /// Reads and validates a demo file; `task` (if given) must match the file's task.
    pub fn load(path: &Path, task: Option<&str>, cfg: &WorldSettings) -> Result<Demo> {
        let text = std::fs::read_to_string(path).map_err(Error::io("reading demo file", path))?;
        Self::from_yaml_str(&text, &path.display().to_string(), task, cfg)
    }

    /// Parses and validates demo YAML; `source_name` names it in errors.
    pub fn from_yaml_str(text: &str, source_name: &str, task: Option<&str>, cfg: &WorldSettings) -> Result<Demo> {
        let err = |message: String| Error::Demo { source_name: source_name.to_string(), message };
        let f: DemoFile = serde_yaml::from_str(text).map_err(|e| err(e.to_string()))?;
        Self::validate(f, task, cfg).map_err(err)
    }

    fn validate(f: DemoFile, task: Option<&str>, cfg: &WorldSettings) -> std::result::Result<Demo, String> {
        if f.format != FORMAT {
            return Err(format!("field `format` is '{}', expected '{FORMAT}'", f.format));
        }
        if let Some(t) = task {
            if f.task != t {
                return Err(format!("field `task` is '{}', but this is the demo slot of task '{t}'", f.task));
            }
        }
        finite("control_hz", &[f.control_hz])?;
        if (f.control_hz - cfg.sim.control_hz).abs() > 1e-9 {
            return Err(format!(
                "field `control_hz` is {} Hz but the controller runs at {} Hz (sim.control_hz); \
                 record (or resample) the demo at {} Hz",
                f.control_hz, cfg.sim.control_hz, cfg.sim.control_hz
            ));
        }
        let o = f.object_training_pose;
        finite("object_training_pose.x", &[o.x])?;
        finite("object_training_pose.y", &[o.y])?;
        finite("object_training_pose.yaw", &[o.yaw])?;
        let b_obj = pose("bottleneck_in_object", &f.bottleneck_in_object)?;
        let b_rob = pose("bottleneck_in_robot", &f.bottleneck_in_robot)?;
        let r = unit_quat("rotation_r", f.rotation_r)?;
        let z = b_obj.rotation * Vector3::z();
        if z.dot(&-Vector3::z()) < (1e-3f64).cos() {
            return Err(format!(
                "field `bottleneck_in_object.quaternion` is not vertical (tcp z axis {:.4?}, must point down); \
                 put any tilt of the first pose into `rotation_r`",
                z.as_slice()
            ));
        }
        let expect = o.pose() * b_obj;
        let dp = (expect.translation.vector - b_rob.translation.vector).norm();
        let dr = expect.rotation.angle_to(&b_rob.rotation);
        if dp > 1e-4 || dr > 1e-4 {
            return Err(format!(
                "field `bottleneck_in_robot` disagrees with object_training_pose · bottleneck_in_object \
                 by {:.3} mm / {:.4}°",
                dp * 1e3,
                dr.to_degrees()
            ));
        }
        if f.twists.is_empty() {
            return Err("field `twists` is empty: a demo needs at least one control step".into());
        }
        let mut twists = Vec::with_capacity(f.twists.len());
        for (k, row) in f.twists.iter().enumerate() {
            if let Some(i) = row.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "field `twists[{k}]` column {} ({}) is not a finite number ({})",
                    i, COLUMNS[i], row[i]
                ));
            }
            if !(0.0..=GRIPPER_OPEN + 1e-9).contains(&row[6]) {
                return Err(format!(
                    "field `twists[{k}]` gripper {} m is outside 0 … {GRIPPER_OPEN} m (finger opening per side)",
                    row[6]
                ));
            }
            let (v, w) = (
                row[..3].iter().map(|x| x * x).sum::<f64>().sqrt(),
                row[3..6].iter().map(|x| x * x).sum::<f64>().sqrt(),
            );
            if v > MAX_TCP_SPEED || w > MAX_TCP_RATE {
                return Err(format!(
                    "field `twists[{k}]` asks for {v:.2} m/s and {w:.2} rad/s at the tcp, beyond what the arm can do \
                     ({MAX_TCP_SPEED} m/s, {MAX_TCP_RATE} rad/s); record it more slowly"
                ));
            }
            twists.push(Twist { v: [row[0], row[1], row[2]], w: [row[3], row[4], row[5]], gripper: row[6] });
        }
        Ok(Demo {
            task: f.task,
            control_hz: f.control_hz,
            object_training_pose: o,
            bottleneck_in_object: b_obj,
            bottleneck_in_robot: b_rob,
            rotation_r: r,
            twists,
        })
    }

    /// The demo as YAML, after `header` (each of its lines becomes a `#` comment).
    pub fn to_yaml(&self, header: &str) -> String {
        let mut s = String::new();
        for line in header.lines() {
            s.push_str(&format!("# {line}\n").replace("# \n", "#\n"));
        }
        s.push_str(&format!("# Format: see src/tasks/demo.rs. Twist columns: {}.\n", COLUMNS.join(", ")));
        s.push_str(&format!("format: {FORMAT}\n"));
        s.push_str(&format!("task: {}\n", self.task));
        s.push_str(&format!("control_hz: {}\n", num(self.control_hz)));
        let o = &self.object_training_pose;
        s.push_str(&format!("object_training_pose: {{x: {}, y: {}, yaw: {}}}\n", num(o.x), num(o.y), num(o.yaw)));
        for (key, p) in
            [("bottleneck_in_object", &self.bottleneck_in_object), ("bottleneck_in_robot", &self.bottleneck_in_robot)]
        {
            let t = p.translation.vector;
            let q = p.rotation;
            s.push_str(&format!("{key}:\n  position: [{}, {}, {}]\n", exact(t.x), exact(t.y), exact(t.z)));
            s.push_str(&format!("  quaternion: [{}, {}, {}, {}]\n", exact(q.w), exact(q.i), exact(q.j), exact(q.k)));
        }
        let r = self.rotation_r;
        s.push_str(&format!("rotation_r: [{}, {}, {}, {}]\n", exact(r.w), exact(r.i), exact(r.j), exact(r.k)));
        s.push_str("twists:\n");
        for t in &self.twists {
            let row: Vec<String> =
                t.v.iter().chain(t.w.iter()).chain(std::iter::once(&t.gripper)).map(|&x| num(x)).collect();
            s.push_str(&format!("  - [{}]\n", row.join(", ")));
        }
        s
    }

    /// Writes the demo file (atomically: a temporary file, then rename).
    pub fn save(&self, path: &Path, header: &str) -> Result<()> {
        crate::files::write_atomic(path, self.to_yaml(header).as_bytes())
    }

    /// The gripper command at the start (the first twist's).
    pub fn initial_gripper(&self) -> f64 {
        self.twists.first().map_or(GRIPPER_OPEN, |t| t.gripper)
    }

    /// Duration of the replay, s.
    pub fn duration(&self) -> f64 {
        self.twists.len() as f64 / self.control_hz
    }

    /// The no-op demo: as long as this one, but standing still with the first gripper command
    /// (the arm just stays at the bottleneck). For null checks.
    pub fn noop(&self) -> Demo {
        let g = self.initial_gripper();
        Demo { twists: vec![Twist { v: [0.0; 3], w: [0.0; 3], gripper: g }; self.twists.len()], ..self.clone() }
    }

    /// The bottleneck for an object at `object`: T_RO · T_OB.
    pub fn bottleneck(&self, object: &ObjectPose) -> Pose {
        object.pose() * self.bottleneck_in_object
    }
}

/// A number rounded to 1e-9 (the twists: m/s, rad/s, m), written shortest.
fn num(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    let r = if r == 0.0 { 0.0 } else { r };
    format!("{r:?}")
}

/// A number written to round-trip exactly.
fn exact(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x };
    format!("{x:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Demo {
        let o = ObjectPose { x: 0.6, y: 0.0, yaw: 0.0 };
        let b = crate::sim::pose::vertical(0.01, -0.02, 0.15, 0.3);
        Demo {
            task: "plug".into(),
            control_hz: 30.0,
            object_training_pose: o,
            bottleneck_in_object: b,
            bottleneck_in_robot: o.pose() * b,
            rotation_r: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.0),
            twists: vec![
                Twist { v: [0.0, 0.0, 0.05], w: [0.0, 0.0, 0.0], gripper: 0.01 },
                Twist { v: [0.001, 0.0, 0.05], w: [0.0, 0.2, 0.0], gripper: 0.045 },
            ],
        }
    }

    #[test]
    fn round_trip() {
        let d = sample();
        let back =
            Demo::from_yaml_str(&d.to_yaml("test\n\nheader"), "t", Some("plug"), &WorldSettings::default()).unwrap();
        assert_eq!(back.twists, d.twists);
        assert!(
            (back.bottleneck_in_robot.translation.vector - d.bottleneck_in_robot.translation.vector).norm() < 1e-15
        );
        assert!(back.rotation_r.angle_to(&d.rotation_r) < 1e-12);
    }

    fn err_of(text: &str) -> String {
        Demo::from_yaml_str(text, "f.yaml", None, &WorldSettings::default()).unwrap_err().to_string()
    }

    #[test]
    fn bad_files_name_the_field() {
        let y = sample().to_yaml("");
        let missing = y.replace("control_hz: 30.0\n", "");
        assert!(err_of(&missing).contains("control_hz"), "{}", err_of(&missing));
        let nan = y.replacen("[0.0, 0.0, 0.05,", "[0.0, .nan, 0.05,", 1);
        let e = err_of(&nan);
        assert!(e.contains("twists[0]") && e.contains("vy"), "{e}");
        let rate = y.replace("control_hz: 30.0", "control_hz: 60.0");
        let e = err_of(&rate);
        assert!(e.contains("control_hz") && e.contains("60"), "{e}");
        let inf = y.replace("rotation_r: [", "rotation_r: [.inf, ");
        assert!(err_of(&inf).contains("rotation_r"), "{}", err_of(&inf));
        let short = y.replacen(", 0.01]", "]", 1);
        assert!(err_of(&short).contains("length 7"), "{}", err_of(&short));
        let unknown = format!("{y}extra: 1\n");
        assert!(err_of(&unknown).contains("extra"), "{}", err_of(&unknown));
        let e = Demo::from_yaml_str(&y, "f.yaml", Some("knife"), &WorldSettings::default()).unwrap_err().to_string();
        assert!(e.contains("task"), "{e}");
    }
}
