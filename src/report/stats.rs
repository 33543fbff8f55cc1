//! Paired statistics for the benches' findings: every method runs on the same poses with the same
//! networks, so two methods' outcomes form matched pairs. Success (Table II) is compared with the
//! exact McNemar test on the discordant pairs, pooled over tasks (conditional on the discordant
//! pairs, each is a fair coin under the null whatever its task, so the pooled exact test is the
//! stratified one); errors (Table I) with a sign-flip permutation test of the mean paired
//! difference, stratified by object. Effects come with a stratified, hierarchical bootstrap
//! interval (training seeds, then poses within each task or object; as rliable's stratified
//! bootstrap). A claim is decided by the test at 95 %: it **holds**, **does not hold** (significant
//! the other way) or is **inconclusive**.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Two-sided significance level of every verdict.
pub const ALPHA: f64 = 0.05;

/// Bootstrap resamples of every interval.
pub const BOOTSTRAP: usize = 4000;

/// Sample standard deviation (n − 1 in the denominator); 0 for fewer than two values (one
/// training seed has no spread).
pub fn sample_sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// ln C(n, k).
fn ln_choose(n: u64, k: u64) -> f64 {
    fn ln_fact(n: u64) -> f64 {
        (2..=n).map(|i| (i as f64).ln()).sum()
    }
    ln_fact(n) - ln_fact(k) - ln_fact(n - k)
}

/// Exact two-sided p-value of `k` successes in `n` fair coin flips: 2 · P(X ≤ min(k, n − k)),
/// capped at 1 (`n == 0` gives 1).
pub fn binomial_half_two_sided(k: u64, n: u64) -> f64 {
    if n == 0 {
        return 1.0;
    }
    let m = k.min(n - k);
    let tail: f64 = (0..=m).map(|i| (ln_choose(n, i) - n as f64 * std::f64::consts::LN_2).exp()).sum();
    (2.0 * tail).min(1.0)
}

/// Exact McNemar test: `b` pairs where only the first method succeeded, `c` where only the
/// second did. Returns the two-sided p-value.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    binomial_half_two_sided(b, b + c)
}

/// One matched pair: its stratum (task or object), training seed, pose, and the two methods'
/// values (success as 0/1, or errors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Stratum index (task or object).
    pub stratum: usize,
    /// Training seed index.
    pub seed: usize,
    /// The baseline's value.
    pub a: f64,
    /// The compared method's value.
    pub b: f64,
}

/// The statistic every comparison reports: the mean over strata of the mean paired difference
/// b − a within the stratum (all seeds and poses pooled within it).
pub fn stratified_mean_difference(pairs: &[Pair]) -> f64 {
    let strata = pairs.iter().map(|p| p.stratum).max().map_or(0, |m| m + 1);
    let mut sum = vec![0.0; strata];
    let mut n = vec![0usize; strata];
    for p in pairs {
        sum[p.stratum] += p.b - p.a;
        n[p.stratum] += 1;
    }
    let means: Vec<f64> = sum.iter().zip(&n).filter(|(_, &n)| n > 0).map(|(s, &n)| s / n as f64).collect();
    if means.is_empty() {
        f64::NAN
    } else {
        means.iter().sum::<f64>() / means.len() as f64
    }
}

/// 95 % percentile interval of [`stratified_mean_difference`] under a hierarchical bootstrap:
/// resample the training seeds, then within each (seed, stratum) its pairs (poses), with
/// replacement; `BOOTSTRAP` resamples from `seed`.
pub fn bootstrap_interval(pairs: &[Pair], seed: u64) -> (f64, f64) {
    bootstrap_interval_at(pairs, seed, ALPHA)
}

/// [`bootstrap_interval`] at level `1 − alpha` (e.g. 0.10 for the 90 % interval of two one-sided
/// tests at 5 %).
pub fn bootstrap_interval_at(pairs: &[Pair], seed: u64, alpha: f64) -> (f64, f64) {
    if pairs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let seeds = pairs.iter().map(|p| p.seed).max().map_or(0, |m| m + 1);
    let strata = pairs.iter().map(|p| p.stratum).max().map_or(0, |m| m + 1);
    // cells[seed][stratum] = the pairs of that cell.
    let mut cells = vec![vec![Vec::new(); strata]; seeds];
    for p in pairs {
        cells[p.seed][p.stratum].push(*p);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats = Vec::with_capacity(BOOTSTRAP);
    let mut sample = Vec::with_capacity(pairs.len());
    for _ in 0..BOOTSTRAP {
        sample.clear();
        for _ in 0..seeds {
            let s = rng.gen_range(0..seeds);
            for cell in &cells[s] {
                for _ in 0..cell.len() {
                    sample.push(cell[rng.gen_range(0..cell.len())]);
                }
            }
        }
        stats.push(stratified_mean_difference(&sample));
    }
    stats.sort_by(f64::total_cmp);
    let q = |f: f64| stats[((f * (stats.len() - 1) as f64).round() as usize).min(stats.len() - 1)];
    (q(alpha / 2.0), q(1.0 - alpha / 2.0))
}

/// Two-sided p-value of the sign-flip permutation test of [`stratified_mean_difference`] = 0:
/// each pair's difference keeps or flips its sign at random. Exact enumeration up to 16 pairs
/// with a nonzero difference, otherwise `resamples` seeded Monte Carlo draws (p = (1 + hits) /
/// (1 + resamples)).
pub fn sign_flip_p(pairs: &[Pair], resamples: usize, seed: u64) -> f64 {
    let observed = stratified_mean_difference(pairs).abs();
    if !observed.is_finite() {
        return 1.0;
    }
    let eps = 1e-12 * (1.0 + observed);
    let flip = |mask: &dyn Fn(usize) -> bool| -> f64 {
        let v: Vec<Pair> =
            pairs.iter().enumerate().map(|(i, p)| if mask(i) { Pair { a: p.b, b: p.a, ..*p } } else { *p }).collect();
        stratified_mean_difference(&v).abs()
    };
    // Pairs with no difference do not change under a flip: enumerate the others' signs only.
    let mut bit = vec![None; pairs.len()];
    let mut live = 0usize;
    for (i, p) in pairs.iter().enumerate() {
        if p.a != p.b {
            bit[i] = Some(live);
            live += 1;
        }
    }
    if live <= 16 {
        let total = 1usize << live;
        let hits = (0..total).filter(|&m| flip(&|i| bit[i].is_some_and(|k| m >> k & 1 == 1)) >= observed - eps).count();
        return hits as f64 / total as f64;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hits = 0usize;
    for _ in 0..resamples {
        let bits: Vec<bool> = (0..pairs.len()).map(|_| rng.gen()).collect();
        if flip(&|i| bits[i]) >= observed - eps {
            hits += 1;
        }
    }
    (1 + hits) as f64 / (1 + resamples) as f64
}

/// A claim's verdict at 95 %.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Significant in the claimed direction.
    Holds,
    /// Significant in the other direction.
    DoesNotHold,
    /// Not significant either way.
    Inconclusive,
}

impl Verdict {
    /// Decides a directional claim from a two-sided p-value and the effect's sign
    /// (`claimed_positive`: the claim is that the effect is > 0).
    pub fn decide(p: f64, effect: f64, claimed_positive: bool) -> Verdict {
        if p.is_nan() || p >= ALPHA || effect == 0.0 || !effect.is_finite() {
            Verdict::Inconclusive
        } else if (effect > 0.0) == claimed_positive {
            Verdict::Holds
        } else {
            Verdict::DoesNotHold
        }
    }

    /// Combines the verdicts of a claim made of several parts ("with and without the correction"):
    /// it holds if every part holds, does not hold if any part does not, else is inconclusive.
    pub fn all(parts: &[Verdict]) -> Verdict {
        if parts.contains(&Verdict::DoesNotHold) {
            Verdict::DoesNotHold
        } else if !parts.is_empty() && parts.iter().all(|v| *v == Verdict::Holds) {
            Verdict::Holds
        } else {
            Verdict::Inconclusive
        }
    }

    /// "holds", "does not hold", "inconclusive".
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// One paired comparison, as reported: b − a with its interval and test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// "Filtering + Correction − Filtering", with the scope ("all tasks", "plug").
    pub what: String,
    /// The effect: stratified mean difference b − a, in `unit`.
    pub effect: f64,
    /// "pp" (percentage points), "mm" or "°".
    pub unit: String,
    /// Its 95 % hierarchical bootstrap interval.
    pub interval: (f64, f64),
    /// The test's two-sided p-value.
    pub p: f64,
    /// The test (`exact McNemar, b/c discordant` or `sign-flip permutation`).
    pub test: String,
    /// Matched pairs compared.
    pub pairs: usize,
    /// The verdict on the claim this comparison belongs to.
    pub verdict: Verdict,
}

impl Comparison {
    /// The test and the interval disagree: p < [`ALPHA`], yet the interval (which resamples
    /// training seeds, then poses) holds 0. The test treats every pose as an independent pair;
    /// the interval also asks whether the training seeds agree, so such a result is narrow.
    pub fn narrow(&self) -> bool {
        self.p < ALPHA && self.interval.0 < 0.0 && self.interval.1 > 0.0
    }
}

/// Compares success (0/1 values): exact McNemar on the pooled discordant pairs, effect in
/// percentage points. `claimed_positive`: the claim is that b succeeds more often than a.
pub fn compare_success(what: &str, pairs: &[Pair], claimed_positive: bool, seed: u64) -> Comparison {
    let b_only = pairs.iter().filter(|p| p.b > p.a).count() as u64;
    let a_only = pairs.iter().filter(|p| p.a > p.b).count() as u64;
    let p = mcnemar_exact(a_only, b_only);
    let effect = 100.0 * stratified_mean_difference(pairs);
    let (lo, hi) = bootstrap_interval(pairs, seed);
    Comparison {
        what: what.to_string(),
        effect,
        unit: "pp".into(),
        interval: (100.0 * lo, 100.0 * hi),
        p,
        test: format!("exact McNemar, {b_only} vs {a_only} discordant"),
        pairs: pairs.len(),
        verdict: Verdict::decide(p, effect, claimed_positive),
    }
}

/// Compares errors (in `unit`): sign-flip permutation test of the stratified mean difference
/// b − a. `claimed_positive`: the claim is that b's error exceeds a's (pass `false` for "b is more
/// accurate than a").
pub fn compare_values(what: &str, unit: &str, pairs: &[Pair], claimed_positive: bool, seed: u64) -> Comparison {
    let p = sign_flip_p(pairs, 20_000, seed ^ 0x5F);
    let effect = stratified_mean_difference(pairs);
    Comparison {
        what: what.to_string(),
        effect,
        unit: unit.to_string(),
        interval: bootstrap_interval(pairs, seed),
        p,
        test: "sign-flip permutation, stratified".into(),
        pairs: pairs.len(),
        verdict: Verdict::decide(p, effect, claimed_positive),
    }
}

/// Compares errors for a non-inferiority claim: "b is at most `margin` worse than a". It holds
/// when the interval's upper end is below `margin`, does not hold when its lower end is above
/// it (b significantly worse by more than the margin), and is inconclusive otherwise.
pub fn compare_noninferior(what: &str, unit: &str, pairs: &[Pair], margin: f64, seed: u64) -> Comparison {
    let mut c = compare_values(what, unit, pairs, false, seed);
    c.verdict = if c.interval.1 < margin {
        Verdict::Holds
    } else if c.interval.0 > margin {
        Verdict::DoesNotHold
    } else {
        Verdict::Inconclusive
    };
    c.test = format!("non-inferiority margin {margin} {unit} on the interval; {}", c.test);
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(v: &[(usize, usize, f64, f64)]) -> Vec<Pair> {
        v.iter().map(|&(stratum, seed, a, b)| Pair { stratum, seed, a, b }).collect()
    }

    #[test]
    fn a_significant_test_whose_interval_holds_0_is_called_narrow() {
        // Seeds 0 and 1: b is 4 higher on every pose; seed 2: 1 lower. Pose by pose the sign-flip
        // test is sure; one seed in three disagreeing puts 0 inside the seed-resampled interval.
        let v: Vec<(usize, usize, f64, f64)> = (0..3)
            .flat_map(|seed| (0..10).map(move |i| (0, seed, i as f64, i as f64 + if seed < 2 { 4.0 } else { -1.0 })))
            .collect();
        let c = compare_values("b − a", "mm", &pairs(&v), true, 7);
        assert!(c.p < ALPHA && c.interval.0 < 0.0 && c.interval.1 > 0.0, "{c:?}");
        assert!(c.narrow());
        assert!(crate::report::comparison_text(&c).ends_with(crate::report::NARROW));
        // Every seed agreeing: not narrow, and the text says nothing more.
        let v: Vec<(usize, usize, f64, f64)> =
            (0..3).flat_map(|seed| (0..10).map(move |i| (0, seed, i as f64, i as f64 + 4.0))).collect();
        let c = compare_values("b − a", "mm", &pairs(&v), true, 7);
        assert!(!c.narrow() && !crate::report::comparison_text(&c).contains("narrow"), "{c:?}");
    }

    #[test]
    fn exact_binomial_and_mcnemar_match_reference_values() {
        // Reference values: 2 · Σ_{i ≤ k} C(n, i) / 2^n by hand (and scipy.stats.binomtest).
        assert!((mcnemar_exact(3, 12) - 0.035_156_25).abs() < 1e-12); // 2 · 576 / 32768
        assert!((mcnemar_exact(0, 5) - 0.0625).abs() < 1e-12); // 2 / 32
        assert!((mcnemar_exact(1, 9) - 0.021_484_375).abs() < 1e-12); // 2 · 11 / 1024
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert!((binomial_half_two_sided(10, 30) - 0.098_737_146_705_389_02).abs() < 1e-12);
    }

    #[test]
    fn sign_flip_is_exact_for_small_samples() {
        // Four positive differences: only "all kept" and "all flipped" reach |mean| = 2.5: 2/16.
        let p = pairs(&[(0, 0, 0.0, 1.0), (0, 0, 0.0, 2.0), (0, 0, 0.0, 3.0), (0, 0, 0.0, 4.0)]);
        assert!((sign_flip_p(&p, 0, 1) - 0.125).abs() < 1e-12);
        // Differences 1, 2, 3, −1: |mean| ≥ 1.25 for 6 of 16 sign patterns (enumerated by hand).
        let q = pairs(&[(0, 0, 0.0, 1.0), (0, 0, 0.0, 2.0), (0, 0, 0.0, 3.0), (0, 0, 1.0, 0.0)]);
        assert!((sign_flip_p(&q, 0, 1) - 6.0 / 16.0).abs() < 1e-12);
    }

    #[test]
    fn sample_sd_matches_hand_values() {
        // 2, 4, 4, 4, 5, 5, 7, 9: Σ(x − 5)² = 32, / 7.
        assert!((sample_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]) - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(sample_sd(&[3.0]), 0.0);
    }

    #[test]
    fn stratified_effect_weighs_strata_equally() {
        // Stratum 0: mean diff 1 over 1 pair; stratum 1: mean diff 0 over 3 pairs → 0.5.
        let p = pairs(&[(0, 0, 0.0, 1.0), (1, 0, 1.0, 1.0), (1, 0, 0.0, 0.0), (1, 0, 2.0, 2.0)]);
        assert_eq!(stratified_mean_difference(&p), 0.5);
    }

    #[test]
    fn bootstrap_interval_is_seeded_and_brackets_the_effect() {
        let mut v = Vec::new();
        for s in 0..3 {
            for i in 0..20 {
                v.push(Pair { stratum: i % 4, seed: s, a: (i % 3 == 0) as u8 as f64, b: (i % 5 != 0) as u8 as f64 });
            }
        }
        let (lo, hi) = bootstrap_interval(&v, 7);
        assert_eq!((lo, hi), bootstrap_interval(&v, 7));
        let e = stratified_mean_difference(&v);
        assert!(lo <= e && e <= hi && hi - lo > 0.0, "{lo} {e} {hi}");
    }

    #[test]
    fn verdicts_follow_test_and_direction() {
        assert_eq!(Verdict::decide(0.01, 3.0, true), Verdict::Holds);
        assert_eq!(Verdict::decide(0.01, -3.0, true), Verdict::DoesNotHold);
        assert_eq!(Verdict::decide(0.2, 3.0, true), Verdict::Inconclusive);
        assert_eq!(Verdict::all(&[Verdict::Holds, Verdict::Inconclusive]), Verdict::Inconclusive);
        assert_eq!(Verdict::all(&[Verdict::Holds, Verdict::DoesNotHold]), Verdict::DoesNotHold);
        let c = compare_success("x", &pairs(&[(0, 0, 0.0, 1.0); 12]), true, 1);
        assert_eq!((c.verdict, c.effect), (Verdict::Holds, 100.0));
        assert!((c.p - 2.0 / 4096.0).abs() < 1e-15);
    }
}
