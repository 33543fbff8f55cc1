//! *Filtering*: recursive inverse-variance fusion of the previous estimate with the current
//! prediction, per dimension (paper eqs. 2–3):
//!
//! x̄_t = (x̄_{t−1}/σ̄_{t−1}² + x̂_t/σ̂_t²) / (1/σ̄_{t−1}² + 1/σ̂_t²),
//! σ̄_t² = 1 / (1/σ̄_{t−1}² + 1/σ̂_t²),
//!
//! "where the initial x̄_0 is set to x̂_0, and the initial σ̄_0 is set to the *Prior* uncertainty
//! […] derived from a Kalman filter with zero process noise". It is computed in the equivalent
//! Kalman-gain form K = σ̄²/(σ̄² + σ̂²), x̄ ← x̄ + K(x̂ − x̄), σ̄² ← (1 − K)σ̄², which stays exact
//! when one variance is huge.
//!
//! Initialisation follows the paper: σ̄_0 = Prior σ for every uncertainty source, so with Dropout
//! or Predicted the first image's own σ̂_0 is not used. (The author's code instead initialises
//! σ̄_0 with σ̂_0 for those two; for Filtering (Prior) the two agree.)
//!
//! Yaw: the state is an angle θ̄ with variance σ̄_θ². Each step fuses sin θ̄ with sin θ̂ and cos θ̄
//! with cos θ̂, both with the yaw gain K_θ, then θ̄ = atan2(s̄, c̄) (as the author's code does).
//! Because θ̄ is stored as an angle, the fused (s̄, c̄) is projected back onto the unit circle
//! before the next step.
//!
//! Filtering (Prior) vs Batch (Prior): with a constant σ the recursion gives weights
//! 1/σ², 1/σ², …, i.e. the same plain mean for x and y as Batch (Prior), up to floating-point
//! rounding, since σ̄_0 = Prior = σ̂_0. The two differ only in yaw: Batch averages the raw
//! sin/cos of all predictions; Filtering renormalises the fused (s̄, c̄) every step. The
//! difference is second order in the yaw spread, and zero for the first two predictions. This
//! fits Table I, where Batch (Prior) and Filtering (Prior) have the same mean position error
//! (5.2 mm) and differ only in orientation (5.8° vs 5.7°). With Dropout/Predicted the filter also
//! differs through σ̄_0 = Prior instead of σ̂_0.

use super::pose::{mean_direction, Pose2, Prediction, Sigma3, VAR_MIN};
use super::{Estimator, Uncertainty};

/// Recursive inverse-variance fusion (zero-process-noise Kalman filter), per dimension.
#[derive(Debug, Clone)]
pub struct Filtering {
    source: Uncertainty,
    prior: Sigma3,
    /// Current estimate and its variances (x, y, yaw); `None` before the first update.
    state: Option<(Pose2, [f64; 3])>,
}

impl Filtering {
    /// Filtering with per-image σ from `source`; `prior_sigma` (f's validation error) is σ̄_0,
    /// the σ of every prediction for [`Uncertainty::Prior`], and the fallback for a prediction
    /// with no σ.
    pub fn new(source: Uncertainty, prior_sigma: Sigma3) -> Self {
        Self { source, prior: prior_sigma, state: None }
    }
}

impl Estimator for Filtering {
    fn name(&self) -> &str {
        match self.source {
            Uncertainty::Prior => "Filtering (Prior)",
            Uncertainty::Dropout => "Filtering (Dropout)",
            Uncertainty::Predicted => "Filtering (Predicted)",
        }
    }

    fn reset(&mut self) {
        self.state = None;
    }

    fn update(&mut self, p: &Prediction) -> Pose2 {
        let Some((est, var)) = self.state else {
            // x̄_0 = x̂_0, σ̄_0 = Prior σ (paper, after eq. 3)
            self.state = Some((p.pose, self.prior.variances()));
            return p.pose;
        };
        let meas = self.source.sigma_for(p, &self.prior).variances();
        let k: [f64; 3] = std::array::from_fn(|d| var[d] / (var[d] + meas[d]));
        let x = est.x + k[0] * (p.pose.x - est.x);
        let y = est.y + k[1] * (p.pose.y - est.y);
        let (s0, c0) = est.yaw.sin_cos();
        let (s1, c1) = p.pose.yaw.sin_cos();
        let s = s0 + k[2] * (s1 - s0);
        let c = c0 + k[2] * (c1 - c0);
        let yaw = mean_direction(s, c, est.yaw);
        // σ̄² ← (1 − K)σ̄² = σ̄²σ̂²/(σ̄² + σ̂²) = 1/(1/σ̄² + 1/σ̂²)
        // written as σ̄²σ̂²/(σ̄² + σ̂²) so that it stays ≥ min(σ̄², σ̂²)/2 > 0 even when K rounds to 1
        let new_var: [f64; 3] = std::array::from_fn(|d| (var[d] * meas[d] / (var[d] + meas[d])).max(VAR_MIN));
        let new = Pose2::new(x, y, yaw);
        self.state = Some((new, new_var));
        new
    }

    fn estimate(&self) -> Option<Pose2> {
        self.state.map(|(e, _)| e)
    }

    fn needs_sigma(&self) -> Option<Uncertainty> {
        Some(self.source)
    }

    /// σ̄_t, the filter's own standard deviation per dimension.
    fn sigma(&self) -> Option<Sigma3> {
        self.state.map(|(_, v)| Sigma3::new(v[0].sqrt(), v[1].sqrt(), v[2].sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::super::batch::Batch;
    use super::super::pose::angle_diff;
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    const PRIOR: Sigma3 = Sigma3::new(0.01, 0.01, 0.1);

    fn p(x: f64, y: f64, yaw: f64, s: Sigma3) -> Prediction {
        Prediction::with_sigma(Pose2::new(x, y, yaw), s)
    }

    #[test]
    fn names() {
        assert_eq!(Filtering::new(Uncertainty::Prior, PRIOR).name(), "Filtering (Prior)");
        assert_eq!(Filtering::new(Uncertainty::Dropout, PRIOR).name(), "Filtering (Dropout)");
        assert_eq!(Filtering::new(Uncertainty::Predicted, PRIOR).name(), "Filtering (Predicted)");
    }

    #[test]
    fn first_update_sets_prior_variance_and_ignores_its_own_sigma() {
        let mut f = Filtering::new(Uncertainty::Dropout, PRIOR);
        assert_eq!(f.estimate(), None);
        let e = f.update(&p(0.1, 0.2, 0.3, Sigma3::new(5.0, 5.0, 5.0)));
        assert_eq!(e, Pose2::new(0.1, 0.2, 0.3));
        let s = f.sigma().unwrap();
        assert!((s.x - 0.01).abs() < 1e-15 && (s.yaw - 0.1).abs() < 1e-15);
    }

    #[test]
    fn kalman_steps_hand_computed() {
        // Prior σ = 1 → σ̄0² = 1, x̄0 = 0.
        // Step 1: x̂ = 3, σ̂ = 1: K = 1/(1+1) = 0.5 → x̄ = 1.5, σ̄² = 0.5.
        // Step 2: x̂ = 0, σ̂ = 1: K = 0.5/1.5 = 1/3 → x̄ = 1.5 − 1.5/3 = 1.0, σ̄² = 1/3.
        // Step 3: x̂ = 5, σ̂ = 2 (σ̂² = 4): K = (1/3)/(1/3 + 4) = 1/13 → x̄ = 1 + 4/13, σ̄² = (12/13)(1/3) = 4/13.
        let prior = Sigma3::new(1.0, 1.0, 1.0);
        let mut f = Filtering::new(Uncertainty::Predicted, prior);
        f.update(&p(0.0, 0.0, 0.0, Sigma3::new(9.0, 9.0, 9.0)));
        let e = f.update(&p(3.0, 0.0, 0.0, Sigma3::new(1.0, 1.0, 1.0)));
        assert!((e.x - 1.5).abs() < 1e-12);
        assert!((f.sigma().unwrap().x.powi(2) - 0.5).abs() < 1e-12);
        let e = f.update(&p(0.0, 0.0, 0.0, Sigma3::new(1.0, 1.0, 1.0)));
        assert!((e.x - 1.0).abs() < 1e-12);
        assert!((f.sigma().unwrap().x.powi(2) - 1.0 / 3.0).abs() < 1e-12);
        let e = f.update(&p(5.0, 0.0, 0.0, Sigma3::new(2.0, 2.0, 2.0)));
        assert!((e.x - (1.0 + 4.0 / 13.0)).abs() < 1e-12);
        assert!((f.sigma().unwrap().x.powi(2) - 4.0 / 13.0).abs() < 1e-12);
    }

    #[test]
    fn yaw_fused_in_sin_cos_hand_computed() {
        // σ̄0θ = prior 1, θ̄0 = 0. Step: θ̂ = π/2, σ̂θ = 1 → K = 0.5:
        // s = 0 + 0.5·(1 − 0) = 0.5, c = 1 + 0.5·(0 − 1) = 0.5 → atan2(0.5, 0.5) = π/4.
        let prior = Sigma3::new(1.0, 1.0, 1.0);
        let mut f = Filtering::new(Uncertainty::Dropout, prior);
        f.update(&p(0.0, 0.0, 0.0, prior));
        let e = f.update(&p(0.0, 0.0, FRAC_PI_2, prior));
        assert!((e.yaw - PI / 4.0).abs() < 1e-12);
        // Next: θ̂ = π/2 again, σ̄² = 0.5 → K = 0.5/1.5 = 1/3; from the unit vector at π/4:
        // s = √½ + (1 − √½)/3, c = √½ − √½/3 = (2/3)√½.
        let r = 0.5f64.sqrt();
        let e = f.update(&p(0.0, 0.0, FRAC_PI_2, prior));
        let expect = (r + (1.0 - r) / 3.0).atan2(2.0 * r / 3.0);
        assert!((e.yaw - expect).abs() < 1e-12);
    }

    #[test]
    fn wraps_across_pi() {
        // +179° then −179°, Prior: K = 0.5: s = 0, c = cos179° → 180°, not 0°
        let mut f = Filtering::new(Uncertainty::Prior, PRIOR);
        f.update(&Prediction::new(Pose2::new(0.0, 0.0, 179f64.to_radians())));
        let e = f.update(&Prediction::new(Pose2::new(0.0, 0.0, (-179f64).to_radians())));
        assert!(angle_diff(e.yaw, PI).abs() < 1e-9, "yaw = {}", e.yaw);
        // and a long alternating run stays near 180°
        for i in 0..50 {
            let deg = if i % 2 == 0 { 178.0 } else { -178.0f64 };
            f.update(&Prediction::new(Pose2::new(0.0, 0.0, deg.to_radians())));
        }
        assert!(angle_diff(f.estimate().unwrap().yaw, PI).abs() < 2f64.to_radians());
    }

    #[test]
    fn equal_variances_is_plain_mean() {
        // Prior: weights all 1/σ² → running mean: (0.5 + 1.5 − 2 + 4)/4 = 1
        let mut f = Filtering::new(Uncertainty::Prior, PRIOR);
        let mut e = Pose2::default();
        for &x in &[0.5, 1.5, -2.0, 4.0] {
            e = f.update(&Prediction::new(Pose2::new(x, -x, 0.0)));
        }
        assert!((e.x - 1.0).abs() < 1e-12 && (e.y + 1.0).abs() < 1e-12);
        // σ̄² = σ²/4 → σ̄ = σ/2
        assert!((f.sigma().unwrap().x - 0.005).abs() < 1e-15);
    }

    #[test]
    fn prior_filtering_equals_prior_batch_in_position() {
        // documented equivalence: identical x, y; yaw differs only by the per-step renormalisation
        let mut f = Filtering::new(Uncertainty::Prior, PRIOR);
        let mut b = Batch::new(Uncertainty::Prior, PRIOR);
        let mut max_yaw_gap: f64 = 0.0;
        for i in 0..40 {
            let t = i as f64;
            let q = Prediction::new(Pose2::new((0.7 * t).sin() * 0.02, (1.3 * t).cos() * 0.03, (0.9 * t).sin() * 0.5));
            let ef = f.update(&q);
            let eb = b.update(&q);
            assert!((ef.x - eb.x).abs() < 1e-12 && (ef.y - eb.y).abs() < 1e-12);
            max_yaw_gap = max_yaw_gap.max(angle_diff(ef.yaw, eb.yaw).abs());
            if i < 2 {
                assert!(angle_diff(ef.yaw, eb.yaw).abs() < 1e-12);
            }
        }
        // second-order in the spread (±0.5 rad): small but not zero
        assert!(max_yaw_gap > 1e-6 && max_yaw_gap < 0.05, "gap = {max_yaw_gap}");
    }

    #[test]
    fn huge_sigma_is_ignored() {
        let mut f = Filtering::new(Uncertainty::Dropout, PRIOR);
        f.update(&p(1.0, 1.0, 0.2, PRIOR));
        let e = f.update(&p(1000.0, -1000.0, -3.0, Sigma3::new(1e6, 1e6, 1e6)));
        assert!((e.x - 1.0).abs() < 1e-9 && (e.y - 1.0).abs() < 1e-9 && (e.yaw - 0.2).abs() < 1e-9);
        let e = f.update(&p(1000.0, -1000.0, -3.0, Sigma3::new(f64::INFINITY, f64::NAN, f64::INFINITY)));
        assert!((e.x - 1.0).abs() < 1e-9 && (e.y - 1.0).abs() < 1e-9 && (e.yaw - 0.2).abs() < 1e-9);
    }

    #[test]
    fn zero_sigma_snaps_without_nan() {
        let mut f = Filtering::new(Uncertainty::Dropout, PRIOR);
        f.update(&p(1.0, 1.0, 0.2, PRIOR));
        let e = f.update(&p(3.0, 3.0, 0.4, Sigma3::new(0.0, 0.0, 0.0)));
        assert!((e.x - 3.0).abs() < 1e-9 && (e.yaw - 0.4).abs() < 1e-9);
        let e = f.update(&p(5.0, 5.0, 0.6, PRIOR));
        assert!(e.x.is_finite() && (e.x - 3.0).abs() < 1e-6);
    }

    #[test]
    fn reset_forgets() {
        let mut f = Filtering::new(Uncertainty::Prior, PRIOR);
        f.update(&Prediction::new(Pose2::new(10.0, 0.0, 0.0)));
        f.update(&Prediction::new(Pose2::new(12.0, 0.0, 0.0)));
        f.reset();
        assert_eq!(f.estimate(), None);
        assert_eq!(f.update(&Prediction::new(Pose2::new(2.0, 0.0, 0.1))), Pose2::new(2.0, 0.0, 0.1));
        assert!((f.sigma().unwrap().x - 0.01).abs() < 1e-15);
    }
}
