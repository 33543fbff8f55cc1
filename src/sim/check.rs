//! Robot checks shared by `c2f check-robot` and the tests: reachability of the task space,
//! accuracy of IK + servos through the physics, and straight-line tracking.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::pose::{vertical, Pose};
use crate::sim::robot::{Joints, HOME};
use crate::sim::settings::TaskSpace;
use crate::sim::world::World;

/// Heights of the reachability envelope above the table, m (the issue: 2 to 50 cm).
pub const HEIGHTS: (f64, f64) = (0.02, 0.50);
/// Yaw range about the nominal that must be reachable, rad (±90°).
pub const YAW: f64 = std::f64::consts::FRAC_PI_2;

/// A random vertical pose over the task space within the height and yaw envelope.
pub fn random_pose(rng: &mut impl Rng, ts: &TaskSpace) -> Pose {
    let h = ts.size / 2.0;
    vertical(
        ts.center_x + rng.gen_range(-h..=h),
        ts.center_y + rng.gen_range(-h..=h),
        rng.gen_range(HEIGHTS.0..=HEIGHTS.1),
        rng.gen_range(-YAW..=YAW),
    )
}

/// The envelope's extreme poses: every corner of the task space box at both heights and the
/// yaw extremes, plus the centre.
pub fn corner_poses(ts: &TaskSpace) -> Vec<Pose> {
    let h = ts.size / 2.0;
    let mut v = Vec::new();
    for dx in [-h, 0.0, h] {
        for dy in [-h, 0.0, h] {
            for z in [HEIGHTS.0, HEIGHTS.1] {
                for yaw in [-YAW, 0.0, YAW] {
                    v.push(vertical(ts.center_x + dx, ts.center_y + dy, z, yaw));
                }
            }
        }
    }
    v
}

/// Result of the kinematic reachability check.
#[derive(Debug, Clone)]
pub struct ReachReport {
    /// Poses checked.
    pub checked: usize,
    /// Poses that failed, with the reason.
    pub failures: Vec<(Pose, String)>,
    /// Largest IK position error, m.
    pub max_pos_err: f64,
    /// Largest IK orientation error, rad.
    pub max_rot_err: f64,
}

/// IK from home to every envelope corner and `n` random poses: converged, inside the joint
/// limits (not on them), and no self-collision at the solution.
pub fn reachability(world: &mut World, n: usize, seed: u64) -> ReachReport {
    let ts = world.settings().task_space.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut poses = corner_poses(&ts);
    poses.extend((0..n).map(|_| random_pose(&mut rng, &ts)));
    let home = Joints::from(HOME);
    let mut rep = ReachReport { checked: poses.len(), failures: vec![], max_pos_err: 0.0, max_rot_err: 0.0 };
    for p in poses {
        let out = world.solve_ik(&home, &p);
        rep.max_pos_err = rep.max_pos_err.max(out.pos_err);
        rep.max_rot_err = rep.max_rot_err.max(out.rot_err);
        if !out.converged {
            rep.failures.push((
                p,
                format!("IK did not converge ({:.3} mm, {:.4}°)", out.pos_err * 1e3, out.rot_err.to_degrees()),
            ));
            continue;
        }
        if out.at_limit {
            rep.failures.push((p, "solution on a joint limit".into()));
            continue;
        }
        world.teleport_joints(&out.q);
        let sc = world.self_contacts();
        if !sc.is_empty() {
            rep.failures.push((p, format!("self-collision {sc:?}")));
        }
    }
    world.reset();
    rep
}

/// Result of the physical accuracy check.
#[derive(Debug, Clone)]
pub struct AccuracyReport {
    /// Poses reached.
    pub n: usize,
    /// Largest final tcp position error, m.
    pub max_pos_err: f64,
    /// Largest final tcp orientation error, rad.
    pub max_rot_err: f64,
    /// Mean final position error, m.
    pub mean_pos_err: f64,
}

/// Moves through the physics (straight lines, servos, settling) to `n` seeded random poses in
/// turn and measures the final tcp error against each target.
pub fn accuracy(world: &mut World, n: usize, seed: u64) -> AccuracyReport {
    let ts = world.settings().task_space.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    world.reset();
    let start = vertical(ts.center_x, ts.center_y, ts.start_height, 0.0);
    let _ = world.teleport(&start);
    let mut rep = AccuracyReport { n, max_pos_err: 0.0, max_rot_err: 0.0, mean_pos_err: 0.0 };
    for _ in 0..n {
        let target = random_pose(&mut rng, &ts);
        world.move_line(&target);
        let got = world.tcp_pose();
        let pe = (got.translation.vector - target.translation.vector).norm();
        let re = got.rotation.angle_to(&target.rotation);
        rep.max_pos_err = rep.max_pos_err.max(pe);
        rep.max_rot_err = rep.max_rot_err.max(re);
        rep.mean_pos_err += pe / n as f64;
    }
    rep
}

/// Result of the straight-line tracking check.
#[derive(Debug, Clone)]
pub struct LineReport {
    /// Largest distance of the measured tcp from the commanded line (perpendicular to it), m.
    pub max_deviation: f64,
    /// Largest distance the tcp ran past the line's end point (along it) before settling, m.
    pub overshoot: f64,
    /// Commanded linear speed, m/s.
    pub commanded_speed: f64,
    /// Measured mean speed over the middle 80 % of the move, m/s.
    pub measured_speed: f64,
    /// Largest relative deviation of the per-step speed from the commanded one over the middle
    /// 80 % of the move (after the servo's start-up transient).
    pub max_speed_err: f64,
}

/// (distance from the infinite line through a and b, signed distance past b along it).
fn line_distance(p: &nalgebra::Vector3<f64>, a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>) -> (f64, f64) {
    let ab = b - a;
    let t = (p - a).dot(&ab) / ab.norm_squared();
    ((a + ab * t - p).norm(), (t - 1.0) * ab.norm())
}

/// Moves from `a` to `b` and measures deviation from the line and speed constancy.
pub fn line_tracking(world: &mut World, a: &Pose, b: &Pose) -> LineReport {
    world.reset();
    let _ = world.teleport(a);
    world.settle();
    let mut mv = crate::sim::motion::LineMove::new(world.commanded_pose(), *b, &world.settings().motion.clone());
    let dt = world.dt();
    let (pa, pb) = (a.translation.vector, b.translation.vector);
    let mut track = vec![world.tcp_pose().translation.vector];
    while !mv.done() {
        let p = mv.advance(dt);
        world.step_toward(&p);
        track.push(world.tcp_pose().translation.vector);
    }
    let moving = track.len();
    for _ in 0..world.settings().sim.settle_steps {
        world.step();
        track.push(world.tcp_pose().translation.vector);
    }
    let max_deviation = track.iter().map(|p| line_distance(p, &pa, &pb).0).fold(0.0, f64::max);
    let overshoot = track.iter().map(|p| line_distance(p, &pa, &pb).1).fold(0.0, f64::max);
    let v = mv.linear_speed();
    let k = moving;
    let (lo, hi) = (k / 10, k - k / 10);
    let mut max_speed_err: f64 = 0.0;
    for i in lo.max(1)..hi {
        let s = (track[i] - track[i - 1]).norm() / dt;
        max_speed_err = max_speed_err.max((s - v).abs() / v);
    }
    let measured_speed = (track[hi - 1] - track[lo]).norm() / ((hi - 1 - lo) as f64 * dt);
    LineReport { max_deviation, overshoot, commanded_speed: v, measured_speed, max_speed_err }
}

/// Preflight of a run: the arm must reach every start pose data collection and the test can
/// use: the task space's corners and centre at the start height, at the training bottleneck's
/// yaw `yaw` and ± `yaw_range` (D's start yaws). An unreachable one is an error naming the
/// `task_space` settings, before any work.
pub fn start_poses_reachable(world: &mut World, yaw: f64, yaw_range: f64) -> crate::Result<()> {
    let ts = world.settings().task_space.clone();
    let h = ts.size / 2.0;
    let home = Joints::from(HOME);
    for (dx, dy) in [(0.0, 0.0), (-h, -h), (-h, h), (h, -h), (h, h)] {
        for a in [yaw, yaw - yaw_range, yaw + yaw_range] {
            let p = vertical(ts.center_x + dx, ts.center_y + dy, ts.start_height, a);
            let out = world.solve_ik(&home, &p);
            if !out.converged || out.at_limit {
                return Err(crate::Error::Invalid(format!(
                    "the arm cannot reach the start pose ({:.3}, {:.3}, {:.3}) m at yaw {:.0}° (IK error {:.1} mm{}): \
                     the task space (task_space.center_x {}, center_y {}, size {}, start_height {}) must lie within \
                     the arm's reach; `c2f check-robot --config …` checks it",
                    p.translation.x,
                    p.translation.y,
                    p.translation.z,
                    a.to_degrees(),
                    out.pos_err * 1e3,
                    if out.at_limit { ", on a joint limit" } else { "" },
                    ts.center_x,
                    ts.center_y,
                    ts.size,
                    ts.start_height
                )));
            }
        }
    }
    Ok(())
}
