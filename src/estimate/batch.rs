//! *Batch* estimation: at every step, the inverse-variance weighted mean of all predictions so
//! far, per dimension (paper eq. 1):
//!
//! x̄_t = Σ_{τ=0..t} (x̂_τ / σ̂_τ²) / Σ_{τ=0..t} (1 / σ̂_τ²)
//!
//! "Batch estimation then uses inverse-variance weighting to combine each x̂, which is the
//! optimal estimator under Gaussian uncertainty σ." With *Prior* σ (constant), the weights cancel
//! and this is the plain mean (as in the author's code, where Batch (Prior) is `np.mean`).
//!
//! Yaw is fused on the circle: sin θ̂ and cos θ̂ are each averaged with the yaw's weights
//! 1/σ̂_θ², then θ̄ = atan2(s̄, c̄) (protocol: "(code) angles fused in sin/cos space"). Predictions
//! at +179° and −179° thus give 180°, not 0°.
//!
//! The sums are kept as running totals, so an update is O(1) and gives the same result as
//! recomputing the batch from scratch each step.

use super::pose::{mean_direction, Pose2, Prediction, Sigma3};
use super::{Estimator, Uncertainty};

/// Running inverse-variance weighted mean of all predictions so far.
#[derive(Debug, Clone)]
pub struct Batch {
    source: Uncertainty,
    prior: Sigma3,
    /// Σ 1/σ² per dimension (x, y, yaw).
    w: [f64; 3],
    /// Σ x/σ², Σ y/σ², Σ sinθ/σθ², Σ cosθ/σθ².
    wx: f64,
    wy: f64,
    ws: f64,
    wc: f64,
    n: usize,
    current: Option<Pose2>,
}

impl Batch {
    /// Batch with per-image σ from `source`. `prior_sigma` is f's validation error: the σ of every
    /// prediction for [`Uncertainty::Prior`], and the fallback for a prediction with no σ.
    pub fn new(source: Uncertainty, prior_sigma: Sigma3) -> Self {
        Self { source, prior: prior_sigma, w: [0.0; 3], wx: 0.0, wy: 0.0, ws: 0.0, wc: 0.0, n: 0, current: None }
    }

    /// Number of predictions fused since the last reset.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True before the first update.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

impl Estimator for Batch {
    fn name(&self) -> &str {
        match self.source {
            Uncertainty::Prior => "Batch (Prior)",
            Uncertainty::Dropout => "Batch (Dropout)",
            Uncertainty::Predicted => "Batch (Predicted)",
        }
    }

    fn reset(&mut self) {
        *self = Self::new(self.source, self.prior);
    }

    fn update(&mut self, p: &Prediction) -> Pose2 {
        let sigma = self.source.sigma_for(p, &self.prior);
        let v = sigma.variances();
        let iw = [1.0 / v[0], 1.0 / v[1], 1.0 / v[2]];
        for (acc, add) in self.w.iter_mut().zip(iw) {
            *acc += add;
        }
        self.wx += iw[0] * p.pose.x;
        self.wy += iw[1] * p.pose.y;
        self.ws += iw[2] * p.pose.yaw.sin();
        self.wc += iw[2] * p.pose.yaw.cos();
        self.n += 1;
        // a zero resultant (exactly opposite, equally weighted yaws) has no direction:
        // keep the previous estimate's yaw (or this prediction's on the first step)
        let fallback = self.current.map_or(p.pose.yaw, |c| c.yaw);
        // Σw_θ > 0 always (variances are clamped ≤ VAR_MAX), so s̄/c̄ share the factor 1/Σw_θ
        // and atan2 of the raw sums equals atan2 of the means
        let est = Pose2::new(self.wx / self.w[0], self.wy / self.w[1], mean_direction(self.ws, self.wc, fallback));
        self.current = Some(est);
        est
    }

    fn estimate(&self) -> Option<Pose2> {
        self.current
    }

    fn needs_sigma(&self) -> Option<Uncertainty> {
        Some(self.source)
    }

    /// σ̄ = (Σ 1/σ̂²)^(-1/2) per dimension (the inverse-variance mean's own σ).
    fn sigma(&self) -> Option<Sigma3> {
        (self.n > 0).then(|| Sigma3::new(self.w[0].recip().sqrt(), self.w[1].recip().sqrt(), self.w[2].recip().sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRIOR: Sigma3 = Sigma3::new(0.01, 0.01, 0.1);

    fn p(x: f64, y: f64, yaw: f64, s: Sigma3) -> Prediction {
        Prediction::with_sigma(Pose2::new(x, y, yaw), s)
    }

    #[test]
    fn names() {
        assert_eq!(Batch::new(Uncertainty::Prior, PRIOR).name(), "Batch (Prior)");
        assert_eq!(Batch::new(Uncertainty::Dropout, PRIOR).name(), "Batch (Dropout)");
        assert_eq!(Batch::new(Uncertainty::Predicted, PRIOR).name(), "Batch (Predicted)");
    }

    #[test]
    fn first_update_is_the_prediction() {
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        assert_eq!(b.estimate(), None);
        assert!(b.is_empty());
        let e = b.update(&p(0.1, -0.2, 0.3, Sigma3::new(0.5, 0.5, 0.5)));
        assert!((e.x - 0.1).abs() < 1e-15 && (e.y + 0.2).abs() < 1e-15 && (e.yaw - 0.3).abs() < 1e-12);
        assert_eq!(b.len(), 1);
    }

    #[test]
    fn prior_is_plain_mean_and_ignores_per_image_sigma() {
        // Prior: constant σ → weights cancel. x: (1+2+6)/3 = 3; y: (0+3+0)/3 = 1.
        // The per-image σ = 1e-6 on the last one must be ignored.
        let mut b = Batch::new(Uncertainty::Prior, PRIOR);
        b.update(&Prediction::new(Pose2::new(1.0, 0.0, 0.1)));
        b.update(&Prediction::new(Pose2::new(2.0, 3.0, 0.2)));
        let e = b.update(&p(6.0, 0.0, 0.3, Sigma3::new(1e-6, 1e-6, 1e-6)));
        assert!((e.x - 3.0).abs() < 1e-12);
        assert!((e.y - 1.0).abs() < 1e-12);
        // yaw: atan2(mean sin, mean cos) of 0.1, 0.2, 0.3 = 0.2 by symmetry about 0.2
        assert!((e.yaw - 0.2).abs() < 1e-12);
        // σ̄ = σ/√3
        let s = b.sigma().unwrap();
        assert!((s.x - 0.01 / 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn inverse_variance_weights_hand_computed() {
        // x: x̂ = (1, 4), σ = (1, 2) → weights (1, 1/4): (1·1 + 4·0.25)/(1 + 0.25) = 2/1.25 = 1.6
        // y: x̂ = (0, 10), σ = (2, 1) → weights (1/4, 1): (0 + 10)/(1.25) = 8
        // yaw: θ̂ = (0, π/2), σθ = (1, 1) → equal: atan2(0.5, 0.5) = π/4
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        b.update(&p(1.0, 0.0, 0.0, Sigma3::new(1.0, 2.0, 1.0)));
        let e = b.update(&p(4.0, 10.0, std::f64::consts::FRAC_PI_2, Sigma3::new(2.0, 1.0, 1.0)));
        assert!((e.x - 1.6).abs() < 1e-12);
        assert!((e.y - 8.0).abs() < 1e-12);
        assert!((e.yaw - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // σ̄x = (1 + 1/4)^(-1/2) = 0.894427…
        assert!((b.sigma().unwrap().x - 1.25f64.recip().sqrt()).abs() < 1e-12);
    }

    #[test]
    fn yaw_weighting_hand_computed() {
        // θ̂ = (0, π/2) with σθ = (1, 0.5) → weights (1, 4):
        // s̄ ∝ 0·1 + 1·4 = 4, c̄ ∝ 1·1 + 0·4 = 1 → atan2(4, 1) = 1.325817…
        let mut b = Batch::new(Uncertainty::Predicted, PRIOR);
        b.update(&p(0.0, 0.0, 0.0, Sigma3::new(1.0, 1.0, 1.0)));
        let e = b.update(&p(0.0, 0.0, std::f64::consts::FRAC_PI_2, Sigma3::new(1.0, 1.0, 0.5)));
        assert!((e.yaw - 4f64.atan2(1.0)).abs() < 1e-12);
    }

    #[test]
    fn equal_variances_is_plain_mean() {
        let s = Sigma3::new(0.3, 0.3, 0.3);
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        let xs = [0.5, 1.5, -2.0, 4.0]; // mean = 4/4 = 1
        let mut e = Pose2::default();
        for &x in &xs {
            e = b.update(&p(x, 2.0 * x, 0.0, s));
        }
        assert!((e.x - 1.0).abs() < 1e-12);
        assert!((e.y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn huge_sigma_is_ignored() {
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        b.update(&p(1.0, 1.0, 0.1, Sigma3::new(0.01, 0.01, 0.01)));
        b.update(&p(3.0, 3.0, 0.3, Sigma3::new(0.01, 0.01, 0.01)));
        // outlier with σ = 1e6 (weight 1e-12 vs 1e4 each): estimate stays at the mean 2.0
        let e = b.update(&p(1000.0, -1000.0, -3.0, Sigma3::new(1e6, 1e6, 1e6)));
        assert!((e.x - 2.0).abs() < 1e-9);
        assert!((e.y - 2.0).abs() < 1e-9);
        assert!((e.yaw - 0.2).abs() < 1e-9);
        // infinite σ also ignored, no NaN
        let e = b.update(&p(1000.0, -1000.0, -3.0, Sigma3::new(f64::INFINITY, f64::NAN, f64::INFINITY)));
        assert!((e.x - 2.0).abs() < 1e-9 && (e.y - 2.0).abs() < 1e-9);
    }

    #[test]
    fn zero_sigma_dominates_without_nan() {
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        b.update(&p(1.0, 1.0, 0.1, Sigma3::new(0.01, 0.01, 0.01)));
        let e = b.update(&p(3.0, 3.0, 0.3, Sigma3::new(0.0, 0.0, 0.0)));
        assert!((e.x - 3.0).abs() < 1e-9 && (e.yaw - 0.3).abs() < 1e-9);
    }

    #[test]
    fn wraps_across_pi() {
        // +179° and −179°: s̄ = (sin179° + sin(−179°))/2 = 0, c̄ = cos179° < 0 → 180°, not 0°
        let mut b = Batch::new(Uncertainty::Prior, PRIOR);
        b.update(&Prediction::new(Pose2::new(0.0, 0.0, 179f64.to_radians())));
        let e = b.update(&Prediction::new(Pose2::new(0.0, 0.0, (-179f64).to_radians())));
        assert!(super::super::pose::angle_diff(e.yaw, std::f64::consts::PI).abs() < 1e-9, "yaw = {}", e.yaw);
    }

    #[test]
    fn missing_sigma_falls_back_to_prior() {
        // x̂ = (0, 3): first σ = prior 0.01 (missing), second σ = 0.02 → weights (1e4, 2.5e3):
        // (0 + 3·2500)/(12500) = 0.6
        let mut b = Batch::new(Uncertainty::Dropout, PRIOR);
        b.update(&Prediction::new(Pose2::new(0.0, 0.0, 0.0)));
        let e = b.update(&p(3.0, 0.0, 0.0, Sigma3::new(0.02, 0.02, 0.1)));
        assert!((e.x - 0.6).abs() < 1e-12);
    }

    #[test]
    fn reset_forgets() {
        let mut b = Batch::new(Uncertainty::Prior, PRIOR);
        b.update(&Prediction::new(Pose2::new(10.0, 0.0, 0.0)));
        b.reset();
        assert_eq!(b.estimate(), None);
        assert_eq!(b.sigma(), None);
        let e = b.update(&Prediction::new(Pose2::new(2.0, 0.0, 0.0)));
        assert!((e.x - 2.0).abs() < 1e-15);
        assert_eq!(b.name(), "Batch (Prior)");
    }
}
