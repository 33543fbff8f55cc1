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
    /// D: where trajectories start ([`DStart`]: `square`, `object` or `edges`).
    pub d_start: DStart,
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

/// Where D's trajectories start, `task_space.start_height` above the table with the yaw uniform
/// within ±`d_start_yaw_deg` of the bottleneck's. At test the camera starts above the task
/// space's centre at the training bottleneck's yaw while the object lies anywhere: in the
/// object's frame that first view is the centre's offset from the object turned by the object's
/// yaw, which a start drawn over the task space with the object at its training pose does not
/// always produce ([`DStart::covers`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DStart {
    /// Position uniform over the task space, with the object at its training pose (the paper's
    /// Algorithm 1 as written; this harness's first choice).
    #[default]
    Square,
    /// Position drawn in the object's frame over every offset a test pose can produce at any
    /// yaw: the task space's centre seen from an object placed uniformly over the task space
    /// and turned by a yaw uniform within ±`d_start_yaw_deg`, mapped back to the training pose.
    /// So every test first view lies in D's support.
    Object,
    /// Position over the task space with each axis's offset from the centre drawn with density
    /// rising linearly toward the edges (|u| = half·√U): starts far from the bottleneck more
    /// often, in the spirit of the author's public code, which favours the task space's edges
    /// (its exact distribution is not in the paper; this is our reading).
    Edges,
}

impl DStart {
    /// Every sampling, the default first.
    pub const ALL: [DStart; 3] = [DStart::Square, DStart::Object, DStart::Edges];

    /// The name in configurations and reports.
    pub fn name(self) -> &'static str {
        match self {
            DStart::Square => "square",
            DStart::Object => "object",
            DStart::Edges => "edges",
        }
    }

    /// Whether D's start distribution holds a start equivalent to the test's first view: the
    /// camera at `start` (vertical) with the object at `test` (x, y, yaw), against the object at
    /// `train`. Equivalent means the same camera pose relative to the object, so the same image
    /// up to the object's surroundings. `ts` is the task space, `yaw_range` D's start yaw
    /// half-width (rad), `bottleneck_yaw` the training bottleneck's yaw.
    pub fn covers(
        self,
        ts: &crate::sim::settings::TaskSpace,
        yaw_range: f64,
        bottleneck_yaw: f64,
        train: [f64; 3],
        test: [f64; 3],
        start: &Pose,
    ) -> bool {
        let (q, q_yaw) = start_in_training_frame(train, test, start);
        let dyaw = crate::sim::pose::wrap_angle(q_yaw - bottleneck_yaw);
        if dyaw.abs() > yaw_range + 1e-9 {
            return false;
        }
        let h = ts.size / 2.0 + 1e-9;
        let in_square = |x: f64, y: f64| (x - ts.center_x).abs() <= h && (y - ts.center_y).abs() <= h;
        match self {
            DStart::Square | DStart::Edges => in_square(q[0], q[1]),
            DStart::Object => {
                // Some yaw φ within the range turns the offset from the training object back
                // into the square's offsets (the square is symmetric about its centre).
                let (dx, dy) = (q[0] - train[0], q[1] - train[1]);
                (0..=180).any(|k| {
                    let phi = yaw_range * (k as f64 / 90.0 - 1.0);
                    let (s, c) = (-phi).sin_cos();
                    in_square(ts.center_x + c * dx - s * dy, ts.center_y + s * dx + c * dy)
                })
            }
        }
    }
}

/// The camera pose `start` (with the object at `test`) expressed with the object at `train`:
/// its (x, y) and yaw. The camera's pose relative to the object is kept.
pub fn start_in_training_frame(train: [f64; 3], test: [f64; 3], start: &Pose) -> ([f64; 2], f64) {
    let p = start.translation.vector;
    let (dx, dy) = (p.x - test[0], p.y - test[1]);
    let turn = train[2] - test[2];
    let (s, c) = turn.sin_cos();
    ([train[0] + c * dx - s * dy, train[1] + s * dx + c * dy], yaw_of(&start.rotation) + turn)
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
        let _ = self.d_start; // an enum: serde has already named any unknown value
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
    crate::seeds::collection(seed, scene).child(kind_name(kind)).child(index).rng()
}

fn kind_name(kind: Kind) -> &'static str {
    match kind {
        Kind::D => "D",
        Kind::E => "E",
    }
}

fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    if half > 0.0 {
        rng.gen_range(-half..=half)
    } else {
        0.0
    }
}

/// Start and target poses of trajectory `index` (D: one target; E: `e_moves` targets, visited
/// in turn), for the object at its training pose `object` (x, y, yaw).
#[allow(clippy::too_many_arguments)]
pub fn trajectory_poses(
    scene: &str,
    cfg: &CollectSettings,
    bottleneck: &Pose,
    object: [f64; 3],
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
            let yr = c.d_start_yaw_deg.to_radians();
            let (sx, sy) = match c.d_start {
                DStart::Square => (ts.center_x + uniform(&mut rng, h), ts.center_y + uniform(&mut rng, h)),
                DStart::Edges => {
                    let edge = |rng: &mut ChaCha8Rng| {
                        let u: f64 = rng.gen_range(0.0..=1.0);
                        let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                        sign * h * u.sqrt()
                    };
                    (ts.center_x + edge(&mut rng), ts.center_y + edge(&mut rng))
                }
                DStart::Object => {
                    // An object placed uniformly over the task space and turned by φ sees the
                    // centre at R(−φ)(centre − object); with the object back at its training
                    // pose (the scene's, near the centre) that is the start.
                    let (ox, oy) = (uniform(&mut rng, h), uniform(&mut rng, h));
                    let phi = uniform(&mut rng, yr);
                    let (s, co) = (-phi).sin_cos();
                    (object[0] - co * ox + s * oy, object[1] - s * ox - co * oy)
                }
            };
            let start = vertical(sx, sy, ts.start_height, by + uniform(&mut rng, yr));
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
    let (start, targets) = trajectory_poses(&setup.name(), cfg, &bottleneck, setup.object_pose(), kind, seed, index);
    let node = crate::seeds::realism(seed, &setup.name()).child(kind_name(kind)).child(index);
    cfg.world.realism.begin(scene.world(), cam, node);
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
            cfg.world.realism.begin(s.world(), c, crate::seeds::realism(seed, &setup.name()).child("at-h").child(i));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::settings::TaskSpace;
    use rand::SeedableRng;

    /// The test's first views under the centre reading: camera above the centre at the
    /// bottleneck's yaw, object uniform over the task space, yaw within ±45°.
    fn first_views(n: usize) -> Vec<[f64; 3]> {
        let ts = TaskSpace::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        (0..n)
            .map(|_| {
                let h = ts.size / 2.0;
                [
                    ts.center_x + rng.gen_range(-h..=h),
                    ts.center_y + rng.gen_range(-h..=h),
                    rng.gen_range(-0.785..=0.785),
                ]
            })
            .collect()
    }

    #[test]
    fn the_square_misses_some_first_views_and_the_object_sampling_none() {
        let ts = TaskSpace::default();
        let train = [0.6, 0.0, 0.0];
        let by = 0.3;
        let start = vertical(ts.center_x, ts.center_y, ts.start_height, by);
        let yr = 45f64.to_radians();
        let views = first_views(2000);
        let missed = |s: DStart| views.iter().filter(|t| !s.covers(&ts, yr, by, train, **t, &start)).count();
        let sq = missed(DStart::Square);
        // Turned corners leave the square: a few per cent up to a fifth of the views.
        assert!(sq > 40 && sq < 500, "square misses {sq} of 2000");
        assert_eq!(missed(DStart::Edges), sq, "edges has the square's support");
        assert_eq!(missed(DStart::Object), 0);
    }

    #[test]
    fn object_starts_are_first_views_of_some_test_pose() {
        // Every start the object sampling draws is, in the training frame, the first view of a
        // test pose the centre reading can draw: its support is exactly the test's.
        let ts = TaskSpace::default();
        let cfg = CollectSettings {
            world: WorldSettings { task_space: ts.clone(), ..WorldSettings::default() },
            collect: CollectConfig { d_start: DStart::Object, ..CollectConfig::default() },
            wrist_size: 64,
            channels: crate::sim::Channels::Rgb,
        };
        let b = vertical(0.62, 0.02, 0.1, 0.2);
        for i in 0..300 {
            let (s, _) = trajectory_poses("x", &cfg, &b, [0.6, 0.0, 0.0], Kind::D, 0, i);
            let p = s.translation.vector;
            let r = (p.x - 0.6).hypot(p.y);
            assert!(r <= (ts.size / 2.0) * 2f64.sqrt() + 1e-9, "start {r} m from the object");
            assert!(DStart::Object.covers(&ts, 45f64.to_radians(), 0.2, [0.6, 0.0, 0.0], [0.6, 0.0, 0.0], &s));
        }
    }
}
