//! The one list of bottleneck estimation methods: a method is its file (an [`Estimator`]) plus
//! one line here. Everything else follows from the line: the `--methods` names, the table rows
//! and their order, the paper's rows (matched by slug), the per-method cache keys (`code`: the
//! files whose edit reruns the method's episodes), and the tests.
//!
//! This file is left out of every cache key: adding a line builds only the new method's
//! episodes (each method's key holds its own line's fields and its files' sha256 instead).

use super::{Batch, BestImage, Estimator, Filtering, FirstImage, Oracle, Sigma3, Uncertainty, VisualServoing};

/// What a method's constructor gets: f's validation errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Context {
    /// f's validation RMS error per dimension (σx, σy m, σθ rad): the Prior σ, the filter's σ̄_0,
    /// Best Image's normaliser, and the fallback for a missing per-image σ.
    pub prior: Sigma3,
    /// f's validation RMS error binned by the camera's height above the bottleneck: (upper edge
    /// of the bin in m, σ), ascending; the last bin is open above. Empty when not measured.
    pub by_height: Vec<(f64, Sigma3)>,
}

impl Context {
    /// A context with only the Prior σ (no height bins).
    pub fn prior_only(prior: Sigma3) -> Context {
        Context { prior, by_height: Vec::new() }
    }
}

/// A constructor that may close over state: a fresh estimator per call, from any thread.
pub type Factory = dyn Fn(&Context) -> Box<dyn Estimator + Send> + Send + Sync;

/// How a method builds a fresh estimator: a plain function (the registry's own lines) or a
/// closure over a user's object ([`register`]).
pub enum Builder {
    /// A registry line's constructor.
    Fn(fn(&Context) -> Box<dyn Estimator + Send>),
    /// A user's constructor (e.g. a Python estimator's factory).
    Dyn(Box<Factory>),
}

/// One method: identity, needs, code and constructor.
pub struct MethodSpec {
    /// Identifier on the command line, in files, cache keys and random streams.
    pub slug: &'static str,
    /// Display name (the paper's, for its rows).
    pub name: &'static str,
    /// The σ the caller must compute per image (`Dropout`, `Predicted`), `Prior` for the constant
    /// prior, `None` for no σ at all.
    pub sigma: Option<Uncertainty>,
    /// Whether it is a row of the paper's Table I.
    pub paper: bool,
    /// The files whose code shapes it (its cache key holds their sha256).
    pub code: &'static [&'static str],
    /// A fresh estimator.
    pub build: Builder,
    /// A user method's own code and state, as a fingerprint (in its episodes' cache key in place
    /// of `code`); `None` for the registry's lines.
    pub fingerprint: Option<&'static str>,
}

impl MethodSpec {
    /// A fresh estimator from f's validation errors.
    pub fn make(&self, ctx: &Context) -> Box<dyn Estimator + Send> {
        match &self.build {
            Builder::Fn(f) => f(ctx),
            Builder::Dyn(f) => f(ctx),
        }
    }
}

/// Shorthand for one registry line.
const fn m(
    slug: &'static str,
    name: &'static str,
    sigma: Option<Uncertainty>,
    paper: bool,
    code: &'static [&'static str],
    build: fn(&Context) -> Box<dyn Estimator + Send>,
) -> MethodSpec {
    MethodSpec { slug, name, sigma, paper, code, build: Builder::Fn(build), fingerprint: None }
}

/// A method a user brings at run time (e.g. a Python estimator): its identity, the σ it needs
/// per image, a fingerprint of its code and state (its episodes' cache key), and a constructor.
pub struct UserMethod {
    /// Identifier: lower-case letters, digits and `-`, not a registry line's.
    pub slug: String,
    /// Display name (its table row), not a registry line's.
    pub name: String,
    /// The σ it reads per image, as for the registry's lines.
    pub sigma: Option<Uncertainty>,
    /// A fingerprint of its code and state: a change reruns its episodes, and only its.
    pub fingerprint: String,
    /// A fresh estimator (called once per episode, from any thread).
    pub build: Box<Factory>,
}

/// Methods registered at run time, after [`REGISTRY`]'s (each leaked once: a process registers
/// a handful).
static USER: std::sync::RwLock<Vec<&'static MethodSpec>> = std::sync::RwLock::new(Vec::new());

/// The registered user methods, in registration order.
pub fn user() -> Vec<&'static MethodSpec> {
    USER.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Registers a user method and returns its index among all methods (after [`REGISTRY`]'s).
/// Registering a slug again replaces that method (same index), so a notebook can redefine its
/// estimator; a slug or name that is a registry line's, or a name another user method has, is
/// refused.
pub fn register(m: UserMethod) -> Result<usize, String> {
    let slug_ok = !m.slug.is_empty()
        && m.slug.len() <= 64
        && m.slug.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if !slug_ok {
        return Err(format!(
            "method slug {:?} must be 1 to 64 lower-case letters, digits or '-' (e.g. \"py-my-estimator\")",
            m.slug
        ));
    }
    if m.name.trim().is_empty() || m.name.len() > 80 || m.name.contains(['\n', ',', '|']) {
        return Err(format!("method name {:?} must be 1 to 80 characters without ',', '|' or a newline", m.name));
    }
    if let Some(r) = REGISTRY.iter().find(|r| r.slug == m.slug || r.name.eq_ignore_ascii_case(&m.name)) {
        return Err(format!(
            "method {:?} ({}) clashes with the built-in method {:?} ({}): give it another name",
            m.name, m.slug, r.name, r.slug
        ));
    }
    let mut user = USER.write().unwrap_or_else(|e| e.into_inner());
    if let Some(o) = user.iter().find(|o| o.slug != m.slug && o.name.eq_ignore_ascii_case(&m.name)) {
        return Err(format!("method name {:?} is already used by the user method {}", m.name, o.slug));
    }
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    let spec: &'static MethodSpec = Box::leak(Box::new(MethodSpec {
        slug: leak(m.slug),
        name: leak(m.name),
        sigma: m.sigma,
        paper: false,
        code: &[],
        build: Builder::Dyn(m.build),
        fingerprint: Some(leak(m.fingerprint)),
    }));
    let at = match user.iter().position(|o| o.slug == spec.slug) {
        Some(i) => {
            user[i] = spec;
            i
        }
        None => {
            user.push(spec);
            user.len() - 1
        }
    };
    Ok(REGISTRY.len() + at)
}

use Uncertainty::{Dropout as D, Predicted as P, Prior as Pr};
const SIMPLE: &[&str] = &["src/estimate/simple.rs"];
const BATCH: &[&str] = &["src/estimate/batch.rs"];
const FILTER: &[&str] = &["src/estimate/filter.rs"];

/// Every method, in table order (the paper's eleven first, in Table I's order).
pub const REGISTRY: &[MethodSpec] = &[
    m("oracle", "Oracle", None, true, SIMPLE, |_| Box::new(Oracle::without_truth())),
    m("first-image", "First Image", None, true, SIMPLE, |_| Box::new(FirstImage::new())),
    m("best-image-dropout", "Best Image (Dropout)", Some(D), true, SIMPLE, |c| Box::new(BestImage::new(D, c.prior))),
    m("best-image-predicted", "Best Image (Predicted)", Some(P), true, SIMPLE, |c| {
        Box::new(BestImage::new(P, c.prior))
    }),
    m("visual-servoing", "Visual Servoing", None, true, SIMPLE, |_| Box::new(VisualServoing::new())),
    m("batch-prior", "Batch (Prior)", Some(Pr), true, BATCH, |c| Box::new(Batch::new(Pr, c.prior))),
    m("batch-dropout", "Batch (Dropout)", Some(D), true, BATCH, |c| Box::new(Batch::new(D, c.prior))),
    m("batch-predicted", "Batch (Predicted)", Some(P), true, BATCH, |c| Box::new(Batch::new(P, c.prior))),
    m("filtering-prior", "Filtering (Prior)", Some(Pr), true, FILTER, |c| Box::new(Filtering::new(Pr, c.prior))),
    m("filtering-dropout", "Filtering (Dropout)", Some(D), true, FILTER, |c| Box::new(Filtering::new(D, c.prior))),
    m("filtering-predicted", "Filtering (Predicted)", Some(P), true, FILTER, |c| Box::new(Filtering::new(P, c.prior))),
    m(
        "filtering-height",
        "Filtering (Height)",
        Some(Pr),
        false,
        &["src/estimate/height.rs", "src/estimate/filter.rs"],
        |c| Box::new(super::height::HeightFiltering::new(c)),
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_and_names_are_unique_and_estimators_match_their_line() {
        let ctx = Context::prior_only(Sigma3::new(0.005, 0.005, 0.1));
        for (i, a) in REGISTRY.iter().enumerate() {
            for b in &REGISTRY[i + 1..] {
                assert_ne!(a.slug, b.slug);
                assert_ne!(a.name, b.name);
            }
            let e = a.make(&ctx);
            assert_eq!(e.name(), a.name, "{}", a.slug);
            assert_eq!(e.needs_sigma(), a.sigma, "{}", a.slug);
            assert!(!a.code.is_empty() && a.code.iter().all(|p| p.starts_with("src/estimate/")), "{}", a.slug);
            assert!(a.slug.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'), "{}", a.slug);
        }
        // The paper's eleven come first, in Table I's order.
        assert!(REGISTRY[..11].iter().all(|m| m.paper) && REGISTRY[11..].iter().all(|m| !m.paper));
        assert_eq!(REGISTRY[8].name, "Filtering (Prior)");
    }
}
