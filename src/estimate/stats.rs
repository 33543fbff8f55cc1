//! Small, pure statistics helpers for the benches: the Wilson score interval for a success rate
//! (Table II reports % success over 20 poses, so intervals are wide and must stay inside
//! [0, 1]), and a mean/min/max [`Summary`] of a slice (Table I reports mean, min and max errors).

use serde::{Deserialize, Serialize};

/// z for a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval `(lo, hi)` for `successes` out of `n` trials at normal quantile `z`
/// (1.96 for 95 %). `n == 0` gives the uninformative `(0, 1)`; `successes > n` is clamped to `n`.
///
/// centre = (p̂ + z²/2n) / (1 + z²/n), half-width = z·√(p̂(1−p̂)/n + z²/4n²) / (1 + z²/n).
pub fn wilson_interval(successes: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes.min(n) as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// [`wilson_interval`] at z = 1.96 (95 %).
pub fn wilson95(successes: usize, n: usize) -> (f64, f64) {
    wilson_interval(successes, n, 1.96)
}

/// Mean, minimum and maximum of a sample (NaNs skipped).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Arithmetic mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Number of (non-NaN) values summarised.
    pub n: usize,
}

impl Summary {
    /// Summary of `values`, ignoring NaNs; `None` when nothing is left.
    pub fn of(values: &[f64]) -> Option<Summary> {
        let mut n = 0usize;
        let (mut sum, mut min, mut max) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for &v in values.iter().filter(|v| !v.is_nan()) {
            n += 1;
            sum += v;
            min = min.min(v);
            max = max.max(v);
        }
        (n > 0).then(|| Summary { mean: sum / n as f64, min, max, n })
    }

    /// The mean of several summaries' fields, field by field (Table I's last row: mean, min and
    /// max per object, "then averaged over objects"). `None` for an empty slice.
    pub fn average(summaries: &[Summary]) -> Option<Summary> {
        if summaries.is_empty() {
            return None;
        }
        let k = summaries.len() as f64;
        Some(Summary {
            mean: summaries.iter().map(|s| s.mean).sum::<f64>() / k,
            min: summaries.iter().map(|s| s.min).sum::<f64>() / k,
            max: summaries.iter().map(|s| s.max).sum::<f64>() / k,
            n: summaries.iter().map(|s| s.n).sum(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_10_of_20() {
        // p̂ = 0.5, z²/n = 3.8416/20 = 0.19208, denom = 1.19208;
        // centre = (0.5 + 0.09604)/1.19208 = 0.5;
        // half = 1.96·√(0.0125 + 0.0024010)/1.19208 = 1.96·0.1220697/1.19208 = 0.200706
        let (lo, hi) = wilson_interval(10, 20, 1.96);
        assert!((lo - 0.2993).abs() < 5e-5, "lo = {lo}");
        assert!((hi - 0.7007).abs() < 5e-5, "hi = {hi}");
        assert_eq!(wilson95(10, 20), (lo, hi));
    }

    #[test]
    fn wilson_edges() {
        // 0/20: centre = 0.09604/1.19208 = 0.080565, half = 1.96·√(0.002401)/1.19208 = 0.080565 → lo = 0
        let (lo, hi) = wilson_interval(0, 20, 1.96);
        assert!(lo.abs() < 1e-12);
        assert!((hi - 0.16113).abs() < 1e-4, "hi = {hi}");
        // 20/20 is the mirror image
        let (lo2, hi2) = wilson_interval(20, 20, 1.96);
        assert!((lo2 - (1.0 - hi)).abs() < 1e-12 && (hi2 - 1.0).abs() < 1e-12);
        assert_eq!(wilson_interval(0, 0, 1.96), (0.0, 1.0));
        assert_eq!(wilson_interval(30, 20, 1.96), wilson_interval(20, 20, 1.96));
    }

    #[test]
    fn summary_basic() {
        // (1 + 2 + 6)/3 = 3
        let s = Summary::of(&[2.0, 6.0, 1.0, f64::NAN]).unwrap();
        assert_eq!(s, Summary { mean: 3.0, min: 1.0, max: 6.0, n: 3 });
        assert_eq!(Summary::of(&[]), None);
        assert_eq!(Summary::of(&[f64::NAN]), None);
    }

    #[test]
    fn summary_average() {
        let a = Summary { mean: 2.0, min: 1.0, max: 4.0, n: 5 };
        let b = Summary { mean: 4.0, min: 3.0, max: 8.0, n: 5 };
        assert_eq!(Summary::average(&[a, b]), Some(Summary { mean: 3.0, min: 2.0, max: 6.0, n: 10 }));
        assert_eq!(Summary::average(&[]), None);
    }
}
