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
//! Trajectories run in parallel (one world and one camera per worker); each has its own RNG
//! seeded from (seed, kind, index), so the dataset is byte-identical for a seed whatever the
//! thread count.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::learn::dataset::{Dataset, Kind, Sample};
use crate::sim::motion::LineMove;
use crate::sim::pose::{planar_in, vertical, vertical_part, xyz_yaw, yaw_of, Pose};
use crate::sim::{Camera, World};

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
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig {
            trajectories_d: 50,
            trajectories_e: 50,
            d_start_yaw_deg: 45.0,
            d_target_pos: 0.05,
            d_target_yaw_deg: 5.0,
            e_start_pos: 0.06,
            e_start_yaw_deg: 30.0,
            e_target_pos: 0.02,
            e_target_yaw_deg: 20.0,
        }
    }
}

impl CollectConfig {
    /// Checks the values.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.trajectories_d == 0 || self.trajectories_e == 0 {
            return Err(format!(
                "collect.trajectories_d and collect.trajectories_e must be >= 1 (got {} and {})",
                self.trajectories_d, self.trajectories_e
            ));
        }
        for (k, v) in [
            ("collect.d_start_yaw_deg", self.d_start_yaw_deg),
            ("collect.d_target_pos", self.d_target_pos),
            ("collect.d_target_yaw_deg", self.d_target_yaw_deg),
            ("collect.e_start_pos", self.e_start_pos),
            ("collect.e_start_yaw_deg", self.e_start_yaw_deg),
            ("collect.e_target_pos", self.e_target_pos),
            ("collect.e_target_yaw_deg", self.e_target_yaw_deg),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{k} must be a finite number >= 0 (got {v})"));
            }
        }
        Ok(())
    }
}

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

/// What data collection needs to know about a scene: how to build it with the object at its
/// training pose, and where the bottleneck is.
pub trait Setup: Sync {
    /// Name used for cache directories and messages.
    fn name(&self) -> String;
    /// A fresh scene with the object at its training pose.
    fn new_scene(&self, cfg: &Config) -> Result<Box<dyn Scene>>;
    /// The bottleneck T_RB at the training pose (vertical).
    fn bottleneck(&self) -> Pose;
    /// A fingerprint of everything about the scene that changes its images (file contents,
    /// object pose, bottleneck), for cache keys.
    fn fingerprint(&self) -> String;
}

/// One trajectory's samples and images.
struct Trajectory {
    samples: Vec<Sample>,
    images: Vec<u8>,
}

fn rng_for(seed: u64, kind: Kind, index: usize) -> ChaCha8Rng {
    let k = match kind {
        Kind::D => 0x0D,
        Kind::E => 0x0E,
    };
    ChaCha8Rng::seed_from_u64(seed ^ (k << 56) ^ ((index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)))
}

fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    if half > 0.0 {
        rng.gen_range(-half..=half)
    } else {
        0.0
    }
}

/// Start and target poses of trajectory `index`.
pub fn trajectory_poses(cfg: &Config, bottleneck: &Pose, kind: Kind, seed: u64, index: usize) -> (Pose, Pose) {
    let c = &cfg.collect;
    let mut rng = rng_for(seed, kind, index);
    let b = bottleneck.translation.vector;
    let by = yaw_of(&bottleneck.rotation);
    let ts = &cfg.task_space;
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
            (start, target)
        }
        Kind::E => {
            let start = vertical(
                b.x + uniform(&mut rng, c.e_start_pos),
                b.y + uniform(&mut rng, c.e_start_pos),
                b.z,
                by + uniform(&mut rng, c.e_start_yaw_deg.to_radians()),
            );
            let target = vertical(
                b.x + uniform(&mut rng, c.e_target_pos),
                b.y + uniform(&mut rng, c.e_target_pos),
                b.z,
                by + uniform(&mut rng, c.e_target_yaw_deg.to_radians()),
            );
            (start, target)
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
    cfg: &Config,
    kind: Kind,
    seed: u64,
    index: usize,
) -> Result<Trajectory> {
    let bottleneck = setup.bottleneck();
    let (start, target) = trajectory_poses(cfg, &bottleneck, kind, seed, index);
    scene.reset_at(&start)?;
    let world = scene.world();
    world.settle();
    let n = cam.size().0 * cam.size().1 * 3;
    let mut out = Trajectory { samples: Vec::new(), images: Vec::new() };
    let h = bottleneck.translation.z;
    let mut mv = LineMove::new(world.commanded_pose(), target, &cfg.motion);
    let dt = world.dt();
    // D: store while above h. E: the whole horizontal move (the tcp stays at h).
    let max_steps = ((mv.duration() + cfg.motion.blend_time) / dt).ceil() as usize + 2;
    for _ in 0..max_steps {
        let tcp = world.tcp_pose();
        if kind == Kind::D && tcp.translation.z <= h + 1e-4 {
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
    Ok(out)
}

/// Progress callback: called with the number of finished trajectories.
pub type Progress<'a> = &'a (dyn Fn(usize) + Sync);

/// Collects dataset `kind` for `setup` with `trajectories` trajectories, in parallel.
pub fn collect(
    setup: &dyn Setup,
    cfg: &Config,
    kind: Kind,
    trajectories: usize,
    seed: u64,
    inputs: serde_json::Value,
    progress: Progress,
) -> Result<Dataset> {
    if trajectories == 0 {
        return Err(Error::Invalid("the number of trajectories must be at least 1 (got 0)".into()));
    }
    let t0 = Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let size = cfg.camera.wrist_size;
    let results: Vec<Result<Trajectory>> = (0..trajectories)
        .into_par_iter()
        .map_init(
            || -> Result<(Box<dyn Scene>, Camera)> {
                let mut s = setup.new_scene(cfg)?;
                let w = s.world();
                let c = Camera::wrist(w.model(), &w.arm, size)?;
                Ok((s, c))
            },
            |state, i| {
                let (s, c) = state.as_mut().map_err(|e| Error::Invalid(format!("setting up {}: {e}", setup.name())))?;
                let r = run_trajectory(setup, s.as_mut(), c, cfg, kind, seed, i);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                r
            },
        )
        .collect();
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
    Ok(Dataset::from_parts(kind, size, trajectories, inputs, images, samples, t0.elapsed().as_secs_f64()))
}

/// The inputs that determine dataset `kind` of `setup` (its cache key is their hash).
pub fn dataset_inputs(setup: &dyn Setup, cfg: &Config, kind: Kind, seed: u64) -> serde_json::Value {
    let b = setup.bottleneck();
    let t = b.translation.vector;
    // The other dataset's trajectory count does not change this one.
    let mut collect = serde_json::to_value(&cfg.collect).unwrap_or(serde_json::Value::Null);
    if let Some(c) = collect.as_object_mut() {
        c.remove(match kind {
            Kind::D => "trajectories_e",
            Kind::E => "trajectories_d",
        });
    }
    serde_json::json!({
        "kind": kind.name(),
        "scene": setup.name(),
        "fingerprint": setup.fingerprint(),
        "bottleneck": [t.x, t.y, t.z, yaw_of(&b.rotation)],
        "seed": seed,
        "trajectories": match kind { Kind::D => cfg.collect.trajectories_d, Kind::E => cfg.collect.trajectories_e },
        "collect": collect,
        "sim": cfg.sim,
        "motion": cfg.motion,
        "ik": cfg.ik,
        "wrist_size": cfg.camera.wrist_size,
        "task_space": cfg.task_space,
        "format": crate::learn::dataset::FORMAT,
    })
}

/// What [`load_or_collect`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheOutcome {
    /// An intact dataset with the same key was reused.
    Reused,
    /// None existed; collected.
    Collected,
    /// One existed but was stale or damaged (the reason); collected anew.
    Rebuilt(String),
}

/// The dataset directory for `setup`/`kind` under `cache`.
pub fn dataset_dir(cache: &std::path::Path, setup: &dyn Setup, kind: Kind, key: &str) -> std::path::PathBuf {
    cache.join("datasets").join(setup.name()).join(format!("{}-{key}", kind.name()))
}

/// Returns the cached dataset when it is intact and made by the same inputs; otherwise collects
/// it and writes it atomically.
pub fn load_or_collect(
    setup: &dyn Setup,
    cfg: &Config,
    kind: Kind,
    seed: u64,
    cache: &std::path::Path,
    progress: Progress,
) -> Result<(Dataset, CacheOutcome)> {
    let inputs = dataset_inputs(setup, cfg, kind, seed);
    let key = crate::learn::dataset::key_of(&inputs);
    let dir = dataset_dir(cache, setup, kind, &key);
    let outcome = if dir.exists() {
        match Dataset::load_verified(&dir, &key) {
            Ok(d) => return Ok((d, CacheOutcome::Reused)),
            Err(why) => CacheOutcome::Rebuilt(why),
        }
    } else {
        CacheOutcome::Collected
    };
    crate::learn::dataset::ensure_writable(cache)?;
    let n = match kind {
        Kind::D => cfg.collect.trajectories_d,
        Kind::E => cfg.collect.trajectories_e,
    };
    let ds = collect(setup, cfg, kind, n, seed, inputs, progress)?;
    ds.save(&dir)?;
    Ok((ds, outcome))
}
