//! The ablation report (`results/ablations.{md,csv,json,png}`): per factor and level, f's
//! validation error and Table I's errors of Visual Servoing and Filtering (mean over objects,
//! hierarchical bootstrap interval), each level against the base level by a paired test, g
//! against f at h for E's size, and the data-efficiency curve.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::bench::ablation::{FactorRun, LevelRun, METHODS};
use crate::bench::reaching::{Episode, ObjectInfo};
use crate::bench::units::AtH;
use crate::error::Result;
use crate::report::stats::{bootstrap_interval, compare_values, stratified_mean_difference, Comparison, Pair};
use crate::report::{comparison_text, csv_field, fmt1, Finding, Provenance};

/// The data-efficiency finding's claim (the paper's "can automatically improve in performance
/// with more data collection"), by which the curve's reading against the paper finds it.
const DATA_CLAIM: &str = "More data collection improves f (each larger D lowers Filtering (Prior)'s position error)";

/// A mean with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Mean over objects (of each object's mean over seeds and poses).
    pub mean: f64,
    /// Hierarchical bootstrap interval (seeds, then poses within objects).
    pub interval: (f64, f64),
}

impl Estimate {
    fn text(&self) -> String {
        format!("{} [{}–{}]", fmt1(self.mean), fmt1(self.interval.0), fmt1(self.interval.1))
    }
}

/// One method at one level.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Method name.
    pub method: String,
    /// Position error, mm.
    pub pos_mm: Estimate,
    /// Orientation error, degrees.
    pub ori_deg: Estimate,
}

/// One level's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LevelSummary {
    /// The level.
    pub label: String,
    /// Its x value.
    pub value: f64,
    /// This level is the base configuration.
    pub base: bool,
    /// f's validation RMS (x mm, y mm, yaw °), mean over objects and seeds.
    pub f_val_rms: [f64; 3],
    /// Each method's errors.
    pub methods: Vec<MethodSummary>,
    /// Each method's position error against the base level (empty for the base).
    pub against_base: Vec<Comparison>,
    /// Each fused method's position error against Visual Servoing's on the same poses, at this
    /// level (the paper's "fusing predictions beats Visual Servoing"; absent in older runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub against_vs: Vec<Comparison>,
    /// For E's size: f's and g's RMS at h (x mm, y mm, yaw °), mean over objects and seeds.
    pub at_h: Option<([f64; 3], [f64; 3])>,
    /// Collection and training time of the level's new units, s.
    pub train_s: f64,
    /// What the level's datasets and networks cost to build (collect, train), s, built here or
    /// read back (absent in older runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cold_s: Option<(f64, f64)>,
    /// Test first views outside D's support, of all test poses (0 of 0 for older runs).
    #[serde(default, skip_serializing_if = "no_poses")]
    pub uncovered: (usize, usize),
}

fn no_poses(u: &(usize, usize)) -> bool {
    u.1 == 0
}

/// One factor's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FactorSummary {
    /// Name.
    pub name: String,
    /// What it varies.
    pub what: String,
    /// Levels in order.
    pub levels: Vec<LevelSummary>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AblationReport {
    /// Where it came from.
    pub provenance: Provenance,
    /// Objects.
    pub objects: Vec<String>,
    /// Test poses per object.
    pub poses: usize,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// Factors.
    pub factors: Vec<FactorSummary>,
    /// The data-efficiency finding (when D's size ran).
    pub findings: Vec<Finding>,
    /// Visual Servoing's position error as D grows: each larger D against the next smaller on the
    /// same poses, as the finding tests Filtering (Prior) (not a claim of the paper; empty without
    /// D's size, and in runs rendered before it was reported).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vs_steps: Vec<Comparison>,
    /// The test poses' reading (absent in older runs: see [`AblationReport::reading`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_range: Option<crate::tasks::poses::PoseRange>,
    /// Every level's measurements as the run took them (absent in older runs), so that runs of
    /// the same ablation over other training seeds or levels combine into one report without
    /// their cache ([`crate::report::combine`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub records: Option<Records>,
}

/// An ablation's measurements, level by level: what [`report`] computes its summaries from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Records {
    /// Fingerprint of the code and scenes the run's cache keys hash
    /// ([`crate::bench::ablation::keyed_code`]): two runs with the same one, configuration and
    /// pose seed build the same units.
    pub code: String,
    /// Per factor, in the run's order.
    pub factors: Vec<FactorRecords>,
}

/// One factor's levels' measurements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FactorRecords {
    /// Command-line name ("d-size").
    pub name: String,
    /// Per level, in order.
    pub levels: Vec<LevelRecords>,
}

/// One level's measurements over the run's training seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelRecords {
    /// The level ("400 trajectories").
    pub label: String,
    /// The training seeds measured.
    pub seeds: Vec<u64>,
    /// Every approach: object by object, seed by seed, pose by pose, method by method.
    pub episodes: Vec<Episode>,
    /// f's validation errors per object and seed.
    pub object_info: Vec<ObjectInfo>,
    /// Per object: the test poses redrawn (impossible), by reason.
    pub redrawn: Vec<Vec<(String, usize)>>,
    /// Per object: draws replaced because the object stuck out of the task space.
    pub outside: Vec<usize>,
    /// Per object: test first views outside D's support.
    pub uncovered: Vec<usize>,
    /// For E's size: f and g at h per object and seed.
    pub at_h: Vec<(String, u64, AtH)>,
    /// Wall time per stage, s.
    pub stages: Vec<(String, f64)>,
    /// What the level's datasets and networks cost to build (collect, train), s.
    pub cold_s: (f64, f64),
}

impl Records {
    /// The measurements of `runs`.
    pub fn of(runs: &[FactorRun]) -> Records {
        Records {
            code: runs.first().map(|f| f.code.clone()).unwrap_or_default(),
            factors: runs
                .iter()
                .map(|fr| FactorRecords {
                    name: fr.factor.name.to_string(),
                    levels: fr
                        .levels
                        .iter()
                        .map(|l| LevelRecords {
                            label: l.level.label.clone(),
                            seeds: l.run.seeds.clone(),
                            episodes: l.run.episodes.clone(),
                            object_info: l.run.object_info.clone(),
                            redrawn: l.run.test.redrawn.clone(),
                            outside: l.run.test.outside.clone(),
                            uncovered: l.run.test.uncovered.clone(),
                            at_h: l.at_h.clone(),
                            stages: l.run.stages.clone(),
                            cold_s: l.cold_s,
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl AblationReport {
    /// The test poses' reading. Older runs did not record it: an ablation before the two readings
    /// (three methods, no Oracle column) drew centre poses; one with the Oracle column but no
    /// record ran with `--pose-range` as its command line says (inside without it).
    pub fn reading(&self) -> crate::tasks::poses::PoseRange {
        use crate::tasks::poses::PoseRange;
        if let Some(r) = self.pose_range {
            return r;
        }
        let words: Vec<&str> = self.provenance.command.split_whitespace().collect();
        if let Some(i) = words.iter().position(|w| *w == "--pose-range") {
            return words.get(i + 1).and_then(|w| w.parse().ok()).unwrap_or(PoseRange::Centre);
        }
        let oracle = crate::estimate::Method::Oracle.name();
        let has_oracle =
            self.factors.iter().flat_map(|f| &f.levels).any(|l| l.methods.iter().any(|m| m.method == oracle));
        if has_oracle {
            PoseRange::Inside
        } else {
            PoseRange::Centre
        }
    }
}

/// `method`'s episodes in `b`, each paired with the episode of `a`'s method in `a`'s episodes on
/// the same object, seed and pose (against 0 without `a`: the episode's own value).
fn pairs(
    a: Option<(&[Episode], &str)>,
    b: &[Episode],
    method: &str,
    objects: &[String],
    seeds: &[u64],
    ori: bool,
) -> Vec<Pair> {
    let value = |e: &Episode| if ori { e.ori_deg } else { e.pos_mm };
    b.iter()
        .filter(|e| e.method == method)
        .filter_map(|e| {
            let base = match a {
                Some((a, am)) => value(
                    a.iter()
                        .find(|x| x.method == am && x.object == e.object && x.seed == e.seed && x.pose == e.pose)?,
                ),
                None => 0.0,
            };
            Some(Pair {
                stratum: objects.iter().position(|o| *o == e.object)?,
                seed: seeds.iter().position(|s| *s == e.seed)?,
                a: base,
                b: value(e),
            })
        })
        .collect()
}

fn estimate(eps: &[Episode], method: &str, objects: &[String], seeds: &[u64], ori: bool) -> Estimate {
    let p = pairs(None, eps, method, objects, seeds, ori);
    Estimate { mean: stratified_mean_difference(&p), interval: bootstrap_interval(&p, 0xAB1A) }
}

fn mean3(v: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
    let (mut s, mut n) = ([0.0; 3], 0usize);
    for a in v {
        for k in 0..3 {
            s[k] += a[k];
        }
        n += 1;
    }
    s.map(|x| x / n.max(1) as f64)
}

fn summarise(l: &LevelRun, base: &LevelRun, is_base: bool, objects: &[String], seeds: &[u64]) -> LevelSummary {
    let eps = &l.run.episodes;
    let methods = METHODS
        .iter()
        .map(|m| MethodSummary {
            method: m.name().to_string(),
            pos_mm: estimate(eps, m.name(), objects, seeds, false),
            ori_deg: estimate(eps, m.name(), objects, seeds, true),
        })
        .collect();
    let against_base = if is_base {
        vec![]
    } else {
        METHODS
            .iter()
            .map(|m| {
                let p = pairs(Some((&base.run.episodes, m.name())), eps, m.name(), objects, seeds, false);
                compare_values(
                    &format!("{} position error, {} − base", m.name(), l.level.label),
                    "mm",
                    &p,
                    false,
                    crate::seeds::report(&format!("ablation/{}/{}", l.level.label, m.name())),
                )
            })
            .collect()
    };
    let against_vs = against_visual_servoing(eps, &l.level.label, objects, seeds);
    let at_h = (!l.at_h.is_empty())
        .then(|| (mean3(l.at_h.iter().map(|(_, _, h)| h.f)), mean3(l.at_h.iter().map(|(_, _, h)| h.g))));
    LevelSummary {
        label: l.level.label.clone(),
        value: l.level.value,
        base: is_base,
        f_val_rms: mean3(l.run.object_info.iter().map(|o| o.val_rms)),
        methods,
        against_base,
        against_vs,
        at_h,
        uncovered: (l.run.test.uncovered.iter().sum(), l.run.poses * l.run.objects.len()),
        train_s: l.run.stages.iter().filter(|(s, _)| s != "evaluate").map(|(_, t)| t).sum(),
        cold_s: Some(l.cold_s),
    }
}

/// The fused methods (every measured method but Oracle and Visual Servoing) against Visual
/// Servoing on the same poses of one level: fused − Visual Servoing position error, mm (the
/// claim: lower).
fn against_visual_servoing(eps: &[Episode], label: &str, objects: &[String], seeds: &[u64]) -> Vec<Comparison> {
    use crate::estimate::Method;
    let vs = Method::VisualServoing.name();
    METHODS
        .iter()
        .filter(|m| **m != Method::Oracle && **m != Method::VisualServoing)
        .map(|m| {
            let p = pairs(Some((eps, vs)), eps, m.name(), objects, seeds, false);
            compare_values(
                &format!("{} − {vs} position error, {label}", m.name()),
                "mm",
                &p,
                false,
                crate::seeds::report(&format!("ablation/{label}/{} − {vs}", m.name())),
            )
        })
        .collect()
}

/// The report of a finished ablation.
pub fn report(
    runs: &[FactorRun],
    objects: &[String],
    poses: usize,
    seeds: &[u64],
    provenance: Provenance,
) -> AblationReport {
    let mut factors = Vec::new();
    let mut findings = Vec::new();
    let mut vs_steps = Vec::new();
    for fr in runs {
        let base = &fr.levels[fr.factor.base];
        let levels: Vec<LevelSummary> = fr
            .levels
            .iter()
            .enumerate()
            .map(|(i, l)| summarise(l, base, i == fr.factor.base, objects, seeds))
            .collect();
        if fr.factor.name == "d-size" {
            // "Can automatically improve in performance with more data collection": each larger
            // D against the next smaller one, on Filtering (Prior)'s position error.
            let fp = crate::estimate::Method::FilteringPrior.name();
            let by_level: Vec<(&str, &[Episode])> =
                fr.levels.iter().map(|l| (l.level.label.as_str(), l.run.episodes.as_slice())).collect();
            let comps = steps(&by_level, fp, objects, seeds, "");
            // Visual Servoing the same way (its own seeds: Filtering (Prior)'s stay as they were).
            let vs = crate::estimate::Method::VisualServoing.name();
            vs_steps = steps(&by_level, vs, objects, seeds, &format!("/{vs}"));
            // By name: the methods' order is the run's (older runs had no Oracle column).
            let fp_mean =
                |l: &LevelSummary| l.methods.iter().find(|m| m.method == fp).map(|m| m.pos_mm.mean).unwrap_or(f64::NAN);
            let curve: Vec<String> = levels.iter().map(|l| format!("{}: {} mm", l.label, fmt1(fp_mean(l)))).collect();
            findings.push(Finding::new(
                DATA_CLAIM,
                format!("mean position error of Filtering (Prior): {}", curve.join(", ")),
                comps,
                vec![],
            ));
        }
        factors.push(FactorSummary { name: fr.factor.name.to_string(), what: fr.factor.what.to_string(), levels });
    }
    let pose_range = runs.first().and_then(|f| f.levels.first()).map(|l| l.run.test.pose_range);
    AblationReport {
        provenance,
        objects: objects.to_vec(),
        poses,
        seeds: seeds.to_vec(),
        factors,
        findings,
        vs_steps,
        pose_range,
        records: Some(Records::of(runs)),
    }
}

/// `method`'s position error at each level of D's size (label, episodes) against the next smaller
/// level on the same poses (the report seed of each step is its level's label, then `seed_tail`).
fn steps(
    levels: &[(&str, &[Episode])],
    method: &str,
    objects: &[String],
    seeds: &[u64],
    seed_tail: &str,
) -> Vec<Comparison> {
    levels
        .windows(2)
        .map(|w| {
            let ((small, a), (large, b)) = (w[0], w[1]);
            let p = pairs(Some((a, method)), b, method, objects, seeds, false);
            compare_values(
                &format!("{method} position error, {large} − {small}"),
                "mm",
                &p,
                false,
                crate::seeds::report(&format!("ablation/d-size/{large}{seed_tail}")),
            )
        })
        .collect()
}

fn markdown(r: &AblationReport, stem: &str) -> String {
    let mut s = r.provenance.markdown();
    s.push_str(&format!(
        "\n# Ablations: what f's accuracy depends on\n\n{} reaching objects ({}) × {} test poses × {} training seed(s) ({}) per level; \
         one setting changed at a time from the base configuration (marked *base*). Errors as in Table I (final tcp \
         pose against the true bottleneck), mean over objects with a 95 % hierarchical bootstrap interval (training \
         seeds, then poses within each object; the objects are strata, not resampled); *vs base*: each method's \
         position error, the level minus the base level on the same poses, with its interval and stratified \
         sign-flip p (*narrow*: p < 0.05, but the interval, which resamples training seeds, then poses, holds 0: \
         the poses agree, the training seeds do not). f val: f's validation RMS x mm, y mm, yaw °; f at h, g at h (factors that change g): each network's \
         RMS x mm, y mm, yaw ° on the at-h check's 100 held-out views at the bottleneck height; built here: the \
         collection and training this run did for the level (0 where its datasets and networks were read back from \
         the cache, as the base level's are after its first factor); cold cost (newer runs): what the level's datasets and \
         networks took to build, from their manifests whether built here or read back, summed over units (so units \
         built side by side each count). Test poses: {} (`--pose-range {}`). \
         `c2f bench ablation --full` adds the costly levels.\n\n",
        r.objects.len(),
        r.objects.join(", "),
        r.poses,
        r.seeds.len(),
        r.seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(","),
        r.reading().describe(),
        r.reading().name()
    ));
    if !r.findings.is_empty() {
        s.push_str("## Finding\n\n");
        for f in &r.findings {
            s.push_str(&format!("- **{}** — {}: {}\n", r.provenance.verdict(f), f.claim, f.evidence));
            for c in &f.comparisons {
                s.push_str(&format!("  - {}\n", comparison_text(c)));
            }
        }
        if let Some(text) =
            r.factors.iter().find(|f| f.name == "d-size").and_then(|d| against_paper(d, &r.findings, &r.objects))
        {
            s.push_str(&format!("- **Against the paper** — {text}\n"));
        }
        if let Some(text) = r.factors.iter().find(|f| f.name == "d-size").and_then(fusion_by_size) {
            s.push_str(&format!("- **Fusion against Visual Servoing, as D grows** — {text}\n"));
        }
        if let Some(text) = vs_by_size(&r.vs_steps) {
            s.push_str(&format!("- **Visual Servoing as D grows** — {text}\n"));
        }
        s.push_str(&format!("\n![data efficiency]({stem}.png)\n\n"));
    }
    for f in &r.factors {
        s.push_str(&format!("## {} — {}\n\n", f.name, f.what));
        let at_h = f.levels.iter().any(|l| l.at_h.is_some());
        // D's coverage, where the run measured it (older runs did not).
        let cover = f.levels.iter().any(|l| l.uncovered.1 > 0);
        s.push_str(if cover { "| level | f val | first views outside D | " } else { "| level | f val | " });
        // The methods the run measured (older runs had fewer than today's METHODS).
        let names: Vec<&str> =
            f.levels.first().map(|l| l.methods.iter().map(|m| m.method.as_str()).collect()).unwrap_or_default();
        for m in &names {
            s.push_str(&format!("{m} mm | {m} ° | "));
        }
        s.push_str(if at_h { "f at h | g at h | " } else { "" });
        let cold = f.levels.iter().any(|l| l.cold_s.is_some());
        s.push_str(if cold {
            "vs base: position error, mm | cold cost: collect + train, s | built here, s |\n|"
        } else {
            "vs base: position error, mm | built here, s |\n|"
        });
        s.push_str(
            &" --- |".repeat(2 + cover as usize + 2 * names.len() + if at_h { 2 } else { 0 } + 2 + cold as usize),
        );
        s.push('\n');
        for l in &f.levels {
            let v = |a: &[f64; 3]| format!("{:.1}, {:.1}, {:.1}", a[0], a[1], a[2]);
            let (u, n) = l.uncovered;
            let cell = if cover { format!("{u} of {n} | ") } else { String::new() };
            s.push_str(&format!(
                "| {}{} | {} | {cell}",
                l.label,
                if l.base { " (*base*)" } else { "" },
                v(&l.f_val_rms)
            ));
            for m in &l.methods {
                s.push_str(&format!("{} | {} | ", m.pos_mm.text(), m.ori_deg.text()));
            }
            if at_h {
                match &l.at_h {
                    Some((fh, gh)) => s.push_str(&format!("{} | {} | ", v(fh), v(gh))),
                    None => s.push_str("– | – | "),
                }
            }
            let vs: Vec<String> =
                l.against_base.iter().zip(&names).map(|(c, m)| format!("{m}: {}", flagged(c))).collect();
            let vs = if vs.is_empty() { "–".to_string() } else { vs.join("; ") };
            s.push_str(&format!("{vs} | "));
            if cold {
                match l.cold_s {
                    Some((c, t)) => s.push_str(&format!("{c:.0} + {t:.0} | ")),
                    None => s.push_str("– | "),
                }
            }
            s.push_str(&format!("{:.0} |\n", l.train_s));
        }
        s.push('\n');
        s.push_str(&fused_table(f));
    }
    s
}

/// A paired difference with its interval, p and direction: "+1.2 [+0.3, +2.0], p = 0.01 (higher)".
/// [`signed`], marked `narrow` where the test and the interval disagree ([`Comparison::narrow`]).
fn flagged(c: &Comparison) -> String {
    format!("{}{}", signed(c), if c.narrow() { ", narrow" } else { "" })
}

fn signed(c: &Comparison) -> String {
    let word = match c.verdict {
        crate::report::stats::Verdict::Holds => "lower",
        crate::report::stats::Verdict::DoesNotHold => "higher",
        crate::report::stats::Verdict::Inconclusive => "no significant difference",
    };
    format!(
        "{:+.1} [{:+.1}, {:+.1}], p {} ({word})",
        c.effect,
        c.interval.0,
        c.interval.1,
        crate::report::fmt_p_rel(c.p)
    )
}

/// The factor's fused methods against Visual Servoing, level by level (empty for older runs,
/// which did not compare them).
fn fused_table(f: &FactorSummary) -> String {
    let Some(first) = f.levels.iter().find(|l| !l.against_vs.is_empty()) else {
        return String::new();
    };
    let names: Vec<&str> =
        first.against_vs.iter().map(|c| c.what.split(" position error").next().unwrap_or(&c.what)).collect();
    let mut s = format!(
        "Fused against Visual Servoing at each level: the fused method's position error minus Visual Servoing's on the \
         same poses, mm (the paper's claim: lower), with its interval and stratified sign-flip p; *narrow*: p < 0.05, \
         but the interval (training seeds, then poses, resampled) holds 0.\n\n| level | {} |\n|{}\n",
        names.join(" | "),
        " --- |".repeat(1 + names.len())
    );
    for l in f.levels.iter().filter(|l| !l.against_vs.is_empty()) {
        let cells: Vec<String> = l.against_vs.iter().map(flagged).collect();
        s.push_str(&format!("| {}{} | {} |\n", l.label, if l.base { " (*base*)" } else { "" }, cells.join(" | ")));
    }
    s.push('\n');
    s
}

/// D's size against "fusing beats Visual Servoing": Filtering (Prior) − Visual Servoing level by
/// level, and the levels where the claim holds (None for older runs, which did not compare them).
fn fusion_by_size(d: &FactorSummary) -> Option<String> {
    use crate::report::stats::Verdict;
    let fp = crate::estimate::Method::FilteringPrior.name();
    let at: Vec<(&str, &Comparison)> = d
        .levels
        .iter()
        .filter_map(|l| Some((l.label.as_str(), l.against_vs.iter().find(|c| c.what.starts_with(fp))?)))
        .collect();
    if at.is_empty() {
        return None;
    }
    let steps: Vec<String> = at.iter().map(|(l, c)| format!("{l}: {}", signed(c))).collect();
    let with = |v: Verdict| {
        at.iter()
            .filter(|(_, c)| c.verdict == v)
            .map(|(l, c)| if c.narrow() { format!("{l} (narrow)") } else { l.to_string() })
            .collect::<Vec<_>>()
    };
    let list = |v: Vec<String>| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    Some(format!(
        "{fp} − Visual Servoing position error, mm, by D's size: {}. Fusion beats Visual Servoing at: {}; Visual \
         Servoing beats fusion at: {}; no significant difference at: {}.",
        steps.join("; "),
        list(with(Verdict::Holds)),
        list(with(Verdict::DoesNotHold)),
        list(with(Verdict::Inconclusive))
    ))
}

/// Visual Servoing's own error step by step as D grows (None for older runs, which did not test
/// it). Its final error is f's on the last image, near the bottleneck (the controller is exact:
/// Oracle errs 0), so a rise here is f's close-range estimate growing worse with more data.
fn vs_by_size(steps: &[Comparison]) -> Option<String> {
    use crate::report::stats::Verdict;
    if steps.is_empty() {
        return None;
    }
    // "Visual Servoing position error, 400 trajectories − 200 trajectories": the step's levels.
    let label = |c: &Comparison| c.what.split(", ").nth(1).unwrap_or(&c.what).to_string();
    let step = |c: &Comparison| format!("{}: {}", label(c), flagged(c));
    let higher: Vec<String> = steps.iter().filter(|c| c.verdict == Verdict::DoesNotHold).map(label).collect();
    Some(format!(
        "not a claim of the paper; its final error is f's on the last image, near the bottleneck. Its position \
         error, each larger D against the next smaller on the same poses, mm: {}. Significantly higher at: {}.",
        steps.iter().map(step).collect::<Vec<_>>().join("; "),
        if higher.is_empty() { "none".to_string() } else { higher.join(", ") }
    ))
}

/// Where D's size brings Filtering (Prior) to the paper's Table I error (its mean over the
/// paper's seven objects; the curve's is over the ablation's objects): the first level whose
/// interval reaches it, or, if none does, whether the last step still lowers the error (`findings`'
/// last comparison: the largest D against the next smaller).
fn against_paper(d: &FactorSummary, findings: &[Finding], objects: &[String]) -> Option<String> {
    let fp = crate::estimate::Method::FilteringPrior.name();
    let paper = crate::report::paper::table1().ok()?.row(fp)?.pos_mm[0];
    let at: Vec<(&LevelSummary, Estimate)> =
        d.levels.iter().filter_map(|l| Some((l, l.methods.iter().find(|m| m.method == fp)?.pos_mm))).collect();
    let (last, e) = at.last()?;
    let lead = format!(
        "the paper's {fp} error is {} mm (mean over its seven objects; this curve's are over {}, so the comparison is \
         indicative)",
        fmt1(paper),
        objects.join(" and ")
    );
    if let Some((i, (l, e))) = at.iter().enumerate().find(|(_, (_, e))| e.interval.0 <= paper) {
        if e.interval.1 < paper {
            return Some(format!("{lead}: {fp} falls below it at {}, {} mm.", l.label, e.text()));
        }
        // Within reach first; where a larger D then takes the whole interval below it.
        let below = at[i + 1..]
            .iter()
            .find(|(_, e)| e.interval.1 < paper)
            .map(|(l, e)| format!(", and falls below it at {}, {} mm", l.label, e.text()))
            .unwrap_or_default();
        return Some(format!(
            "{lead}: {fp} first comes within reach of it (its interval holds it) at {}, {} mm{below}.",
            l.label,
            e.text()
        ));
    }
    let step = findings
        .iter()
        .find(|f| f.claim == DATA_CLAIM)
        .and_then(|f| f.comparisons.last())
        .map(|c| match c.verdict {
            crate::report::stats::Verdict::Holds => {
                format!("and the last step still lowers it ({}), so more data may yet reach it", comparison_text(c))
            }
            _ => format!("and the last step no longer lowers it significantly ({})", comparison_text(c)),
        })
        .unwrap_or_default();
    Some(format!("{lead}: {fp} stays above it up to {}, {} mm, {step}.", last.label, e.text()))
}

fn csv(r: &AblationReport) -> String {
    let mut s = r.provenance.comment("#");
    s.push_str("factor,level,value,base,method,pos_mm,pos_lo,pos_hi,ori_deg,ori_lo,ori_hi,f_val_x_mm,f_val_y_mm,f_val_yaw_deg\n");
    for f in &r.factors {
        for l in &f.levels {
            for m in &l.methods {
                s.push_str(&format!(
                    "{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
                    f.name,
                    csv_field(&l.label),
                    l.value,
                    l.base,
                    csv_field(&m.method),
                    m.pos_mm.mean,
                    m.pos_mm.interval.0,
                    m.pos_mm.interval.1,
                    m.ori_deg.mean,
                    m.ori_deg.interval.0,
                    m.ori_deg.interval.1,
                    l.f_val_rms[0],
                    l.f_val_rms[1],
                    l.f_val_rms[2]
                ));
            }
        }
    }
    s
}

/// Writes STEM.{md,csv,json} and, when D's size ran, the data-efficiency curve STEM.png into
/// `out` (atomically; `stem`: ablations, unless `c2f report` renders a file of another name).
pub fn write(r: &AblationReport, out: &Path, stem: &str) -> Result<()> {
    use crate::files::write_atomic;
    write_atomic(&out.join(format!("{stem}.md")), markdown(r, stem).as_bytes())?;
    write_atomic(&out.join(format!("{stem}.csv")), csv(r).as_bytes())?;
    let json = serde_json::to_vec_pretty(r).map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
    write_atomic(&out.join(format!("{stem}.json")), &json)?;
    if let Some(d) = r.factors.iter().find(|f| f.name == "d-size") {
        let names: Vec<String> =
            d.levels.first().map(|l| l.methods.iter().map(|m| m.method.clone()).collect()).unwrap_or_default();
        let series: Vec<crate::report::figure::Series> = names
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let pts = d
                    .levels
                    .iter()
                    .map(|l| {
                        (
                            l.value,
                            l.methods[k].pos_mm.mean,
                            l.methods[k].pos_mm.interval.0,
                            l.methods[k].pos_mm.interval.1,
                        )
                    })
                    .collect();
                (m.clone(), pts)
            })
            .collect();
        crate::report::figure::curve(
            "Data efficiency: f trained on more trajectories (reaching objects)",
            "trajectories in D",
            "mean position error, mm",
            &series,
            &out.join(format!("{stem}.png")),
        )?;
    }
    Ok(())
}

/// A test's episode of `method` on `object`, erring `mm` (every other field a placeholder).
#[cfg(test)]
pub(crate) fn test_episode(object: &str, method: &str, seed: u64, pose: usize, mm: f64) -> Episode {
    Episode {
        object: object.into(),
        method: method.into(),
        seed,
        pose,
        object_pose: [0.0; 3],
        bottleneck: [0.0; 4],
        final_tcp: [0.0; 4],
        pos_mm: mm,
        hpos_mm: mm,
        ori_deg: 0.0,
        steps: 1,
        predictions: 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::stats::Verdict;

    fn level(n: usize, mean: f64, lo: f64, hi: f64) -> LevelSummary {
        let fp = crate::estimate::Method::FilteringPrior.name();
        let e = Estimate { mean, interval: (lo, hi) };
        LevelSummary {
            label: format!("{n} trajectories"),
            value: n as f64,
            base: n == 50,
            f_val_rms: [0.0; 3],
            methods: vec![MethodSummary { method: fp.into(), pos_mm: e, ori_deg: e }],
            against_base: vec![],
            against_vs: vec![],
            at_h: None,
            train_s: 0.0,
            uncovered: (0, 0),
            cold_s: Some((1.0, 2.0)),
        }
    }

    fn curve(levels: Vec<LevelSummary>, last: Verdict) -> (FactorSummary, Vec<Finding>) {
        let c = Comparison {
            what: "last step".into(),
            effect: -1.0,
            unit: "mm".into(),
            interval: (-2.0, -0.5),
            p: 0.01,
            test: "sign-flip permutation".into(),
            pairs: 60,
            verdict: last,
        };
        let f = Finding::new(DATA_CLAIM, String::new(), vec![c], vec![]);
        (FactorSummary { name: "d-size".into(), what: String::new(), levels }, vec![f])
    }

    #[test]
    fn the_curve_is_read_against_the_papers_error() {
        let objects = vec!["mug".to_string(), "kettle".to_string()];
        // The paper's Filtering (Prior): 5.2 mm.
        let (d, f) = curve(vec![level(50, 18.0, 13.0, 25.0), level(100, 6.0, 4.9, 8.0)], Verdict::Holds);
        let t = against_paper(&d, &f, &objects).unwrap();
        assert!(t.contains("5.2 mm") && t.contains("within reach of it") && t.contains("at 100 trajectories"), "{t}");
        let (d, f) = curve(
            vec![level(50, 18.0, 13.0, 25.0), level(100, 6.0, 4.9, 8.0), level(200, 2.7, 2.3, 3.2)],
            Verdict::Holds,
        );
        let t = against_paper(&d, &f, &objects).unwrap();
        assert!(
            t.contains("within reach of it (its interval holds it) at 100 trajectories")
                && t.contains("and falls below it at 200 trajectories, 2.7 [2.3–3.2] mm."),
            "{t}"
        );
        let (d, f) = curve(vec![level(50, 4.0, 3.0, 5.0), level(100, 3.0, 2.0, 4.0)], Verdict::Holds);
        assert!(against_paper(&d, &f, &objects).unwrap().contains("falls below it at 50 trajectories"));
        let (d, f) = curve(vec![level(50, 18.0, 13.0, 25.0), level(100, 11.0, 7.0, 18.0)], Verdict::Holds);
        let t = against_paper(&d, &f, &objects).unwrap();
        assert!(t.contains("stays above it up to 100 trajectories") && t.contains("still lowers it"), "{t}");
        let (d, f) = curve(vec![level(50, 18.0, 13.0, 25.0), level(100, 11.0, 7.0, 18.0)], Verdict::Inconclusive);
        assert!(against_paper(&d, &f, &objects).unwrap().contains("no longer lowers it significantly"));
    }

    #[test]
    fn a_level_against_the_base_is_marked_narrow_where_the_seeds_disagree() {
        // The numbers of the author's width over 3 seeds (Visual Servoing there; this fixture's one
        // method is Filtering (Prior)): one network failed, so the poses agree (p < 0.05) while the
        // seed-resampled interval holds 0.
        let c = Comparison {
            what: format!("{} position error", crate::estimate::Method::FilteringPrior.name()),
            effect: 12.9,
            unit: "mm".into(),
            interval: (-0.9, 38.8),
            p: 0.0005,
            test: "sign-flip permutation".into(),
            pairs: 60,
            verdict: Verdict::DoesNotHold,
        };
        let mut l = level(100, 17.6, 4.7, 42.4);
        l.against_base = vec![c.clone()];
        let d = FactorSummary { name: "width".into(), what: String::new(), levels: vec![level(50, 4.7, 3.6, 5.9), l] };
        let r = AblationReport {
            provenance: Provenance::new(&crate::config::Config::default(), 0, &[0, 1, 2]),
            objects: vec!["mug".into(), "kettle".into()],
            poses: 10,
            seeds: vec![0, 1, 2],
            factors: vec![d],
            findings: vec![],
            vs_steps: vec![],
            pose_range: None,
            records: None,
        };
        let md = markdown(&r, "ablations");
        assert!(md.contains("Filtering (Prior): +12.9 [-0.9, +38.8], p = 0.0005 (higher), narrow |"), "{md}");
        // Every seed agreeing: no mark.
        let firm = Comparison { interval: (5.0, 20.0), ..c };
        assert_eq!(flagged(&firm), signed(&firm));
    }

    #[test]
    fn each_fused_method_is_paired_with_visual_servoing_on_the_same_pose() {
        use crate::estimate::Method;
        let objects = vec!["mug".to_string(), "kettle".to_string()];
        let seeds = vec![0, 1];
        // Visual Servoing errs 5 mm everywhere; Filtering (Prior) 2 mm, Filtering (Dropout) 5 mm
        // on even poses and 9 mm on odd ones; Oracle 0 (never compared).
        let mut eps = Vec::new();
        for o in &objects {
            for &seed in &seeds {
                for pose in 0..10 {
                    for (m, mm) in [
                        (Method::Oracle, 0.0),
                        (Method::VisualServoing, 5.0),
                        (Method::FilteringPrior, 2.0),
                        (Method::FilteringDropout, if pose % 2 == 0 { 5.0 } else { 9.0 }),
                    ] {
                        eps.push(test_episode(o, m.name(), seed, pose, mm));
                    }
                }
            }
        }
        let c = against_visual_servoing(&eps, "50 trajectories", &objects, &seeds);
        assert_eq!(c.len(), 2, "{c:?}");
        assert!(c[0].what.starts_with(Method::FilteringPrior.name()), "{}", c[0].what);
        assert_eq!((c[0].effect, c[0].pairs, c[0].verdict), (-3.0, 40, Verdict::Holds));
        assert_eq!((c[1].effect, c[1].pairs, c[1].verdict), (2.0, 40, Verdict::DoesNotHold));
        // The tables read them back per level.
        let mut l = level(50, 2.0, 1.0, 3.0);
        l.against_vs = c;
        let mut small = level(10, 9.0, 8.0, 10.0);
        small.against_vs = vec![Comparison { verdict: Verdict::Inconclusive, ..l.against_vs[0].clone() }];
        let d = FactorSummary { name: "d-size".into(), what: String::new(), levels: vec![small, l] };
        let t = fusion_by_size(&d).unwrap();
        assert!(
            t.contains("beats Visual Servoing at: 50 trajectories;")
                && t.contains("Visual Servoing beats fusion at: none;")
                && t.contains("no significant difference at: 10 trajectories."),
            "{t}"
        );
        let table = fused_table(&d);
        assert!(table.contains("| 50 trajectories (*base*) | -3.0 [-3.0, -3.0], p < 0.0001 (lower) | +2.0"), "{table}");
        // Older runs compared none: no table, no line.
        let old = FactorSummary { levels: vec![level(50, 2.0, 1.0, 3.0)], ..d };
        assert!(fused_table(&old).is_empty() && fusion_by_size(&old).is_none());
    }

    #[test]
    fn visual_servoing_is_tested_step_by_step_as_d_grows() {
        use crate::estimate::Method;
        let objects = vec!["mug".to_string(), "kettle".to_string()];
        let seeds = vec![0, 1];
        // Visual Servoing errs 2 mm everywhere at 200, 2 + 0.1 × pose mm at 400 and 800 (every pair
        // rises or stays from 200 to 400, none moves from 400 to 800); Filtering (Prior) 1 mm.
        let level = |vs: &dyn Fn(usize) -> f64| {
            let mut eps = Vec::new();
            for o in &objects {
                for &seed in &seeds {
                    for pose in 0..10 {
                        eps.push(test_episode(o, Method::VisualServoing.name(), seed, pose, vs(pose)));
                        eps.push(test_episode(o, Method::FilteringPrior.name(), seed, pose, 1.0));
                    }
                }
            }
            eps
        };
        let (a, b, c) = (level(&|_| 2.0), level(&|p| 2.0 + 0.1 * p as f64), level(&|p| 2.0 + 0.1 * p as f64));
        let by: Vec<(&str, &[Episode])> =
            vec![("200 trajectories", &a), ("400 trajectories", &b), ("800 trajectories", &c)];
        let s = steps(&by, Method::VisualServoing.name(), &objects, &seeds, "/vs");
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].what, "Visual Servoing position error, 400 trajectories − 200 trajectories");
        assert_eq!((s[0].pairs, s[0].verdict), (40, Verdict::DoesNotHold));
        assert!((s[0].effect - 0.45).abs() < 1e-9, "{}", s[0].effect);
        // No change at all: no verdict either way.
        assert_eq!((s[1].effect, s[1].verdict), (0.0, Verdict::Inconclusive));
        let t = vs_by_size(&s).unwrap();
        assert!(
            t.contains("400 trajectories − 200 trajectories: +0.5 [")
                && t.contains("Significantly higher at: 400 trajectories − 200 trajectories."),
            "{t}"
        );
        // Runs rendered before it was reported: no line.
        assert!(vs_by_size(&[]).is_none());
    }

    #[test]
    fn a_levels_cold_cost_counts_each_dataset_and_network_once_and_a_reused_networks_dataset_too() {
        use crate::cache::{Artefact, Cache, Unit};
        struct Blob;
        impl Artefact for Blob {
            fn write_files(&self, dir: &Path) -> crate::error::Result<()> {
                std::fs::write(dir.join("blob"), b"x").map_err(crate::error::Error::io("writing", dir))
            }
            fn read_files(_: &Path) -> std::result::Result<Self, String> {
                Ok(Blob)
            }
        }
        let tmp = tempfile::tempdir().unwrap();
        let du = Unit::new("datasets", "mug", "D-s0", serde_json::json!({ "trajectories": 50 }));
        let nu = Unit::new("nets", "mug", "f-s0", serde_json::json!({ "dataset": du.key, "role": "f", "seed": 0 }));
        let eu = Unit::new("episodes", "mug", "x", serde_json::json!({}));
        // A cold run builds the dataset, then the network, then an episode.
        let cold = Cache::new(tmp.path());
        let slow = || {
            std::thread::sleep(std::time::Duration::from_millis(5));
            Ok(Blob)
        };
        cold.get_or_build(&du, slow).unwrap();
        cold.get_or_build(&nu, slow).unwrap();
        cold.get_or_build(&eu, slow).unwrap();
        let d_s = cold.manifest_record(&du.id, &du.key).unwrap().1;
        let n_s = cold.manifest_record(&nu.id, &nu.key).unwrap().1;
        assert!(d_s > 0.0 && n_s > 0.0);
        assert_eq!(crate::bench::ablation::cold_cost(&cold, &cold.events()), (d_s, n_s));
        // A later run reads the network back (twice) and never opens the dataset: the dataset's
        // cost still counts, once, from its manifest.
        let warm = Cache::new(tmp.path());
        warm.get_or_build(&nu, || -> crate::error::Result<Blob> { panic!("built again") }).unwrap();
        warm.get_or_build(&nu, || -> crate::error::Result<Blob> { panic!("built again") }).unwrap();
        assert!(warm.events().iter().all(|e| e.id.kind == "nets"));
        assert_eq!(crate::bench::ablation::cold_cost(&warm, &warm.events()), (d_s, n_s));
        // A bench's header counts the same way, per kind, episodes too.
        let e_s = cold.manifest_record(&eu.id, &eu.key).unwrap().1;
        let all = crate::bench::cold_seconds(&cold, &cold.events());
        assert_eq!(all, vec![("datasets".into(), d_s), ("episodes".into(), e_s), ("nets".into(), n_s)]);
        assert_eq!(
            crate::bench::cold_seconds(&warm, &warm.events()),
            vec![("datasets".into(), d_s), ("nets".into(), n_s)]
        );
    }
}
