//! Bottleneck estimators: how a stream of per-image predictions (and their uncertainty) becomes
//! the pose the arm moves toward. Pure math on nalgebra; no MuJoCo.
//!
//! The eleven methods of the paper's Table I and this harness's own, each an [`Estimator`] with
//! one line in [`registry::REGISTRY`] (a new method is one file plus that line), named by
//! [`Method`]:
//!
//! | [`Method`] | type | σ it needs per image |
//! | --- | --- | --- |
//! | Oracle | [`Oracle`] | none (no prediction at all) |
//! | First Image | [`FirstImage`] | none |
//! | Best Image (Dropout / Predicted) | [`BestImage`] | Dropout / Predicted |
//! | Visual Servoing | [`VisualServoing`] | none |
//! | Batch (Prior / Dropout / Predicted) | [`Batch`] | none / Dropout / Predicted |
//! | Filtering (Prior / Dropout / Predicted) | [`Filtering`] | none / Dropout / Predicted |
//!
//! Caller contract: every [`Prediction`] is already in the robot frame (T_RB = T_RE·T_EB), one per
//! image, in time order; [`Estimator::needs_sigma`] tells whether to run MC dropout or the
//! σ-regressor for that image and put the result in [`Prediction::sigma`]. σ values are standard
//! deviations (metres, metres, radians); the Prior σ given to [`Method::build`] is f's validation
//! error per dimension (if you have the validation MSE, pass [`Sigma3::from_variances`]). A
//! missing per-image σ falls back to the Prior σ. σ = 0 is clamped to [`VAR_MIN`] and
//! σ = ∞/NaN to [`VAR_MAX`] (ignored), so no estimator ever returns NaN for finite poses.
//!
//! Semantics and the passages they follow are documented per module: [`simple`] (Oracle, First
//! Image, Visual Servoing, Best Image), [`batch`], [`filter`]. Yaw is always fused on the circle
//! (sin/cos), so +179° and −179° fuse to 180°. [`stats`] has the Wilson interval and
//! [`Summary`] the benches use.

pub mod batch;
pub mod filter;
pub mod height;
pub mod pose;
pub mod registry;
pub mod simple;
pub mod stats;

pub use batch::Batch;
pub use filter::Filtering;
pub use pose::{angle_diff, wrap_angle, Pose2, Prediction, Sigma3, VAR_MAX, VAR_MIN};
pub use simple::{BestImage, FirstImage, Oracle, VisualServoing};
pub use stats::{wilson95, wilson_interval, Summary, Z95};

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Errors of this module.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EstimateError {
    /// A method name that is none of the registered ones.
    #[error("unknown estimation method {0:?} (expected one of: {names})", names = Method::all().iter().map(|m| m.name()).collect::<Vec<_>>().join(", "))]
    UnknownMethod(String),
    /// A user method that cannot be registered (its slug or name).
    #[error("{0}")]
    BadMethod(String),
    /// A user's estimator failed or returned something that is not an estimate.
    #[error("estimator {method:?} failed: {message}")]
    User {
        /// Its display name.
        method: String,
        /// What went wrong (the user's exception, or what was wrong with the value).
        message: String,
    },
}

/// Where the σ of each prediction comes from (paper §III-D, "Estimating Uncertainty").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Uncertainty {
    /// f's validation error as a constant σ for every prediction (given at construction).
    Prior,
    /// MC Dropout: σ = std of repeated predictions with dropout kept on at inference.
    Dropout,
    /// A small network trained on f's validation errors maps the predicted pose to σ.
    Predicted,
}

impl Uncertainty {
    /// All three, in the paper's order.
    pub const fn all() -> [Uncertainty; 3] {
        [Uncertainty::Prior, Uncertainty::Dropout, Uncertainty::Predicted]
    }

    /// "Prior", "Dropout" or "Predicted".
    pub const fn name(self) -> &'static str {
        match self {
            Uncertainty::Prior => "Prior",
            Uncertainty::Dropout => "Dropout",
            Uncertainty::Predicted => "Predicted",
        }
    }

    /// Whether the caller must compute a σ per image (Dropout, Predicted) or not (Prior).
    pub const fn per_image(self) -> bool {
        !matches!(self, Uncertainty::Prior)
    }

    /// The σ to use for `p`: the prior for [`Uncertainty::Prior`] (any per-image σ ignored),
    /// otherwise the per-image σ, falling back to the prior when absent.
    pub fn sigma_for(self, p: &Prediction, prior: &Sigma3) -> Sigma3 {
        match self {
            Uncertainty::Prior => *prior,
            Uncertainty::Dropout | Uncertainty::Predicted => p.sigma.unwrap_or(*prior),
        }
    }
}

impl fmt::Display for Uncertainty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What an estimator that sees the images gets per control step ([`Estimator::sees_images`]).
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The wrist image, row-major, `size × size × channels` bytes (RGB, or RGB-D).
    pub image: &'a [u8],
    /// Its side, pixels.
    pub size: usize,
    /// Bytes per pixel.
    pub channels: usize,
    /// The tcp pose as the robot believes it (robot frame): x, y, z (m), yaw (rad).
    pub tcp: [f64; 4],
    /// f's prediction for this image in the robot frame, when the estimator asks for it
    /// ([`Estimator::needs_prediction`]).
    pub prediction: Option<Prediction>,
}

/// A sequential bottleneck estimator: fed one [`Prediction`] per image during the approach.
pub trait Estimator {
    /// The method's name, exactly as in the paper's Table I (e.g. "Filtering (Prior)").
    fn name(&self) -> &str;
    /// Forget everything (start of a new episode). [`Oracle`] also forgets its truth.
    fn reset(&mut self);
    /// Feed the prediction for the current image; returns the current estimate.
    fn update(&mut self, p: &Prediction) -> Pose2;
    /// The current estimate; `None` before the first update (Oracle: before `set_truth`).
    fn estimate(&self) -> Option<Pose2>;
    /// Which per-image σ this estimator reads: `Some(Dropout | Predicted)` means the caller must
    /// compute it for every image; `Some(Prior)` means the constant prior is used; `None` means
    /// no σ is used at all.
    fn needs_sigma(&self) -> Option<Uncertainty>;
    /// Whether the next `update` will use its prediction at all (false for Oracle always and
    /// for First Image after the first image), so the caller may skip running f. Default true.
    fn needs_prediction(&self) -> bool {
        true
    }
    /// Tell the estimator the true bottleneck pose (robot frame). Only [`Oracle`] uses it;
    /// no-op by default.
    fn set_truth(&mut self, _truth: Pose2) {}
    /// The estimator's own σ for its current estimate, where it has one (Batch, Filtering: the
    /// fused σ̄; Best Image: the selected image's σ). Default `None`.
    fn sigma(&self) -> Option<Sigma3> {
        None
    }
    /// Whether it reads the images themselves ([`Estimator::update_view`]) rather than f's
    /// predictions alone: a user's method that brings its own network. Default false.
    fn sees_images(&self) -> bool {
        false
    }
    /// Feed one control step's image and tcp pose (and f's prediction, when asked for); returns
    /// the current estimate. Called instead of [`Estimator::update`] when
    /// [`Estimator::sees_images`]; by default it feeds the prediction to `update`.
    fn update_view(&mut self, view: &View<'_>) -> Result<Pose2, EstimateError> {
        match &view.prediction {
            Some(p) => Ok(self.update(p)),
            None => Err(EstimateError::User {
                method: self.name().to_string(),
                message: "update_view needs f's prediction".into(),
            }),
        }
    }
}

/// A bottleneck estimation method: an entry of [`registry::REGISTRY`] (the paper's eleven in
/// Table I's order, then this harness's own). Compared, hashed and serialised by its slug.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Method(u16);

#[allow(non_upper_case_globals)]
impl Method {
    /// "Oracle"
    pub const Oracle: Method = Method(0);
    /// "First Image"
    pub const FirstImage: Method = Method(1);
    /// "Best Image (Dropout)"
    pub const BestImageDropout: Method = Method(2);
    /// "Best Image (Predicted)"
    pub const BestImagePredicted: Method = Method(3);
    /// "Visual Servoing"
    pub const VisualServoing: Method = Method(4);
    /// "Batch (Prior)"
    pub const BatchPrior: Method = Method(5);
    /// "Batch (Dropout)"
    pub const BatchDropout: Method = Method(6);
    /// "Batch (Predicted)"
    pub const BatchPredicted: Method = Method(7);
    /// "Filtering (Prior)"
    pub const FilteringPrior: Method = Method(8);
    /// "Filtering (Dropout)"
    pub const FilteringDropout: Method = Method(9);
    /// "Filtering (Predicted)"
    pub const FilteringPredicted: Method = Method(10);

    /// Every registered method, in table order.
    pub fn all() -> Vec<Method> {
        (0..(registry::REGISTRY.len() + registry::user().len()) as u16).map(Method).collect()
    }

    /// The paper's eleven methods of Table I, in its order.
    pub fn paper() -> Vec<Method> {
        Method::all().into_iter().filter(|m| m.spec().paper).collect()
    }

    /// Its registry entry.
    pub fn spec(self) -> &'static registry::MethodSpec {
        let i = self.0 as usize;
        match registry::REGISTRY.get(i) {
            Some(s) => s,
            None => registry::user()[i - registry::REGISTRY.len()],
        }
    }

    /// A user method registered with [`registry::register`].
    pub fn register(m: registry::UserMethod) -> Result<Method, EstimateError> {
        registry::register(m).map(|i| Method(i as u16)).map_err(EstimateError::BadMethod)
    }

    /// The display name (the paper's, for its rows).
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The identifier for files, command lines, keys and random streams, e.g. "filtering-prior".
    pub fn slug(self) -> String {
        self.spec().slug.to_string()
    }

    /// Parses a name or slug, case-insensitively, also in kebab/snake/space forms:
    /// "Filtering (Prior)", "filtering-prior", "FILTERING_PRIOR", "filtering prior" (and the old
    /// enum spelling "FilteringPrior", which committed result files hold).
    pub fn from_name(s: &str) -> Result<Method, EstimateError> {
        let key = normalise(s);
        let squashed = key.replace(' ', "");
        Method::all()
            .into_iter()
            .find(|m| {
                normalise(m.name()) == key
                    || normalise(m.spec().slug) == key
                    || normalise(m.name()).replace(' ', "") == squashed
            })
            .ok_or_else(|| match s.strip_prefix("py:") {
                Some(_) => EstimateError::BadMethod(format!(
                    "{s}: a Python estimator runs from the Python package (see README, \"From Python\"): python -m c2f \
                     bench … --methods {s}"
                )),
                None => EstimateError::UnknownMethod(s.to_string()),
            })
    }

    /// The uncertainty source the method uses, if any.
    pub fn uncertainty(self) -> Option<Uncertainty> {
        self.spec().sigma
    }

    /// A fresh estimator for this method from f's validation errors. The Oracle starts without
    /// a truth: call [`Estimator::set_truth`] each episode.
    pub fn build_with(self, ctx: &registry::Context) -> Box<dyn Estimator + Send> {
        self.spec().make(ctx)
    }

    /// [`Method::build_with`] from the Prior σ alone (`prior_sigma`: f's validation error per
    /// dimension, σx, σy in m, σθ in rad); methods that need more fall back to it.
    pub fn build(self, prior_sigma: Sigma3) -> Box<dyn Estimator + Send> {
        self.build_with(&registry::Context::prior_only(prior_sigma))
    }
}

impl fmt::Debug for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Method({})", self.spec().slug)
    }
}

impl Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.spec().slug)
    }
}

impl<'de> Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Method::from_name(&s).map_err(serde::de::Error::custom)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = EstimateError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::from_name(s)
    }
}

/// Lower-case, with `(`, `)`, `-`, `_` as separators, and single spaces.
fn normalise(s: &str) -> String {
    s.to_lowercase()
        .split(|c: char| c.is_whitespace() || matches!(c, '(' | ')' | '-' | '_'))
        .filter(|w| !w.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRIOR: Sigma3 = Sigma3::new(0.005, 0.005, 0.1);

    #[test]
    fn names_round_trip_and_match_built_estimators() {
        let expected = [
            "Oracle",
            "First Image",
            "Best Image (Dropout)",
            "Best Image (Predicted)",
            "Visual Servoing",
            "Batch (Prior)",
            "Batch (Dropout)",
            "Batch (Predicted)",
            "Filtering (Prior)",
            "Filtering (Dropout)",
            "Filtering (Predicted)",
        ];
        let all = Method::paper();
        assert_eq!(all.len(), 11);
        assert_eq!(Method::all()[..11], all[..]);
        for (m, name) in all.iter().zip(expected) {
            assert_eq!(m.name(), name);
            assert_eq!(m.build(PRIOR).name(), name);
            assert_eq!(Method::from_name(name), Ok(*m));
            assert_eq!(Method::from_name(&m.slug()), Ok(*m));
            assert_eq!(m.to_string().parse::<Method>(), Ok(*m));
            assert_eq!(m.build(PRIOR).needs_sigma(), m.uncertainty());
        }
    }

    #[test]
    fn from_name_forms() {
        assert_eq!(Method::from_name("filtering-prior"), Ok(Method::FilteringPrior));
        assert_eq!(Method::from_name("FILTERING_PRIOR"), Ok(Method::FilteringPrior));
        assert_eq!(Method::from_name("  filtering (prior) "), Ok(Method::FilteringPrior));
        assert_eq!(Method::from_name("best_image_dropout"), Ok(Method::BestImageDropout));
        assert_eq!(Method::from_name("visual-servoing"), Ok(Method::VisualServoing));
        assert_eq!(Method::from_name("oracle"), Ok(Method::Oracle));
        assert_eq!(Method::BestImagePredicted.slug(), "best-image-predicted");
        let err = Method::from_name("kalman").unwrap_err();
        assert!(err.to_string().contains("Filtering (Prior)"));
        assert_eq!(Method::from_name("filtering"), Err(EstimateError::UnknownMethod("filtering".into())));
        assert_eq!(Method::from_name("FilteringPrior"), Ok(Method::FilteringPrior));
    }

    #[test]
    fn needs_sigma_tells_the_caller_what_to_compute() {
        let per_image: Vec<_> =
            Method::all().into_iter().filter(|m| m.uncertainty().is_some_and(Uncertainty::per_image)).collect();
        assert_eq!(
            per_image,
            [
                Method::BestImageDropout,
                Method::BestImagePredicted,
                Method::BatchDropout,
                Method::BatchPredicted,
                Method::FilteringDropout,
                Method::FilteringPredicted
            ]
        );
    }

    #[test]
    fn every_method_resets_and_runs_through_the_trait() {
        let truth = Pose2::new(0.1, 0.0, 0.0);
        for m in Method::all() {
            let mut e = m.build(PRIOR);
            assert_eq!(e.name(), m.name());
            e.set_truth(truth);
            for i in 0..5 {
                let q = Prediction::with_sigma(Pose2::new(0.1 + 0.001 * i as f64, 0.0, 0.0), PRIOR);
                let out = e.update(&q);
                assert!(out.x.is_finite() && out.y.is_finite() && out.yaw.is_finite(), "{m}");
                assert_eq!(e.estimate(), Some(out), "{m}");
            }
            e.reset();
            assert_eq!(e.estimate(), None, "{m}");
        }
    }

    #[test]
    fn wrap_around_for_all_fusing_methods() {
        // +179° then −179° with equal σ: every fusing method gives 180° (s̄ = 0, c̄ < 0), not 0°
        let a = Prediction::with_sigma(Pose2::new(0.0, 0.0, 179f64.to_radians()), PRIOR);
        let b = Prediction::with_sigma(Pose2::new(0.0, 0.0, (-179f64).to_radians()), PRIOR);
        for m in [
            Method::BatchPrior,
            Method::BatchDropout,
            Method::BatchPredicted,
            Method::FilteringPrior,
            Method::FilteringDropout,
            Method::FilteringPredicted,
        ] {
            let mut e = m.build(PRIOR);
            e.update(&a);
            let out = e.update(&b);
            assert!(angle_diff(out.yaw, std::f64::consts::PI).abs() < 1e-9, "{m}: {}", out.yaw);
        }
    }

    #[test]
    fn estimators_are_send() {
        fn assert_send<T: Send>(_: &T) {}
        assert_send(&Method::FilteringPrior.build(PRIOR));
    }
}
