//! Self-supervised data collection (paper §III-C, Algorithm 1): the robot moves its wrist camera
//! along straight lines toward poses near the bottleneck and stores (image, T_EB) at every
//! control step, with labels from the simulator's true poses.
//!
//! - D: each trajectory starts at a random vertical pose `task_space.start_height` above the
//!   table (position uniform over the task space, yaw uniform over ±45° of the bottleneck's) and
//!   moves toward a target within ±`d_target_pos` / ±`d_target_yaw_deg` of the bottleneck at the
//!   bottleneck height h, storing samples while the tcp is above h.
//! - E: the same at the fixed height h, horizontal moves only: starts within ±`e_start_pos` /
//!   ±`e_start_yaw_deg` of the bottleneck (the paper's "green region"; its size is our choice),
//!   targets within ±`e_target_pos` / ±`e_target_yaw_deg`.
//!
//! - E's trajectories make `e_moves` straight moves each, every one to a fresh target, storing
//!   every step.
//!
//! Images are what the networks take (`train.net.input`): RGB, or RGB-D with the depth byte.
//! Trajectories run in parallel (one world and one camera per worker, [`worker`]); each has its
//! own RNG seeded from (seed, kind, index), so the dataset is byte-identical for a seed whatever
//! the thread count.

use std::time::Instant;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::learn::dataset::{Dataset, Kind, Sample};
use crate::sim::motion::LineMove;
use crate::sim::pose::{planar_in, vertical, vertical_part, xyz_yaw, yaw_of, Pose};
use crate::sim::settings::WorldSettings;
use crate::sim::{Camera, Channels};
use crate::tasks::setup::{Scene, Setup};

/// Data-collection settings (the paper's values by default; half-widths of uniform ranges).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollectConfig {
    /// Trajectories in D (the paper: 50).
    pub trajectories_d: usize,
    /// Trajectories in E (the paper does not say; 50 like D).
    pub trajectories_e: usize,
    /// D: start yaw uniform within ± this of the bottleneck's yaw, degrees (a 90° range).
    pub d_start_yaw_deg: f64,
    /// D: target position uniform within ± this of the bottleneck, m.
    pub d_target_pos: f64,
    /// D: target yaw uniform within ± this of the bottleneck, degrees.
    pub d_target_yaw_deg: f64,
    /// E: start position uniform within ± this of the bottleneck, m.
    pub e_start_pos: f64,
    /// E: start yaw uniform within ± this of the bottleneck, degrees.
    pub e_start_yaw_deg: f64,
    /// E: target position uniform within ± this of the bottleneck, m.
    pub e_target_pos: f64,
    /// E: target yaw uniform within ± this of the bottleneck, degrees.
    pub e_target_yaw_deg: f64,
    /// E: straight moves per trajectory, each to a fresh target (1 = a single move; more gives
    /// more samples per trajectory at the same 50 trajectories).
    pub e_moves: usize,
}

/// What data collection needs: the world's settings, its own section and the wrist image size.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectSettings {
    /// Simulation, motion, IK, task space.
    pub world: WorldSettings,
    /// The collection section.
    pub collect: CollectConfig,
    /// Wrist image side, pixels.
    pub wrist_size: usize,
    /// What the wrist images hold per pixel (the networks' input).
    pub channels: Channels,
}

impl CollectSettings {
    /// Bytes of one wrist image.
    pub fn image_bytes(&self) -> usize {
        self.wrist_size * self.wrist_size * self.channels.count()
    }
}

/// One worker's scene and wrist camera (built in the worker's thread: cameras are not `Send`).
type Worker = (Box<dyn Scene>, Camera);

fn worker(setup: &dyn Setup, cfg: &CollectSettings) -> Result<Worker> {
    let mut s = setup.new_scene(&cfg.world)?;
    let w = s.world();
    let c = Camera::wrist_for(w.model(), &w.arm, cfg.wrist_size, cfg.channels)?;
    Ok((s, c))
}

fn worker_of<'a>(state: &'a mut Result<Worker>, setup: &dyn Setup) -> Result<&'a mut Worker> {
    state.as_mut().map_err(|e| Error::Invalid(format!("setting up {}: {e}", setup.name())))
}

impl CollectConfig {
    /// Checks the values.
    pub fn validate(&self) -> std::result::Result<(), String> {
        use crate::validate::{int, non_negative};
        int("collect.trajectories_d", self.trajectories_d, 1, 100_000)?;
        int("collect.trajectories_e", self.trajectories_e, 1, 100_000)?;
        non_negative("collect.d_start_yaw_deg", self.d_start_yaw_deg, 90.0)?;
        non_negative("collect.d_target_pos", self.d_target_pos, 0.2)?;
        non_negative("collect.d_target_yaw_deg", self.d_target_yaw_deg, 90.0)?;
        non_negative("collect.e_start_pos", self.e_start_pos, 0.2)?;
        non_negative("collect.e_start_yaw_deg", self.e_start_yaw_deg, 90.0)?;
        non_negative("collect.e_target_pos", self.e_target_pos, 0.2)?;
        non_negative("collect.e_target_yaw_deg", self.e_target_yaw_deg, 90.0)?;
        int("collect.e_moves", self.e_moves, 1, 100)
    }
}

/// One trajectory's samples and images.
struct Trajectory {
    samples: Vec<Sample>,
    images: Vec<u8>,
}

/// The stream `collect/{scene}/{D|E}/{index}` of the training seed (`crate::seeds`).
fn rng_for(scene: &str, seed: u64, kind: Kind, index: usize) -> ChaCha8Rng {
    let k = match kind {
        Kind::D => "D",
        Kind::E => "E",
    };
    crate::seeds::collection(seed, scene).child(k).child(index).rng()
}

fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    if half > 0.0 {
        rng.gen_range(-half..=half)
    } else {
        0.0
    }
}

/// Start and target poses of trajectory `index` (D: one target; E: `e_moves` targets, visited
/// in turn).
pub fn trajectory_poses(
    scene: &str,
    cfg: &CollectSettings,
    bottleneck: &Pose,
    kind: Kind,
    seed: u64,
    index: usize,
) -> (Pose, Vec<Pose>) {
    let c = &cfg.collect;
    let mut rng = rng_for(scene, seed, kind, index);
    let b = bottleneck.translation.vector;
    let by = yaw_of(&bottleneck.rotation);
    let ts = &cfg.world.task_space;
    match kind {
        Kind::D => {
            let h = ts.size / 2.0;
            let start = vertical(
                ts.center_x + uniform(&mut rng, h),
                ts.center_y + uniform(&mut rng, h),
                ts.start_height,
                by + uniform(&mut rng, c.d_start_yaw_deg.to_radians()),
            );
            let target = vertical(
                b.x + uniform(&mut rng, c.d_target_pos),
                b.y + uniform(&mut rng, c.d_target_pos),
                b.z,
                by + uniform(&mut rng, c.d_target_yaw_deg.to_radians()),
            );
            (start, vec![target])
        }
        Kind::E => {
            let start = vertical(
                b.x + uniform(&mut rng, c.e_start_pos),
                b.y + uniform(&mut rng, c.e_start_pos),
                b.z,
                by + uniform(&mut rng, c.e_start_yaw_deg.to_radians()),
            );
            let targets = (0..c.e_moves.max(1))
                .map(|_| {
                    vertical(
                        b.x + uniform(&mut rng, c.e_target_pos),
                        b.y + uniform(&mut rng, c.e_target_pos),
                        b.z,
                        by + uniform(&mut rng, c.e_target_yaw_deg.to_radians()),
                    )
                })
                .collect();
            (start, targets)
        }
    }
}

/// The label of the current state: T_EB from the measured tcp pose (its vertical part) and the
/// true bottleneck.
pub fn label(tcp: &Pose, bottleneck: &Pose, trajectory: usize) -> Sample {
    let e = vertical_part(tcp);
    let (x, y, yaw) = planar_in(&e, bottleneck);
    Sample {
        x,
        y,
        yaw,
        dz: tcp.translation.z - bottleneck.translation.z,
        tcp: xyz_yaw(tcp),
        trajectory: trajectory as f64,
    }
}

fn run_trajectory(
    setup: &dyn Setup,
    scene: &mut dyn Scene,
    cam: &mut Camera,
    cfg: &CollectSettings,
    kind: Kind,
    seed: u64,
    index: usize,
) -> Result<Trajectory> {
    let bottleneck = setup.bottleneck();
    let (start, targets) = trajectory_poses(&setup.name(), cfg, &bottleneck, kind, seed, index);
    scene.reset_at(&start)?;
    let world = scene.world();
    world.settle();
    let n = cfg.image_bytes();
    let mut out = Trajectory { samples: Vec::new(), images: Vec::new() };
    let h = bottleneck.translation.z;
    let dt = world.dt();
    // D: store while above h. E: every move (the tcp stays at h); a new move starts from the
    // current command, without a stop.
    for (k, target) in targets.iter().enumerate() {
        let mut mv = LineMove::new(world.commanded_pose(), *target, &cfg.world.motion);
        let last = k + 1 == targets.len();
        let max_steps = ((mv.duration() + cfg.world.motion.blend_time) / dt).ceil() as usize + 2;
        for _ in 0..max_steps {
            let tcp = world.tcp_pose();
            if kind == Kind::D && tcp.translation.z <= h + 1e-4 {
                return Ok(out);
            }
            if mv.done() && !last {
                break;
            }
            let start = out.images.len();
            out.images.resize(start + n, 0);
            cam.render_into(&mut world.data, &mut out.images[start..])?;
            out.samples.push(label(&tcp, &bottleneck, index));
            if mv.done() {
                break;
            }
            let p = mv.advance(dt);
            world.step_toward(&p);
        }
    }
    Ok(out)
}

/// The at-h test set's region: tcp at the bottleneck height within ± this of the bottleneck's
/// position (m) and yaw (rad): about the spread of f's error where the approach ends. Fixed, so
/// f and g (whatever E's settings) are compared on the same images.
pub const AT_H_POS: f64 = 0.02;
/// See [`AT_H_POS`]: ±10°.
pub const AT_H_YAW: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// A held-out test set at the bottleneck height: `n` static views, the tcp placed uniformly
/// within ±[`AT_H_POS`] / ±[`AT_H_YAW`] of the bottleneck and settled, each its own
/// "trajectory". Its seed stream is separate from D's and E's.
pub fn collect_at_h(setup: &dyn Setup, cfg: &CollectSettings, n: usize, seed: u64) -> Result<Dataset> {
    let t0 = Instant::now();
    let size = cfg.wrist_size;
    let b = setup.bottleneck();
    let bv = b.translation.vector;
    let by = yaw_of(&b.rotation);
    let results: Vec<Result<(Sample, Vec<u8>)>> = crate::par::map_with_worker(
        n,
        || worker(setup, cfg),
        |state, i| {
            let (s, c) = worker_of(state, setup)?;
            let mut rng = crate::seeds::collection(seed, &setup.name()).child("at-h").child(i).rng();
            let pose = vertical(
                bv.x + uniform(&mut rng, AT_H_POS),
                bv.y + uniform(&mut rng, AT_H_POS),
                bv.z,
                by + uniform(&mut rng, AT_H_YAW),
            );
            s.reset_at(&pose)?;
            let w = s.world();
            w.settle();
            let mut img = vec![0u8; cfg.image_bytes()];
            c.render_into(&mut w.data, &mut img)?;
            Ok((label(&w.tcp_pose(), &b, i), img))
        },
    );
    let (mut images, mut samples) = (Vec::with_capacity(n * cfg.image_bytes()), Vec::with_capacity(n));
    for r in results {
        let (s, img) = r?;
        samples.push(s);
        images.extend_from_slice(&img);
    }
    Ok(Dataset::from_parts(Kind::E, size, cfg.channels, n, images, samples, t0.elapsed().as_secs_f64()))
}

/// Progress callback: called with the number of finished trajectories.
pub type Progress<'a> = &'a (dyn Fn(usize) + Sync);

/// Collects dataset `kind` for `setup` with `trajectories` trajectories, in parallel (the
/// dataset's `meta.key` and `meta.inputs` are left for the cache unit that stores it to fill).
pub fn collect(
    setup: &dyn Setup,
    cfg: &CollectSettings,
    kind: Kind,
    trajectories: usize,
    seed: u64,
    progress: Progress,
) -> Result<Dataset> {
    if trajectories == 0 {
        return Err(Error::Invalid("the number of trajectories must be at least 1 (got 0)".into()));
    }
    let t0 = Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let size = cfg.wrist_size;
    let results: Vec<Result<Trajectory>> = crate::par::map_with_worker(
        trajectories,
        || worker(setup, cfg),
        |state, i| {
            let (s, c) = worker_of(state, setup)?;
            let r = run_trajectory(setup, s.as_mut(), c, cfg, kind, seed, i);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            r
        },
    );
    let mut images = Vec::new();
    let mut samples = Vec::new();
    for r in results {
        let t = r?;
        images.extend_from_slice(&t.images);
        samples.extend_from_slice(&t.samples);
    }
    if samples.is_empty() {
        return Err(Error::Invalid(format!("collection for {} produced no samples", setup.name())));
    }
    Ok(Dataset::from_parts(kind, size, cfg.channels, trajectories, images, samples, t0.elapsed().as_secs_f64()))
}
