//! *Filtering (Height)*, a method the paper does not have: Filtering's inverse-variance fusion
//! with each image's σ read off f's validation error at the camera's height above the
//! bottleneck (f's validation set binned by height, see [`Context::by_height`]). It is the
//! example of a method added to the harness: this file plus one line in [`super::registry`].
//!
//! Why: the paper notes that far images are less certain, and this harness's Table I traces
//! Filtering (Prior)'s failures to far views weighed like near ones (Prior gives every image the
//! same σ). With σ(h), the first, far image no longer anchors the estimate; the filter also
//! starts from σ̄_0 = σ(h_0) rather than the overall Prior. Where the bins are missing (a network
//! trained before they were measured) or a prediction carries no height, it is Filtering (Prior).

use super::registry::Context;
use super::{Estimator, Filtering, Pose2, Prediction, Sigma3, Uncertainty};

/// Filtering with σ = f's validation error at the image's height.
#[derive(Debug, Clone)]
pub struct HeightFiltering {
    prior: Sigma3,
    bins: Vec<(f64, Sigma3)>,
    inner: Option<Filtering>,
}

impl HeightFiltering {
    /// From f's validation errors (the Prior σ and the height bins).
    pub fn new(ctx: &Context) -> Self {
        Self { prior: ctx.prior, bins: ctx.by_height.clone(), inner: None }
    }

    /// σ at `height` m above the bottleneck: the bin that holds it (the last is open above).
    pub fn sigma_at(&self, height: Option<f64>) -> Sigma3 {
        match height {
            Some(h) if !self.bins.is_empty() => {
                self.bins.iter().find(|(top, _)| h < *top).or(self.bins.last()).map(|b| b.1).unwrap_or(self.prior)
            }
            _ => self.prior,
        }
    }
}

impl Estimator for HeightFiltering {
    fn name(&self) -> &str {
        "Filtering (Height)"
    }

    fn reset(&mut self) {
        self.inner = None;
    }

    fn update(&mut self, p: &Prediction) -> Pose2 {
        let s = self.sigma_at(p.height);
        let inner = self.inner.get_or_insert_with(|| Filtering::new(Uncertainty::Predicted, s));
        inner.update(&Prediction { sigma: Some(s), ..*p })
    }

    fn estimate(&self) -> Option<Pose2> {
        self.inner.as_ref().and_then(|f| f.estimate())
    }

    fn needs_sigma(&self) -> Option<Uncertainty> {
        // Its σ comes from the height, not from MC dropout or the σ network.
        Some(Uncertainty::Prior)
    }

    fn sigma(&self) -> Option<Sigma3> {
        self.inner.as_ref().and_then(|f| f.sigma())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> Context {
        let s = |m: f64| Sigma3::new(m, m, 0.05);
        Context { prior: s(0.01), by_height: vec![(0.05, s(0.002)), (0.2, s(0.01)), (0.4, s(0.05))] }
    }

    #[test]
    fn sigma_follows_the_bins() {
        let f = HeightFiltering::new(&ctx());
        assert_eq!(f.sigma_at(Some(0.01)).x, 0.002);
        assert_eq!(f.sigma_at(Some(0.1)).x, 0.01);
        assert_eq!(f.sigma_at(Some(0.9)).x, 0.05, "the last bin is open above");
        assert_eq!(f.sigma_at(None).x, 0.01, "no height: the prior");
    }

    #[test]
    fn a_far_wrong_image_weighs_little_against_near_ones() {
        let mut f = HeightFiltering::new(&ctx());
        // Far (0.35 m) and 4 cm off, then three near images at the truth.
        f.update(&Prediction::new(Pose2::new(0.04, 0.0, 0.0)).at_height(0.35));
        let mut last = Pose2::new(0.0, 0.0, 0.0);
        for _ in 0..3 {
            last = f.update(&Prediction::new(Pose2::new(0.0, 0.0, 0.0)).at_height(0.02));
        }
        assert!(last.x.abs() < 0.001, "{}", last.x);
        // Filtering (Prior) averages them: 1 cm off.
        let mut p = Filtering::new(Uncertainty::Prior, ctx().prior);
        p.update(&Prediction::new(Pose2::new(0.04, 0.0, 0.0)));
        let mut lp = Pose2::new(0.0, 0.0, 0.0);
        for _ in 0..3 {
            lp = p.update(&Prediction::new(Pose2::new(0.0, 0.0, 0.0)));
        }
        assert!((lp.x - 0.01).abs() < 1e-9, "{}", lp.x);
        f.reset();
        assert_eq!(f.estimate(), None);
    }
}
