//! Table I from a finished `bench reaching` run: per method the mean / min / max position and
//! orientation error (per object over its poses, then averaged over objects, as in the paper;
//! with several training seeds, the mean of each seed's figures and the between-seed spread),
//! beside the paper's numbers, with its findings and f's validation errors.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::bench::reaching::{Episode, ObjectInfo, ReachingRun};
use crate::error::Result;
use crate::estimate::Summary;
use crate::report::document::{per_ring, Parts};
use crate::report::paper::{self, Named};
use crate::report::stats::{compare_noninferior, compare_values, sample_sd, Pair};
use crate::report::{fmt1, BenchReport, Document, Finding, Provenance, Table, TestPoses};
use crate::tasks::poses;

/// Mean / min / max.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mmm {
    /// Mean.
    pub mean: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Mmm {
    const NAN: Mmm = Mmm { mean: f64::NAN, min: f64::NAN, max: f64::NAN };

    fn of(s: Option<Summary>) -> Mmm {
        s.map(|s| Mmm { mean: s.mean, min: s.min, max: s.max }).unwrap_or(Mmm::NAN)
    }

    fn mean_of(v: &[Mmm]) -> Mmm {
        if v.is_empty() {
            return Mmm::NAN;
        }
        let n = v.len() as f64;
        Mmm {
            mean: v.iter().map(|m| m.mean).sum::<f64>() / n,
            min: v.iter().map(|m| m.min).sum::<f64>() / n,
            max: v.iter().map(|m| m.max).sum::<f64>() / n,
        }
    }
}

/// One training seed's Table I figures for one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// Training seed.
    pub seed: u64,
    /// Position error, mm.
    pub pos_mm: Mmm,
    /// Orientation error, degrees.
    pub ori_deg: Mmm,
    /// Horizontal position error, mm.
    pub hpos_mm: Mmm,
}

/// One row of Table I.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodRow {
    /// Method name.
    pub name: String,
    /// Position error, mm (3-D): mean over seeds of each seed's figures.
    pub pos_mm: Mmm,
    /// Orientation error, degrees.
    pub ori_deg: Mmm,
    /// Horizontal position error, mm.
    pub hpos_mm: Mmm,
    /// Standard deviation over training seeds of the mean position error, mm (0 with one seed).
    pub pos_mean_seed_sd: f64,
    /// Standard deviation over training seeds of the mean orientation error, degrees.
    pub ori_mean_seed_sd: f64,
    /// Each training seed's figures.
    pub per_seed: Vec<SeedRow>,
}

/// A paper row.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PaperRow {
    /// Method.
    pub name: String,
    /// Position error, mm.
    pub pos_mm: Mmm,
    /// Orientation error, degrees.
    pub ori_deg: Mmm,
}

/// The whole result, as written to reaching.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReachingReport {
    /// Where it came from.
    pub provenance: Provenance,
    /// Objects, in order.
    pub objects: Vec<String>,
    /// Test poses per object.
    pub poses_per_object: usize,
    /// How they were drawn.
    pub test_poses: TestPoses,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// Table I rows, simulated.
    pub methods: Vec<MethodRow>,
    /// Table I rows, the paper's.
    pub paper: Vec<PaperRow>,
    /// The paper's findings, checked.
    pub findings: Vec<Finding>,
    /// f's validation errors per object and seed.
    pub object_info: Vec<ObjectInfo>,
    /// Every approach, of every seed.
    pub episodes: Vec<Episode>,
}

impl BenchReport for ReachingReport {
    const WHAT: &'static str = "reaching result";
    const FIGURE_LINK: Option<&'static str> = None;

    fn scenes(&self) -> &[String] {
        &self.objects
    }

    fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    fn poses(&self) -> usize {
        self.poses_per_object
    }

    fn row_names(&self) -> Vec<String> {
        self.methods.iter().map(|r| r.name.clone()).collect()
    }

    fn cells(&self) -> Vec<(&str, u64, &str)> {
        self.episodes.iter().map(|e| (e.object.as_str(), e.seed, e.method.as_str())).collect()
    }

    fn disagreement(&self) -> Option<String> {
        use crate::report::document::same_number as same;
        let again = table(&self.episodes, &self.objects, &self.row_names(), &self.seeds);
        again.iter().zip(&self.methods).find_map(|(a, b)| {
            let pairs = [
                (a.pos_mm.mean, b.pos_mm.mean, "position mean"),
                (a.pos_mm.min, b.pos_mm.min, "position min"),
                (a.pos_mm.max, b.pos_mm.max, "position max"),
                (a.ori_deg.mean, b.ori_deg.mean, "orientation mean"),
                (a.hpos_mm.mean, b.hpos_mm.mean, "horizontal position mean"),
            ];
            pairs
                .iter()
                .find(|(x, y, _)| !same(*x, *y))
                .map(|(x, y, what)| format!("{}'s {what} is {y} in the file but {x} from its episodes", b.name))
        })
    }

    fn document(&self) -> Result<Document> {
        document(self)
    }

    fn figure(&self, path: &Path) -> Result<()> {
        let bars =
            |value: &dyn Fn(&Episode) -> f64, mean: &dyn Fn(&MethodRow) -> f64, paper: &dyn Fn(&PaperRow) -> f64| {
                self.methods
                    .iter()
                    .map(|m| {
                        // Each object's mean over its poses (and seeds): the whisker spans them.
                        let per: Vec<f64> = self
                            .objects
                            .iter()
                            .filter_map(|o| {
                                let v: Vec<f64> = self
                                    .episodes
                                    .iter()
                                    .filter(|e| &e.object == o && e.method == m.name)
                                    .map(value)
                                    .collect();
                                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                            })
                            .collect();
                        let lo = per.iter().copied().fold(f64::INFINITY, f64::min);
                        let hi = per.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        let p = self.paper.iter().find(|p| p.name == m.name).map(paper);
                        (m.name.clone(), (mean(m), lo, hi), p)
                    })
                    .collect::<Vec<_>>()
            };
        let pos = bars(&|e| e.pos_mm, &|m| m.pos_mm.mean, &|p| p.pos_mm.mean);
        let ori = bars(&|e| e.ori_deg, &|m| m.ori_deg.mean, &|p| p.ori_deg.mean);
        crate::report::figure::error_bars(&pos, &ori, path)
    }
}

/// Table I for one method over `episodes` (one seed's): per object over its poses, then
/// averaged over objects.
fn seed_row(episodes: &[&Episode], objects: &[String], method: &str, seed: u64) -> SeedRow {
    let per = |f: &dyn Fn(&Episode) -> f64| -> Mmm {
        let sums: Vec<Summary> = objects
            .iter()
            .filter_map(|o| {
                let v: Vec<f64> =
                    episodes.iter().filter(|e| &e.object == o && e.method == method).map(|e| f(e)).collect();
                Summary::of(&v)
            })
            .collect();
        Mmm::of(Summary::average(&sums))
    };
    SeedRow { seed, pos_mm: per(&|e| e.pos_mm), ori_deg: per(&|e| e.ori_deg), hpos_mm: per(&|e| e.hpos_mm) }
}

/// Table I rows.
pub fn table(episodes: &[Episode], objects: &[String], methods: &[String], seeds: &[u64]) -> Vec<MethodRow> {
    methods
        .iter()
        .map(|m| {
            let per_seed: Vec<SeedRow> = seeds
                .iter()
                .map(|&s| {
                    let eps: Vec<&Episode> = episodes.iter().filter(|e| e.seed == s).collect();
                    seed_row(&eps, objects, m, s)
                })
                .collect();
            let pick = |f: fn(&SeedRow) -> Mmm| Mmm::mean_of(&per_seed.iter().map(f).collect::<Vec<_>>());
            MethodRow {
                name: m.clone(),
                pos_mm: pick(|r| r.pos_mm),
                ori_deg: pick(|r| r.ori_deg),
                hpos_mm: pick(|r| r.hpos_mm),
                pos_mean_seed_sd: sample_sd(&per_seed.iter().map(|r| r.pos_mm.mean).collect::<Vec<_>>()),
                ori_mean_seed_sd: sample_sd(&per_seed.iter().map(|r| r.ori_deg.mean).collect::<Vec<_>>()),
                per_seed,
            }
        })
        .collect()
}

/// Matched pairs of methods `a` and `b` (same object, training seed and pose) of `value`, each
/// with the ring of its object's offset from the task space's centre.
fn value_pairs(run: &ReachingRun, a: &str, b: &str, value: fn(&Episode) -> f64) -> Vec<(usize, Pair)> {
    let key = |e: &Episode| (e.object.clone(), e.seed, e.pose);
    let bs: std::collections::BTreeMap<_, f64> =
        run.episodes.iter().filter(|e| e.method == b).map(|e| (key(e), value(e))).collect();
    run.episodes
        .iter()
        .filter(|e| e.method == a)
        .filter_map(|e| {
            let ring = poses::ring(poses::offset(&run.test.task_space, e.object_pose[0], e.object_pose[1]));
            Some((
                ring,
                Pair {
                    stratum: run.objects.iter().position(|o| *o == e.object)?,
                    seed: run.seeds.iter().position(|s| *s == e.seed)?,
                    a: value(e),
                    b: *bs.get(&key(e))?,
                },
            ))
        })
        .collect()
}

/// What a comparison of errors claims of b against a.
#[derive(Clone, Copy)]
enum Claim {
    /// b's error is lower.
    Lower,
    /// b's error is at most this much higher (non-inferiority margin).
    AtMost(f64),
}

/// One comparison of `b` against `a` on position (`pos`) or orientation error, over all objects,
/// object by object and ring by ring.
fn compare(run: &ReachingRun, a: &str, b: &str, pos: bool, claim: Claim) -> Parts {
    let (value, unit, what): (fn(&Episode) -> f64, &str, &str) =
        if pos { (|e| e.pos_mm, "mm", "position") } else { (|e| e.ori_deg, "°", "orientation") };
    let ringed = value_pairs(run, a, b, value);
    let pairs: Vec<Pair> = ringed.iter().map(|(_, p)| *p).collect();
    let seed = crate::seeds::report(&format!("{a}/{b}/{what}"));
    let one = |label: String, p: &[Pair]| match claim {
        Claim::Lower => compare_values(&label, unit, p, false, seed),
        Claim::AtMost(m) => compare_noninferior(&label, unit, p, m, seed),
    };
    let all = one(format!("{b} − {a}, {what} error, all objects"), &pairs);
    let per = run
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let p: Vec<Pair> = pairs.iter().filter(|p| p.stratum == i).map(|p| Pair { stratum: 0, ..*p }).collect();
            one(format!("{b} − {a}, {what} error, {o}"), &p)
        })
        .collect();
    let rings = per_ring(&ringed, |ring, p| one(format!("{b} − {a}, {what} error, {ring}"), p));
    (all, per, rings)
}

/// The paper's three Table I findings, each decided by paired sign-flip tests on the errors
/// (stratified by object), with the means beside the paper's.
pub fn findings(rows: &[MethodRow], paper: &[PaperRow], run: &ReachingRun) -> Vec<Finding> {
    let mut out = Vec::new();
    let get = |n: &str| rows.iter().find(|r| r.name == n).map(|r| (r.pos_mm.mean, r.ori_deg.mean));
    let pp = |n: &str| paper.iter().find(|r| r.name == n).map(|r| (r.pos_mm.mean, r.ori_deg.mean));
    let p2 = |n: &str| pp(n).map(|(p, o)| format!("{p:.1}/{o:.1}")).unwrap_or_else(|| "–".into());
    let p1 = |n: &str| pp(n).map(|(p, _)| format!("{p:.1}")).unwrap_or_else(|| "–".into());
    let finding = |claim: &str, evidence: String, parts: Vec<Parts>| Finding::from_parts(claim, evidence, parts);
    // The methods by their registry constants, never by display strings: a renamed method keeps
    // its findings. Each family in the order Prior, Dropout, Predicted.
    use crate::estimate::Method as M;
    let (vs_n, bp_n, fp_n) = (M::VisualServoing.name(), M::BatchPrior.name(), M::FilteringPrior.name());
    let batch = [M::BatchPrior, M::BatchDropout, M::BatchPredicted].map(M::name);
    let filtering = [M::FilteringPrior, M::FilteringDropout, M::FilteringPredicted].map(M::name);
    if let (Some(vs), Some(bp), Some(fp)) = (get(vs_n), get(bp_n), get(fp_n)) {
        let mut parts = Vec::new();
        for m in [bp_n, fp_n] {
            for pos in [true, false] {
                parts.push(compare(run, vs_n, m, pos, Claim::Lower));
            }
        }
        out.push(finding(
            "Fusing predictions (Batch / Filtering with Prior) beats Visual Servoing",
            format!(
                "mean position / orientation error: Visual Servoing {:.1} mm / {:.1}°, Batch (Prior) {:.1} mm / {:.1}°, Filtering (Prior) {:.1} mm / {:.1}° (paper: {}, {}, {})",
                vs.0,
                vs.1,
                bp.0,
                bp.1,
                fp.0,
                fp.1,
                p2(vs_n),
                p2(bp_n),
                p2(fp_n)
            ),
            parts,
        ));
    }
    let fam = |f: &[&str; 3]| -> Option<[(f64, f64); 3]> { Some([get(f[0])?, get(f[1])?, get(f[2])?]) };
    if let (Some(b), Some(f)) = (fam(&batch), fam(&filtering)) {
        let pb: Vec<String> = batch.iter().map(|n| p1(n)).collect();
        let pf: Vec<String> = filtering.iter().map(|n| p1(n)).collect();
        let mut parts = Vec::new();
        for fam in [&batch, &filtering] {
            for other in &fam[1..] {
                parts.push(compare(run, other, fam[0], true, Claim::Lower));
            }
        }
        out.push(finding(
            "A constant Prior uncertainty beats Dropout and Predicted (mean position error, Batch and Filtering)",
            format!(
                "Batch: Prior {:.1}, Dropout {:.1}, Predicted {:.1} mm; Filtering: Prior {:.1}, Dropout {:.1}, Predicted {:.1} mm (paper: {}; {})",
                b[0].0,
                b[1].0,
                b[2].0,
                f[0].0,
                f[1].0,
                f[2].0,
                pb.join(", "),
                pf.join(", ")
            ),
            parts,
        ));
        let diff = (0..3).map(|i| f[i].0 - b[i].0).sum::<f64>() / 3.0;
        let pd: Vec<String> = (0..3)
            .map(|i| match (pp(filtering[i]), pp(batch[i])) {
                (Some(a), Some(b)) => format!("{:+.1}", a.0 - b.0),
                _ => "–".into(),
            })
            .collect();
        let parts = (0..3).map(|i| compare(run, batch[i], filtering[i], true, Claim::AtMost(0.1))).collect();
        out.push(finding(
            "Filtering is at least as good as Batch (mean position error, within 0.1 mm, for each uncertainty)",
            format!(
                "Filtering − Batch: Prior {:+.2}, Dropout {:+.2}, Predicted {:+.2} mm, average {:+.2} mm (paper: {})",
                f[0].0 - b[0].0,
                f[1].0 - b[1].0,
                f[2].0 - b[2].0,
                diff,
                pd.join(", ")
            ),
            parts,
        ));
    }
    // Methods of the registry that are not the paper's: each against Visual Servoing and
    // Filtering (Prior), the paper's two poles, with the same paired tests.
    for r in rows {
        let own = crate::estimate::Method::from_name(&r.name).is_ok_and(|m| !m.spec().paper);
        let (Some(vs), Some(fp), true) = (get(vs_n), get(fp_n), own) else { continue };
        let mut parts = Vec::new();
        for a in [vs_n, fp_n] {
            for pos in [true, false] {
                parts.push(compare(run, a, &r.name, pos, Claim::Lower));
            }
        }
        out.push(finding(
            &format!("Not the paper's: {} beats Visual Servoing and Filtering (Prior)", r.name),
            format!(
                "mean position / orientation error: {} {:.1} mm / {:.1}°, Visual Servoing {:.1} mm / {:.1}°, Filtering \
                 (Prior) {:.1} mm / {:.1}°",
                r.name, r.pos_mm.mean, r.ori_deg.mean, vs.0, vs.1, fp.0, fp.1
            ),
            parts,
        ));
    }
    out
}

/// The report of a run.
pub fn report(run: &ReachingRun, provenance: Provenance) -> Result<ReachingReport> {
    let names: Vec<String> = run.methods.iter().map(|m| m.name().to_string()).collect();
    let rows = table(&run.episodes, &run.objects, &names, &run.seeds);
    let paper: Vec<PaperRow> = paper::table1()?
        .rows
        .iter()
        .map(|r| PaperRow {
            name: r.name().to_string(),
            pos_mm: Mmm { mean: r.pos_mm[0], min: r.pos_mm[1], max: r.pos_mm[2] },
            ori_deg: Mmm { mean: r.ori_deg[0], min: r.ori_deg[1], max: r.ori_deg[2] },
        })
        .collect();
    let findings = findings(&rows, &paper, run);
    Ok(ReachingReport {
        provenance,
        objects: run.objects.clone(),
        poses_per_object: run.poses,
        test_poses: run.test.report(&run.objects, run.poses),
        seeds: run.seeds.clone(),
        methods: rows,
        paper,
        findings,
        object_info: run.object_info.clone(),
        episodes: run.episodes.clone(),
    })
}

/// Table I's six figures in the paper's order: position and orientation mean, min, max.
fn table_one_cells(pos: &Mmm, ori: &Mmm) -> Vec<String> {
    [pos.mean, ori.mean, pos.min, ori.min, pos.max, ori.max].map(fmt1).to_vec()
}

fn document(r: &ReachingReport) -> Result<Document> {
    let multi = r.seeds.len() > 1;
    let source = paper::table1()?.source;
    let intro = format!(
        "{} objects ({}) × {} poses × {} methods{}. Error between the final tcp pose and the true (artificial) \
         bottleneck: position = 3-D distance in mm, orientation = yaw difference in degrees. Mean, min and max are \
         computed per object over its poses, then averaged over objects (as in the paper){}. *paper* columns: {source}. \
         {}",
        r.objects.len(),
        r.objects.join(", "),
        r.poses_per_object,
        r.methods.len(),
        if multi { format!(" × {} training seeds", r.seeds.len()) } else { String::new() },
        if multi { "; then averaged over the training seeds, ± the standard deviation of the mean between seeds" } else { "" },
        r.test_poses.text()
    );
    let mut table = Table::new([
        "Method",
        "Pos mean",
        "*paper*",
        "Ori mean",
        "*paper*",
        "Pos min",
        "*paper*",
        "Ori min",
        "*paper*",
        "Pos max",
        "*paper*",
        "Ori max",
        "*paper*",
        "Horiz. pos mean",
    ]);
    let mut tex = Table::new(["Estimation Method", "Pos", "Ori", "Pos", "Ori", "Pos", "Ori"]);
    for m in &r.methods {
        let p = r.paper.iter().find(|p| p.name == m.name);
        let pv = |f: &dyn Fn(&PaperRow) -> f64| p.map(|p| format!("*{}*", fmt1(f(p)))).unwrap_or_else(|| "–".into());
        let sd = |v: f64| if multi { format!(" ±{v:.1}") } else { String::new() };
        table.push(vec![
            m.name.clone(),
            fmt1(m.pos_mm.mean) + &sd(m.pos_mean_seed_sd),
            pv(&|p| p.pos_mm.mean),
            fmt1(m.ori_deg.mean) + &sd(m.ori_mean_seed_sd),
            pv(&|p| p.ori_deg.mean),
            fmt1(m.pos_mm.min),
            pv(&|p| p.pos_mm.min),
            fmt1(m.ori_deg.min),
            pv(&|p| p.ori_deg.min),
            fmt1(m.pos_mm.max),
            pv(&|p| p.pos_mm.max),
            fmt1(m.ori_deg.max),
            pv(&|p| p.ori_deg.max),
            fmt1(m.hpos_mm.mean),
        ]);
        tex.push([vec![m.name.clone()], table_one_cells(&m.pos_mm, &m.ori_deg)].concat());
    }
    let tex_head = " & \\multicolumn{2}{c}{Mean Error} & \\multicolumn{2}{c}{Min Error} & \\multicolumn{2}{c}{Max Error}\\\\\n\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\nEstimation Method & Pos & Ori & Pos & Ori & Pos & Ori \\\\\n";
    let mut sections = Vec::new();
    if multi {
        let mut t = Table::new(["Method", "seed", "Pos mean", "Ori mean", "Pos min", "Ori min", "Pos max", "Ori max"]);
        for m in &r.methods {
            for s in &m.per_seed {
                t.push([vec![m.name.clone(), s.seed.to_string()], table_one_cells(&s.pos_mm, &s.ori_deg)].concat());
            }
        }
        sections.push(("Per training seed".to_string(), t.markdown()));
    }
    let mut info = Table::new(if multi {
        vec!["object", "seed", "D samples", "validation RMS x (mm)", "y (mm)", "yaw (°)"]
    } else {
        vec!["object", "D samples", "validation RMS x (mm)", "y (mm)", "yaw (°)"]
    });
    for o in &r.object_info {
        let mut row = vec![o.name.clone()];
        if multi {
            row.push(o.seed.to_string());
        }
        row.extend([
            o.dataset_samples.to_string(),
            format!("{:.1}", o.val_rms[0]),
            format!("{:.1}", o.val_rms[1]),
            format!("{:.1}", o.val_rms[2]),
        ]);
        info.push(row);
    }
    sections.push(("f per object".to_string(), info.markdown()));
    let mut episodes = Table::new([
        "object",
        "method",
        "seed",
        "pose",
        "object_x",
        "object_y",
        "object_yaw_deg",
        "bottleneck_x",
        "bottleneck_y",
        "bottleneck_z",
        "bottleneck_yaw_deg",
        "final_x",
        "final_y",
        "final_z",
        "final_yaw_deg",
        "pos_err_mm",
        "hpos_err_mm",
        "ori_err_deg",
        "steps",
        "predictions",
    ]);
    for e in &r.episodes {
        let f5 = |v: f64| format!("{v:.5}");
        let f3 = |v: f64| format!("{v:.3}");
        episodes.push(vec![
            e.object.clone(),
            e.method.clone(),
            e.seed.to_string(),
            e.pose.to_string(),
            f5(e.object_pose[0]),
            f5(e.object_pose[1]),
            f3(e.object_pose[2].to_degrees()),
            f5(e.bottleneck[0]),
            f5(e.bottleneck[1]),
            f5(e.bottleneck[2]),
            f3(e.bottleneck[3].to_degrees()),
            f5(e.final_tcp[0]),
            f5(e.final_tcp[1]),
            f5(e.final_tcp[2]),
            f3(e.final_tcp[3].to_degrees()),
            f3(e.pos_mm),
            f3(e.hpos_mm),
            f3(e.ori_deg),
            e.steps.to_string(),
            e.predictions.to_string(),
        ]);
    }
    Ok(Document {
        stem: "reaching".into(),
        title: "Table I in simulation: target reaching".into(),
        provenance: r.provenance.clone(),
        intro,
        table,
        after_table: String::new(),
        tex: (tex, Some(tex_head.into())),
        findings: r.findings.clone(),
        sections,
        episodes,
        json: serde_json::to_value(r).map_err(|e| crate::Error::Invalid(format!("encoding the report: {e}")))?,
    })
}
