//! The approach trajectory at test time (paper Algorithm 2): from a start pose high above the
//! task space, every control step takes a wrist image, predicts T_EB with f, turns it into a
//! robot-frame bottleneck estimate T_RB = T_RE · T_EB, fuses it with an [`Estimator`], and moves
//! along a straight line toward the latest estimate, until the tcp reaches the bottleneck
//! height h. Optionally a last-inch correction with g follows: one prediction at h and a move to
//! it.

use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::estimate::registry::Context;
use crate::estimate::{Estimator, Pose2, Prediction, Sigma3, Uncertainty, View};
use crate::learn::net::{heights_to_tensor, images_to_tensor};
use crate::learn::train::{Trained, ValErrors};
use crate::learn::uncertainty::dropout_sigma;
use crate::sim::motion::LineMove;
use crate::sim::pose::{vertical, vertical_part, yaw_of, Pose};
use crate::sim::{Camera, World};
use candle_core::Tensor;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Predicts the bottleneck in the robot frame from one wrist image, with the σ a method asks for.
pub struct Predictor<'a> {
    /// The trained network (f or g) with its uncertainty models.
    pub trained: &'a Trained,
    /// MC-dropout samples K.
    pub mc_samples: usize,
}

/// A prediction in the tcp frame: T_EB (x, y, yaw).
pub type Local = [f64; 3];

fn to_local(row: &[f32]) -> Local {
    [row[0] as f64, row[1] as f64, (row[2] as f64).atan2(row[3] as f64)]
}

impl Predictor<'_> {
    /// Conv features of one image taken at tcp height `height` (m): computed once per image and
    /// shared by the prediction and its MC-dropout samples.
    fn features(&self, image: &[u8], height: f64) -> Result<Tensor> {
        let x = images_to_tensor(&[image], self.trained.net.config().input, None)?;
        let h = heights_to_tensor(&[height as f32])?;
        let net = &self.trained.net;
        Ok(net.features(&x, if net.config().height_input { Some(&h) } else { None }, false)?)
    }

    /// f(I): T_EB (x, y in m, yaw in rad) for an image taken at tcp height `height` (m).
    pub fn local(&self, image: &[u8], height: f64) -> Result<Local> {
        let p = self.trained.net.predict_features(&self.features(image, height)?)?.to_vec2::<f32>()?;
        Ok(to_local(&p[0]))
    }

    /// f(I) and, if `u` asks for one, its σ (tcp frame: x, y, yaw) from the chosen source.
    pub fn local_with_sigma(
        &self,
        image: &[u8],
        height: f64,
        u: Option<Uncertainty>,
        rng: &mut ChaCha8Rng,
    ) -> Result<(Local, Option<[f64; 3]>)> {
        let feat = self.features(image, height)?;
        let net = &self.trained.net;
        let local = to_local(&net.predict_features(&feat)?.to_vec2::<f32>()?[0]);
        let v = &self.trained.info.val;
        let sigma = match u {
            None => None,
            Some(Uncertainty::Prior) => Some([v.rms_x, v.rms_y, v.rms_yaw]),
            Some(Uncertainty::Predicted) => Some(self.trained.predicted.sigma(&[local])?[0]),
            Some(Uncertainty::Dropout) => {
                let mc = net.predict_mc_features(&feat, self.mc_samples, rng)?;
                let rows = mc.squeeze(0)?.to_vec2::<f32>()?;
                Some(dropout_sigma(&rows.iter().map(|r| to_local(r)).collect::<Vec<_>>()))
            }
        };
        Ok((local, sigma))
    }
}

/// T_RB from the tcp pose and a local prediction T_EB (planar, in the vertical tcp frame).
pub fn to_robot(tcp: &Pose, local: &Local, h: f64) -> Pose2 {
    let e = vertical_part(tcp);
    let t_eb = Isometry3::from_parts(
        Translation3::new(local[0], local[1], tcp.translation.z - h),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), local[2]),
    );
    let b = e * t_eb;
    Pose2::new(b.translation.x, b.translation.y, yaw_of(&b.rotation))
}

/// A tcp-frame σ (x, y, yaw) as robot-frame per-axis σ (the tcp's yaw rotates x and y; the
/// cross-covariance is dropped, as the per-dimension fusion of the paper has none).
pub fn sigma_to_robot(tcp: &Pose, s: &[f64; 3]) -> Sigma3 {
    let a = yaw_of(&tcp.rotation);
    let (c2, s2) = (a.cos().powi(2), a.sin().powi(2));
    let (vx, vy) = (s[0] * s[0], s[1] * s[1]);
    Sigma3::from_variances(c2 * vx + s2 * vy, s2 * vx + c2 * vy, s[2] * s[2])
}

/// Settings of one approach.
#[derive(Debug, Clone)]
pub struct ApproachOptions {
    /// Where the approach starts.
    pub start: Pose,
    /// Bottleneck height h (robot frame z), m.
    pub height: f64,
    /// Give up after this many control steps.
    pub max_steps: usize,
    /// Workspace limits of the motion targets (x min, x max, y min, y max), m: an estimate
    /// outside them is clamped, as a real robot's workspace limits would (the estimate itself is
    /// kept as it is).
    pub bounds: [f64; 4],
}

impl ApproachOptions {
    /// The task space grown by `margin` on every side as workspace bounds.
    pub fn bounds_around(ts: &crate::sim::settings::TaskSpace, margin: f64) -> [f64; 4] {
        let h = ts.size / 2.0 + margin;
        [ts.center_x - h, ts.center_x + h, ts.center_y - h, ts.center_y + h]
    }
}

/// What one approach did.
#[derive(Debug, Clone)]
pub struct ApproachResult {
    /// The final estimate the arm moved to.
    pub estimate: Pose2,
    /// The true tcp pose at the end (after settling): where the arm physically is.
    pub tcp: Pose,
    /// Control steps of the approach.
    pub steps: usize,
    /// Images fed to f.
    pub predictions: usize,
    /// The approach hit `max_steps` before reaching h.
    pub timed_out: bool,
}

/// Runs one approach with `estimator` (already reset and, for the Oracle, given the truth).
/// The world must hold the scene in its test state with the arm at `opt.start`.
pub fn approach(
    world: &mut World,
    cam: &mut Camera,
    predictor: &Predictor,
    estimator: &mut dyn Estimator,
    opt: &ApproachOptions,
    rng: &mut ChaCha8Rng,
) -> Result<ApproachResult> {
    let caps = world.settings().motion.clone();
    let dt = world.dt();
    let h = opt.height;
    let mut img = vec![0u8; cam.image_len()];
    let mut mv = LineMove::new(world.commanded_pose(), world.commanded_pose(), &caps);
    let mut est: Option<Pose2> = None;
    let mut predictions = 0;
    let mut steps = 0;
    let mut timed_out = true;
    while steps < opt.max_steps {
        let tcp = world.tcp_pose();
        if steps > 0 && mv.done() && world.commanded_pose().translation.z <= h + 1e-6 {
            timed_out = false;
            break;
        }
        if estimator.sees_images() {
            cam.render_into(&mut world.data, &mut img)?;
            let prediction = if estimator.needs_prediction() {
                let need = estimator.needs_sigma();
                let (local, sigma) = predictor.local_with_sigma(&img, tcp.translation.z, need, rng)?;
                predictions += 1;
                let pose = to_robot(&tcp, &local, h);
                let p = match sigma {
                    Some(s) => Prediction::with_sigma(pose, sigma_to_robot(&tcp, &s)),
                    None => Prediction::new(pose),
                };
                Some(p.at_height(tcp.translation.z - h))
            } else {
                None
            };
            let t = tcp.translation.vector;
            let (size, _) = cam.size();
            let view = View {
                image: &img,
                size,
                channels: cam.channels().count(),
                tcp: [t.x, t.y, t.z, yaw_of(&tcp.rotation)],
                prediction,
            };
            est = Some(estimator.update_view(&view).map_err(|e| Error::Invalid(e.to_string()))?);
        } else if estimator.needs_prediction() || est.is_none() {
            let need = estimator.needs_sigma();
            let p = if estimator.needs_prediction() {
                cam.render_into(&mut world.data, &mut img)?;
                let (local, sigma) = predictor.local_with_sigma(&img, tcp.translation.z, need, rng)?;
                predictions += 1;
                let pose = to_robot(&tcp, &local, h);
                match sigma {
                    Some(s) => Prediction::with_sigma(pose, sigma_to_robot(&tcp, &s)),
                    None => Prediction::new(pose),
                }
                .at_height(tcp.translation.z - h)
            } else {
                Prediction::new(est.unwrap_or(Pose2::new(tcp.translation.x, tcp.translation.y, yaw_of(&tcp.rotation))))
            };
            est = Some(estimator.update(&p));
        }
        let e = est.unwrap_or(Pose2::new(0.0, 0.0, 0.0));
        let b = &opt.bounds;
        let target = vertical(e.x.clamp(b[0], b[1]), e.y.clamp(b[2], b[3]), h, e.yaw);
        mv.retarget(world.commanded_pose(), target, &caps);
        let p = mv.advance(dt);
        world.step_toward(&p);
        steps += 1;
    }
    world.settle();
    Ok(ApproachResult {
        estimate: est.unwrap_or(Pose2::new(0.0, 0.0, 0.0)),
        tcp: world.true_tcp_pose(),
        steps,
        predictions,
        timed_out,
    })
}

/// Where every test approach starts: above the task space's centre at the start height, at the
/// training bottleneck's yaw (the same for every method, pose and bench).
pub fn test_start(ts: &crate::sim::settings::TaskSpace, bottleneck: &Pose) -> Pose {
    vertical(ts.center_x, ts.center_y, ts.start_height, yaw_of(&bottleneck.rotation))
}

/// How many of `poses` start with a first view that D's start distribution does not hold
/// ([`crate::learn::collect::DStart::covers`]), for the object of `setup`.
pub fn uncovered(
    cfg: &crate::learn::collect::CollectConfig,
    ts: &crate::sim::settings::TaskSpace,
    setup: &dyn crate::tasks::setup::Setup,
    poses: &[crate::tasks::env::ObjectPose],
) -> usize {
    let b = setup.bottleneck();
    let start = test_start(ts, &b);
    let (yr, by) = (cfg.d_start_yaw_deg.to_radians(), yaw_of(&b.rotation));
    poses.iter().filter(|p| !cfg.d_start.covers(ts, yr, by, setup.object_pose(), [p.x, p.y, p.yaw], &start)).count()
}

/// What a method's constructor gets from f's validation errors: the Prior σ (floored at 0.1 mm /
/// 0.1 mrad) and σ by height above the bottleneck.
pub fn method_context(v: &ValErrors) -> Context {
    let floor = |s: [f64; 3]| Sigma3::new(s[0].max(1e-4), s[1].max(1e-4), s[2].max(1e-4));
    Context {
        prior: floor([v.rms_x, v.rms_y, v.rms_yaw]),
        by_height: v.height_sigmas().into_iter().map(|(top, s)| (top, floor(s))).collect(),
    }
}

/// The last-inch correction: one prediction of g at the current pose (at h), then a straight
/// move to it. Returns the corrected estimate.
pub fn correct(world: &mut World, cam: &mut Camera, g: &Predictor, h: f64) -> Result<Pose2> {
    let tcp = world.tcp_pose();
    let mut img = vec![0u8; cam.image_len()];
    cam.render_into(&mut world.data, &mut img)?;
    let local = g.local(&img, tcp.translation.z)?;
    let est = to_robot(&tcp, &local, h);
    world.move_line(&vertical(est.x, est.y, h, est.yaw));
    Ok(est)
}
