//! The estimators that do no fusion: [`Oracle`] (the true bottleneck), [`FirstImage`] (the first
//! prediction, kept), [`VisualServoing`] (the current prediction only) and [`BestImage`] (the
//! single prediction with the lowest uncertainty seen so far, by Dropout or Predicted σ).
//!
//! Paper §IV-A: "*Best Image* continually deploys f(I) for all images, and uses the estimate with
//! the lowest uncertainty from all images captured so far (using *Dropout* or *Predicted*)."
//! "Lowest uncertainty" for a 3-D σ is a scalar score per image, the mean over the three
//! dimensions of σ̂_d² / σ_prior,d² (variance normalised by f's validation variance, so metres
//! and radians are comparable); the whole pose of the arg-min image is used (never x from one
//! image and yaw from another). This is the author's code's rule (protocol: facts marked (code)).
//! Ties keep the earliest image.

use super::pose::{Pose2, Prediction, Sigma3};
use super::{Estimator, Uncertainty};

/// Returns the true bottleneck pose it was given and ignores predictions: reveals the
/// controller's own error ("*Oracle* uses the ground-truth bottleneck to reveal the unavoidable
/// error in the position controller").
///
/// [`Estimator::reset`] forgets the truth (it changes every episode): call
/// [`Estimator::set_truth`] after each reset. Without a truth, `update` falls back to returning
/// the prediction and `estimate` is `None`.
#[derive(Debug, Clone, Default)]
pub struct Oracle {
    truth: Option<Pose2>,
}

impl Oracle {
    /// An oracle that knows `truth`.
    pub fn new(truth: Pose2) -> Self {
        Self { truth: Some(truth) }
    }

    /// An oracle not yet told the truth (see [`Estimator::set_truth`]).
    pub fn without_truth() -> Self {
        Self { truth: None }
    }
}

impl Estimator for Oracle {
    fn name(&self) -> &str {
        "Oracle"
    }
    fn reset(&mut self) {
        self.truth = None;
    }
    fn update(&mut self, p: &Prediction) -> Pose2 {
        self.truth.unwrap_or(p.pose)
    }
    fn estimate(&self) -> Option<Pose2> {
        self.truth
    }
    fn needs_sigma(&self) -> Option<Uncertainty> {
        None
    }
    fn needs_prediction(&self) -> bool {
        false
    }
    fn set_truth(&mut self, truth: Pose2) {
        self.truth = Some(truth);
    }
}

/// "*First Image* deploys f(I) only for the first image in the trajectory, and uses that same
/// estimate throughout the trajectory." Later predictions are ignored.
#[derive(Debug, Clone, Default)]
pub struct FirstImage {
    first: Option<Pose2>,
}

impl FirstImage {
    /// A fresh estimator.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Estimator for FirstImage {
    fn name(&self) -> &str {
        "First Image"
    }
    fn reset(&mut self) {
        self.first = None;
    }
    fn update(&mut self, p: &Prediction) -> Pose2 {
        *self.first.get_or_insert(p.pose)
    }
    fn estimate(&self) -> Option<Pose2> {
        self.first
    }
    fn needs_sigma(&self) -> Option<Uncertainty> {
        None
    }
    fn needs_prediction(&self) -> bool {
        self.first.is_none()
    }
}

/// "*Visual Servoing* continually deploys f(I) for all images, and uses the estimate only for the
/// current image without performing sequential estimation."
#[derive(Debug, Clone, Default)]
pub struct VisualServoing {
    current: Option<Pose2>,
}

impl VisualServoing {
    /// A fresh estimator.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Estimator for VisualServoing {
    fn name(&self) -> &str {
        "Visual Servoing"
    }
    fn reset(&mut self) {
        self.current = None;
    }
    fn update(&mut self, p: &Prediction) -> Pose2 {
        self.current = Some(p.pose);
        p.pose
    }
    fn estimate(&self) -> Option<Pose2> {
        self.current
    }
    fn needs_sigma(&self) -> Option<Uncertainty> {
        None
    }
}

/// The prediction with the lowest normalised uncertainty so far (see the module doc for the rule).
///
/// `source` must be [`Uncertainty::Dropout`] or [`Uncertainty::Predicted`] (the paper has no
/// "Best Image (Prior)": with a constant σ every image ties and this would be First Image). A
/// prediction arriving without `sigma` is scored with the prior σ (score 1.0).
#[derive(Debug, Clone)]
pub struct BestImage {
    source: Uncertainty,
    prior: Sigma3,
    prior_var: [f64; 3],
    best: Option<(f64, Pose2, Sigma3)>,
}

impl BestImage {
    /// Best Image with per-image σ from `source`; `prior_sigma` (f's validation error) normalises
    /// the three dimensions before they are averaged into one score.
    pub fn new(source: Uncertainty, prior_sigma: Sigma3) -> Self {
        Self { source, prior: prior_sigma, prior_var: prior_sigma.variances(), best: None }
    }

    /// Score of one σ: mean over dimensions of σ̂_d² / σ_prior,d².
    pub fn score(&self, sigma: &Sigma3) -> f64 {
        let v = sigma.variances();
        (0..3).map(|d| v[d] / self.prior_var[d]).sum::<f64>() / 3.0
    }

    /// σ of the currently selected image.
    pub fn best_sigma(&self) -> Option<Sigma3> {
        self.best.map(|(_, _, s)| s)
    }
}

impl Estimator for BestImage {
    fn name(&self) -> &str {
        match self.source {
            Uncertainty::Predicted => "Best Image (Predicted)",
            _ => "Best Image (Dropout)",
        }
    }
    fn reset(&mut self) {
        self.best = None;
    }
    fn update(&mut self, p: &Prediction) -> Pose2 {
        let sigma = p.sigma.unwrap_or(self.prior);
        let score = self.score(&sigma);
        match self.best {
            // only a strictly lower score replaces: ties keep the earlier image (scores are never
            // NaN, since every variance is clamped into [VAR_MIN, VAR_MAX])
            Some((best_score, pose, _)) if score >= best_score => pose,
            _ => {
                self.best = Some((score, p.pose, sigma));
                p.pose
            }
        }
    }
    fn estimate(&self) -> Option<Pose2> {
        self.best.map(|(_, pose, _)| pose)
    }
    fn needs_sigma(&self) -> Option<Uncertainty> {
        Some(self.source)
    }
    fn sigma(&self) -> Option<Sigma3> {
        self.best_sigma()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pred(x: f64, y: f64, yaw: f64) -> Prediction {
        Prediction::new(Pose2::new(x, y, yaw))
    }

    #[test]
    fn oracle_ignores_predictions() {
        let truth = Pose2::new(0.1, 0.2, 0.3);
        let mut o = Oracle::new(truth);
        assert_eq!(o.name(), "Oracle");
        assert_eq!(o.update(&pred(5.0, 5.0, 1.0)), truth);
        assert_eq!(o.update(&pred(-5.0, 0.0, -1.0)), truth);
        assert_eq!(o.estimate(), Some(truth));
        assert!(!o.needs_prediction());
        o.reset();
        assert_eq!(o.estimate(), None);
        // without a truth it falls back to the prediction
        assert_eq!(o.update(&pred(1.0, 2.0, 0.0)), Pose2::new(1.0, 2.0, 0.0));
        let t2 = Pose2::new(-0.1, 0.0, 0.0);
        o.set_truth(t2);
        assert_eq!(o.update(&pred(1.0, 2.0, 0.0)), t2);
    }

    #[test]
    fn first_image_keeps_first() {
        let mut f = FirstImage::new();
        assert_eq!(f.estimate(), None);
        assert!(f.needs_prediction());
        assert_eq!(f.update(&pred(1.0, 2.0, 0.5)), Pose2::new(1.0, 2.0, 0.5));
        assert!(!f.needs_prediction());
        assert_eq!(f.update(&pred(9.0, 9.0, 0.0)), Pose2::new(1.0, 2.0, 0.5));
        assert_eq!(f.estimate(), Some(Pose2::new(1.0, 2.0, 0.5)));
        f.reset();
        assert_eq!(f.estimate(), None);
        assert_eq!(f.update(&pred(3.0, 0.0, 0.0)), Pose2::new(3.0, 0.0, 0.0));
    }

    #[test]
    fn visual_servoing_tracks_current() {
        let mut v = VisualServoing::new();
        assert_eq!(v.update(&pred(1.0, 0.0, 0.0)), Pose2::new(1.0, 0.0, 0.0));
        assert_eq!(v.update(&pred(2.0, 0.0, 0.0)), Pose2::new(2.0, 0.0, 0.0));
        assert_eq!(v.estimate(), Some(Pose2::new(2.0, 0.0, 0.0)));
        v.reset();
        assert_eq!(v.estimate(), None);
    }

    #[test]
    fn best_image_uses_normalised_mean_score() {
        // prior σ = (0.01 m, 0.01 m, 0.1 rad) → prior variances (1e-4, 1e-4, 1e-2)
        let prior = Sigma3::new(0.01, 0.01, 0.1);
        let mut b = BestImage::new(Uncertainty::Dropout, prior);
        assert_eq!(b.name(), "Best Image (Dropout)");
        assert_eq!(b.needs_sigma(), Some(Uncertainty::Dropout));
        // A: σ = (0.01, 0.01, 0.2) → ratios (1, 1, 4) → score 2
        let a = Prediction::with_sigma(Pose2::new(1.0, 0.0, 0.0), Sigma3::new(0.01, 0.01, 0.2));
        // B: σ = (0.02, 0.02, 0.05) → ratios (4, 4, 0.25) → score 2.75 (better yaw, but worse overall)
        let bb = Prediction::with_sigma(Pose2::new(2.0, 0.0, 0.0), Sigma3::new(0.02, 0.02, 0.05));
        // C: σ = (0.005, 0.01, 0.1) → ratios (0.25, 1, 1) → score 0.75 (best)
        let c = Prediction::with_sigma(Pose2::new(3.0, 0.0, 0.0), Sigma3::new(0.005, 0.01, 0.1));
        assert!((b.score(&a.sigma.unwrap()) - 2.0).abs() < 1e-12);
        assert!((b.score(&bb.sigma.unwrap()) - 2.75).abs() < 1e-12);
        assert!((b.score(&c.sigma.unwrap()) - 0.75).abs() < 1e-12);
        assert_eq!(b.update(&a).x, 1.0); // first image is the best so far
        assert_eq!(b.update(&bb).x, 1.0); // 2.75 > 2 → keep A
        assert_eq!(b.update(&c).x, 3.0); // 0.75 < 2 → C
        assert_eq!(b.update(&a).x, 3.0);
        assert_eq!(b.sigma(), Some(Sigma3::new(0.005, 0.01, 0.1)));
        b.reset();
        assert_eq!(b.estimate(), None);
        assert_eq!(b.update(&bb).x, 2.0);
    }

    #[test]
    fn best_image_ties_keep_earliest() {
        let s = Sigma3::new(0.01, 0.01, 0.1);
        let mut b = BestImage::new(Uncertainty::Predicted, s);
        assert_eq!(b.name(), "Best Image (Predicted)");
        b.update(&Prediction::with_sigma(Pose2::new(1.0, 0.0, 0.0), s));
        assert_eq!(b.update(&Prediction::with_sigma(Pose2::new(2.0, 0.0, 0.0), s)).x, 1.0);
    }

    #[test]
    fn best_image_huge_and_nan_sigma_never_win() {
        let prior = Sigma3::new(0.01, 0.01, 0.1);
        let mut b = BestImage::new(Uncertainty::Dropout, prior);
        b.update(&Prediction::with_sigma(Pose2::new(1.0, 0.0, 0.0), prior));
        let huge = Sigma3::new(1e6, 1e6, 1e6);
        assert_eq!(b.update(&Prediction::with_sigma(Pose2::new(9.0, 0.0, 0.0), huge)).x, 1.0);
        let nan = Sigma3::new(f64::NAN, 0.0, 0.0);
        // NaN σ → VAR_MAX → huge score, not selected
        assert_eq!(b.update(&Prediction::with_sigma(Pose2::new(8.0, 0.0, 0.0), nan)).x, 1.0);
    }
}
