//! Planar poses, per-dimension standard deviations and single-image predictions: the values the
//! estimators consume and produce. A bottleneck pose is 3-D here (horizontal `x`, `y` in metres
//! and the vertical-axis `yaw` in radians) because the end-effector is kept pointing down and the
//! bottleneck height `h` is fixed (paper §III; protocol "Frames and state"). Also the small angle
//! and variance helpers the fusion code shares.

use nalgebra::{Isometry2, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Smallest variance an estimator will divide by. A σ of exactly 0 (or a negative one) is
/// treated as this, i.e. as "practically certain", instead of producing `inf`/`NaN` weights.
pub const VAR_MIN: f64 = 1e-24;
/// Largest variance an estimator will use. A σ of `inf` or `NaN` is treated as this, i.e. as
/// "carries no information": its inverse-variance weight is ~1e-24, negligible next to any real one.
pub const VAR_MAX: f64 = 1e24;

/// A planar pose: horizontal position (m) and yaw about the vertical axis (rad).
///
/// Used for the bottleneck in the robot frame R (what estimators fuse) or, before the caller's
/// transform T_RB = T_RE·T_EB, in the end-effector frame E.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Horizontal x, metres.
    pub x: f64,
    /// Horizontal y, metres.
    pub y: f64,
    /// Yaw about the vertical axis, radians. Estimators return it in [-π, π].
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its three components.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// `(x, y, yaw)` as a column vector.
    pub fn to_vector(&self) -> Vector3<f64> {
        Vector3::new(self.x, self.y, self.yaw)
    }

    /// From a `(x, y, yaw)` column vector.
    pub fn from_vector(v: &Vector3<f64>) -> Self {
        Self::new(v[0], v[1], v[2])
    }

    /// As a planar rigid transform (rotation by `yaw`, then translation by `(x, y)`).
    pub fn to_isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.yaw)
    }

    /// From a planar rigid transform; yaw in (-π, π].
    pub fn from_isometry(iso: &Isometry2<f64>) -> Self {
        Self::new(iso.translation.x, iso.translation.y, iso.rotation.angle())
    }

    /// Planar composition `self · other` (e.g. T_RB = T_RE · T_EB with `self` = T_RE).
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        Self::from_isometry(&(self.to_isometry() * other.to_isometry()))
    }

    /// Euclidean distance between the horizontal positions, metres.
    pub fn position_error(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Absolute yaw difference on the circle, radians in [0, π].
    pub fn yaw_error(&self, other: &Pose2) -> f64 {
        angle_diff(self.yaw, other.yaw).abs()
    }
}

/// Per-dimension standard deviations (σx, σy in metres, σθ in radians) of a Gaussian on a
/// [`Pose2`]; dimensions are treated as independent throughout (protocol: "per-dimension variances").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sigma3 {
    /// σ of x, metres.
    pub x: f64,
    /// σ of y, metres.
    pub y: f64,
    /// σ of yaw, radians.
    pub yaw: f64,
}

impl Sigma3 {
    /// Standard deviations from their three components.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// From per-dimension variances (σ² values, e.g. a validation MSE per dimension).
    pub fn from_variances(var_x: f64, var_y: f64, var_yaw: f64) -> Self {
        Self::new(var_x.max(0.0).sqrt(), var_y.max(0.0).sqrt(), var_yaw.max(0.0).sqrt())
    }

    /// `[σx², σy², σθ²]`, each clamped into [[`VAR_MIN`], [`VAR_MAX`]] (`NaN` → `VAR_MAX`).
    pub fn variances(&self) -> [f64; 3] {
        [sanitize_var(self.x), sanitize_var(self.y), sanitize_var(self.yaw)]
    }
}

/// One prediction of f for one image, already transformed by the caller into the ROBOT frame
/// (T_RB = T_RE·T_EB), with the per-image σ when it was computed (Dropout or Predicted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Predicted bottleneck pose in the robot frame.
    pub pose: Pose2,
    /// Per-image σ from MC Dropout or the σ-regressor; `None` when not computed.
    pub sigma: Option<Sigma3>,
    /// Height of the camera's tcp above the bottleneck when the image was taken, m (`None` when
    /// the caller does not know it).
    pub height: Option<f64>,
}

impl Prediction {
    /// A prediction without per-image uncertainty.
    pub const fn new(pose: Pose2) -> Self {
        Self { pose, sigma: None, height: None }
    }

    /// A prediction with its per-image uncertainty.
    pub const fn with_sigma(pose: Pose2, sigma: Sigma3) -> Self {
        Self { pose, sigma: Some(sigma), height: None }
    }

    /// The same prediction, taken `height` m above the bottleneck.
    pub const fn at_height(self, height: f64) -> Self {
        Self { height: Some(height), ..self }
    }
}

/// Wraps an angle into (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Signed shortest difference `a − b` on the circle, in (-π, π].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// σ → variance clamped into [`VAR_MIN`, `VAR_MAX`]; `NaN`/`inf` → `VAR_MAX` (ignored).
pub(crate) fn sanitize_var(sigma: f64) -> f64 {
    if !sigma.is_finite() {
        return VAR_MAX;
    }
    (sigma * sigma).clamp(VAR_MIN, VAR_MAX)
}

/// `atan2(s, c)`, or `fallback` when the resultant `(c, s)` is too short for a direction
/// (e.g. two equally weighted, exactly opposite yaws).
pub(crate) fn mean_direction(s: f64, c: f64, fallback: f64) -> f64 {
    if s.hypot(c) < 1e-12 {
        fallback
    } else {
        s.atan2(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12); // 3π ≡ π, and π is kept (half-open at -π)
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn angle_diff_across_pi() {
        // 179° − (−179°) = 358° ≡ −2°
        let d = angle_diff(179f64.to_radians(), (-179f64).to_radians());
        assert!((d - (-2f64).to_radians()).abs() < 1e-12);
    }

    #[test]
    fn compose_matches_hand_computation() {
        // T_RE = (1, 2, 90°), T_EB = (0.5, 0, 10°): rotating (0.5, 0) by 90° gives (0, 0.5),
        // so T_RB = (1 + 0, 2 + 0.5, 100°).
        let t_re = Pose2::new(1.0, 2.0, 90f64.to_radians());
        let t_eb = Pose2::new(0.5, 0.0, 10f64.to_radians());
        let t_rb = t_re.compose(&t_eb);
        assert!((t_rb.x - 1.0).abs() < 1e-12);
        assert!((t_rb.y - 2.5).abs() < 1e-12);
        assert!((t_rb.yaw - 100f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn errors() {
        // (0,0) vs (0.003, 0.004): 3-4-5 triangle → 5 mm
        let a = Pose2::new(0.0, 0.0, 179f64.to_radians());
        let b = Pose2::new(0.003, 0.004, (-179f64).to_radians());
        assert!((a.position_error(&b) - 0.005).abs() < 1e-12);
        assert!((a.yaw_error(&b) - 2f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn variance_sanitising() {
        let s = Sigma3::new(0.0, f64::INFINITY, f64::NAN);
        assert_eq!(s.variances(), [VAR_MIN, VAR_MAX, VAR_MAX]);
        let s = Sigma3::from_variances(4.0, 9.0, 0.25);
        assert_eq!(s, Sigma3::new(2.0, 3.0, 0.5));
        assert_eq!(s.variances(), [4.0, 9.0, 0.25]);
    }

    #[test]
    fn vector_round_trip() {
        let p = Pose2::new(0.1, -0.2, 0.3);
        assert_eq!(Pose2::from_vector(&p.to_vector()), p);
    }
}
