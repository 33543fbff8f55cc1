//! Table II from a finished `bench imitation` run: success per task and method (per-pose Wilson
//! intervals; with several training seeds, the mean over seeds and the between-seed spread),
//! the paper's rows and findings (decided by paired tests, [`crate::report::stats`]), errors,
//! failure reasons and f/g validation errors.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::bench::imitation::ImMethod;
use crate::bench::imitation::{Episode, ImitationRun, NetErrors};
use crate::error::Result;
use crate::estimate::wilson95;
use crate::report::document::{per_ring, Parts};
use crate::report::paper::{self, ImitationRow, Named, PaperTable};
use crate::report::stats::{compare_success, compare_values, sample_sd, Pair};
use crate::report::{fmt0, fmt1, BenchReport, Document, Finding, Provenance, Table, TestPoses};

/// One training seed's success per task and its average.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// Training seed.
    pub seed: u64,
    /// % success per task.
    pub success_pct: BTreeMap<String, f64>,
    /// Mean over tasks.
    pub average: f64,
}

/// One method's row of Table II.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodRow {
    /// Name.
    pub name: String,
    /// % success per task, over every seed's episodes (= the mean over seeds).
    pub success_pct: BTreeMap<String, f64>,
    /// 95 % Wilson interval per task, in %, over the episodes of all seeds.
    pub wilson95_pct: BTreeMap<String, (f64, f64)>,
    /// Standard deviation over training seeds of the per-seed % success, per task (0 with one seed).
    pub seed_sd_pct: BTreeMap<String, f64>,
    /// Mean over tasks (= the mean over seeds of each seed's average).
    pub average: f64,
    /// Standard deviation over training seeds of the per-seed average.
    pub average_seed_sd: f64,
    /// Each training seed's row.
    pub per_seed: Vec<SeedRow>,
}

/// The whole result, as written to imitation.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ImitationReport {
    /// Where it came from.
    pub provenance: Provenance,
    /// Tasks, in order.
    pub tasks: Vec<String>,
    /// Object poses per task.
    pub poses_per_task: usize,
    /// How they were drawn.
    pub test_poses: TestPoses,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// Simulated rows.
    pub methods: Vec<MethodRow>,
    /// The paper's rows (over the tasks run).
    pub paper: Vec<PaperRow>,
    /// The paper's findings, checked.
    pub findings: Vec<Finding>,
    /// Validation errors of f and g per task and seed.
    pub networks: Vec<NetErrors>,
    /// Every rollout, of every seed.
    pub episodes: Vec<Episode>,
}

/// A paper row restricted to the tasks run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PaperRow {
    /// Method.
    pub name: String,
    /// % success per task run (tasks the paper did not run are absent).
    pub success_pct: BTreeMap<String, f64>,
    /// Mean over those tasks.
    pub average: f64,
}

impl BenchReport for ImitationReport {
    const WHAT: &'static str = "imitation result";
    const FIGURE_LINK: Option<&'static str> = Some("success per task and method");

    fn scenes(&self) -> &[String] {
        &self.tasks
    }

    fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    fn poses(&self) -> usize {
        self.poses_per_task
    }

    fn row_names(&self) -> Vec<String> {
        self.methods.iter().map(|r| r.name.clone()).collect()
    }

    fn cells(&self) -> Vec<(&str, u64, &str)> {
        self.episodes.iter().map(|e| (e.task.as_str(), e.seed, e.method.as_str())).collect()
    }

    fn disagreement(&self) -> Option<String> {
        use crate::report::document::same_number as same;
        self.methods.iter().find_map(|r| {
            let again = method_row(&r.name, &self.episodes, &self.tasks, &self.seeds);
            let bad = self
                .tasks
                .iter()
                .find(|t| !same(again.success_pct[*t], r.success_pct.get(*t).copied().unwrap_or(f64::NAN)));
            bad.or(if same(again.average, r.average) { None } else { self.tasks.first() }).map(|t| {
                format!(
                    "{}'s success on {t} is {:?} % in the file but {:.1} % from its episodes (average {:.1} against \
                     {:.1})",
                    r.name,
                    r.success_pct.get(t),
                    again.success_pct[t],
                    r.average,
                    again.average
                )
            })
        })
    }

    fn document(&self) -> Result<Document> {
        document(self)
    }

    fn figure(&self, path: &Path) -> Result<()> {
        let sim: Vec<(String, BTreeMap<String, f64>, f64)> =
            self.methods.iter().map(|m| (m.name.clone(), m.success_pct.clone(), m.average)).collect();
        let pap: Vec<(String, BTreeMap<String, f64>, f64)> =
            self.paper.iter().map(|m| (m.name.clone(), m.success_pct.clone(), m.average)).collect();
        crate::report::figure::success_bars(&self.tasks, &sim, &pap, path)
    }
}

fn pct(eps: &[&Episode]) -> f64 {
    if eps.is_empty() {
        f64::NAN
    } else {
        100.0 * eps.iter().filter(|e| e.success).count() as f64 / eps.len() as f64
    }
}

fn method_row(name: &str, episodes: &[Episode], tasks: &[String], seeds: &[u64]) -> MethodRow {
    let of = |t: &str, s: Option<u64>| -> Vec<&Episode> {
        episodes.iter().filter(|e| e.task == t && e.method == name && s.is_none_or(|s| e.seed == s)).collect()
    };
    let per_seed: Vec<SeedRow> = seeds
        .iter()
        .map(|&s| {
            let success_pct: BTreeMap<String, f64> = tasks.iter().map(|t| (t.clone(), pct(&of(t, Some(s))))).collect();
            let average = success_pct.values().sum::<f64>() / tasks.len().max(1) as f64;
            SeedRow { seed: s, success_pct, average }
        })
        .collect();
    let (mut success_pct, mut wilson95_pct, mut seed_sd_pct) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    for t in tasks {
        let all = of(t, None);
        let k = all.iter().filter(|e| e.success).count();
        let (lo, hi) = wilson95(k, all.len());
        success_pct.insert(t.clone(), pct(&all));
        wilson95_pct.insert(t.clone(), (100.0 * lo, 100.0 * hi));
        seed_sd_pct.insert(t.clone(), sample_sd(&per_seed.iter().map(|r| r.success_pct[t]).collect::<Vec<_>>()));
    }
    let average = success_pct.values().sum::<f64>() / tasks.len().max(1) as f64;
    let average_seed_sd = sample_sd(&per_seed.iter().map(|r| r.average).collect::<Vec<_>>());
    MethodRow { name: name.to_string(), success_pct, wilson95_pct, seed_sd_pct, average, average_seed_sd, per_seed }
}

/// The ring of an episode's object offset from the task space's centre.
fn ring_of(ts: &crate::sim::settings::TaskSpace, e: &Episode) -> usize {
    crate::tasks::poses::ring(crate::tasks::poses::offset(ts, e.object[0], e.object[1]))
}

/// Matched pairs of methods `a` and `b`: the same task, training seed and pose; success as 0/1;
/// each with its ring.
fn success_pairs(run: &ImitationRun, a: &str, b: &str) -> Vec<(usize, Pair)> {
    let (episodes, tasks, seeds) = (&run.episodes, &run.tasks, &run.seeds);
    let key = |e: &Episode| (e.task.clone(), e.seed, e.pose);
    let bs: BTreeMap<_, bool> = episodes.iter().filter(|e| e.method == b).map(|e| (key(e), e.success)).collect();
    episodes
        .iter()
        .filter(|e| e.method == a)
        .filter_map(|e| {
            let other = *bs.get(&key(e))?;
            Some((
                ring_of(&run.test.task_space, e),
                Pair {
                    stratum: tasks.iter().position(|t| *t == e.task)?,
                    seed: seeds.iter().position(|s| *s == e.seed)?,
                    a: e.success as u8 as f64,
                    b: other as u8 as f64,
                },
            ))
        })
        .collect()
}

/// `b` succeeds more often than `a`: over all tasks, task by task and ring by ring.
fn better(run: &ImitationRun, a: &str, b: &str) -> Parts {
    let tasks = &run.tasks;
    let ringed = success_pairs(run, a, b);
    let pairs: Vec<Pair> = ringed.iter().map(|(_, p)| *p).collect();
    let seed = crate::seeds::report(&format!("{a}/{b}"));
    let all = compare_success(&format!("{b} − {a}, all tasks"), &pairs, true, seed);
    let per = tasks
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let p: Vec<Pair> = pairs.iter().filter(|p| p.stratum == i).map(|p| Pair { stratum: 0, ..*p }).collect();
            compare_success(&format!("{b} − {a}, {t}"), &p, true, seed)
        })
        .collect();
    let rings = per_ring(&ringed, |ring, p| compare_success(&format!("{b} − {a}, {ring}"), p, true, seed));
    (all, per, rings)
}

/// Pairs (error at h before g's correction, after it) of `method`'s episodes: horizontal mm;
/// each with its ring.
fn correction_pairs(run: &ImitationRun, method: &str) -> Vec<(usize, Pair)> {
    run.episodes
        .iter()
        .filter(|e| e.method == method)
        .filter_map(|e| {
            Some((
                ring_of(&run.test.task_space, e),
                Pair {
                    stratum: run.tasks.iter().position(|t| *t == e.task)?,
                    seed: run.seeds.iter().position(|s| *s == e.seed)?,
                    a: e.before_correction?[0],
                    b: e.error_h_mm,
                },
            ))
        })
        .collect()
}

/// g's correction lowers the horizontal error at h in `method`'s episodes: over all tasks, and
/// task by task (stratified sign-flip test, bootstrap interval).
fn correction_lowers(run: &ImitationRun, method: &str) -> Parts {
    let tasks = &run.tasks;
    let ringed = correction_pairs(run, method);
    let pairs: Vec<Pair> = ringed.iter().map(|(_, p)| *p).collect();
    let seed = crate::seeds::report(&format!("{method}/before-after"));
    let what = |scope: &str| format!("error at h after − before g, {method}, {scope}");
    let all = compare_values(&what("all tasks"), "mm", &pairs, false, seed);
    let per = tasks
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let p: Vec<Pair> = pairs.iter().filter(|p| p.stratum == i).map(|p| Pair { stratum: 0, ..*p }).collect();
            compare_values(&what(t), "mm", &p, false, seed)
        })
        .collect();
    let rings = per_ring(&ringed, |ring, p| compare_values(&what(ring), "mm", p, false, seed));
    (all, per, rings)
}

/// The paper's Table II findings, each decided by exact McNemar tests on the paired episodes
/// (pooled over tasks, and per task), with the averages beside the paper's.
pub fn findings(rows: &[MethodRow], paper: &[PaperRow], run: &ImitationRun) -> Vec<Finding> {
    let avg = |n: &str| rows.iter().find(|r| r.name == n).map(|r| r.average);
    let pav = |n: &str| paper.iter().find(|r| r.name == n).map(|r| fmt1(r.average)).unwrap_or_else(|| "–".into());
    // The rows by their registry constants, never by display strings: a renamed row keeps its findings.
    let [vs_n, vsc_n, fi_n, fic_n] = [
        ImMethod::VisualServoing,
        ImMethod::VisualServoingCorrection,
        ImMethod::Filtering,
        ImMethod::FilteringCorrection,
    ]
    .map(ImMethod::name);
    let (vs_n, vsc_n, fi_n, fic_n) = (vs_n.as_str(), vsc_n.as_str(), fi_n.as_str(), fic_n.as_str());
    let (pvs, pvsc, pfi, pfic) = (pav(vs_n), pav(vsc_n), pav(fi_n), pav(fic_n));
    let mut out = Vec::new();
    let (Some(vs), Some(vsc), Some(fi), Some(fic)) = (avg(vs_n), avg(vsc_n), avg(fi_n), avg(fic_n)) else { return out };
    let cmp = |a: &str, b: &str| better(run, a, b);
    let finding = |claim: &str, evidence: String, parts: Vec<Parts>| Finding::from_parts(claim, evidence, parts);
    out.push(finding(
        "The last-inch correction raises success (with Visual Servoing and with Filtering)",
        format!(
            "average success: Visual Servoing {vs:.1} % → + Correction {vsc:.1} %; Filtering {fi:.1} % → + Correction {fic:.1} % (paper: {pvs} → {pvsc}; {pfi} → {pfic})"
        ),
        vec![cmp(vs_n, vsc_n), cmp(fi_n, fic_n)],
    ));
    out.push(finding(
        "Filtering beats Visual Servoing (without and with the correction)",
        format!(
            "average success: Filtering {fi:.1} % vs Visual Servoing {vs:.1} %; with correction {fic:.1} % vs {vsc:.1} % (paper: {pfi} vs {pvs}; {pfic} vs {pvsc})"
        ),
        vec![cmp(vs_n, fi_n), cmp(vsc_n, fic_n)],
    ));
    out.push(finding(
        "Filtering + Correction is the best method on average",
        format!(
            "averages: Filtering + Correction {fic:.1} %, Visual Servoing + Correction {vsc:.1} %, Filtering {fi:.1} %, Visual Servoing {vs:.1} % (paper: {pfic}, {pvsc}, {pfi}, {pvs})"
        ),
        vec![cmp(vsc_n, fic_n), cmp(fi_n, fic_n), cmp(vs_n, fic_n)],
    ));
    // The premise of the correction (§III-E): g, trained at h, is more accurate there than
    // where f's approach leaves the arm.
    let mean = |m: &str, before: bool| {
        let v: Vec<f64> = run
            .episodes
            .iter()
            .filter(|e| e.method == m)
            .filter_map(|e| if before { e.before_correction.map(|b| b[0]) } else { Some(e.error_h_mm) })
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let lowers = |m: &str| correction_lowers(run, m);
    out.push(finding(
        "g's correction lowers the error at the bottleneck height (its premise)",
        format!(
            "mean horizontal error at h, before → after g: Visual Servoing + Correction {:.1} → {:.1} mm; Filtering + \
             Correction {:.1} → {:.1} mm (the paper reports no errors for Table II)",
            mean(vsc_n, true),
            mean(vsc_n, false),
            mean(fic_n, true),
            mean(fic_n, false)
        ),
        vec![lowers(vsc_n), lowers(fic_n)],
    ));
    // Rows of methods that are not the paper's (two per method: without and with g): each
    // against Visual Servoing and Filtering at the same correction, with the same tests.
    for own in &run.methods {
        if own.base.spec().paper || own.corrected {
            continue;
        }
        let (n, nc) = (own.name(), ImMethod { corrected: true, ..*own }.name());
        let (Some(a), Some(ac)) = (avg(&n), avg(&nc)) else { continue };
        out.push(finding(
            &format!("Not the paper's: {n} beats Visual Servoing and Filtering (without and with the correction)"),
            format!(
                "average success: {n} {a:.1} % (Visual Servoing {vs:.1} %, Filtering {fi:.1} %); {nc} {ac:.1} % (Visual \
                 Servoing + Correction {vsc:.1} %, Filtering + Correction {fic:.1} %)"
            ),
            vec![cmp(vs_n, &n), cmp(fi_n, &n), cmp(vsc_n, &nc), cmp(fic_n, &nc)],
        ));
    }
    out
}

fn paper_rows(table: &PaperTable<ImitationRow>, tasks: &[String]) -> Vec<PaperRow> {
    table
        .rows
        .iter()
        .map(|r| PaperRow {
            name: r.name().to_string(),
            success_pct: tasks.iter().filter_map(|t| Some((t.clone(), *r.success.get(t)?))).collect(),
            average: r.average(tasks),
        })
        .collect()
}

/// The report of a run.
pub fn report(run: &ImitationRun, provenance: Provenance) -> Result<ImitationReport> {
    let names: Vec<String> = run.methods.iter().map(|m| m.name()).collect();
    let rows: Vec<MethodRow> = names.iter().map(|n| method_row(n, &run.episodes, &run.tasks, &run.seeds)).collect();
    let paper = paper_rows(&paper::table2()?, &run.tasks);
    let findings = findings(&rows, &paper, run);
    Ok(ImitationReport {
        provenance,
        tasks: run.tasks.clone(),
        poses_per_task: run.poses,
        test_poses: run.test.report(&run.tasks, run.poses),
        seeds: run.seeds.clone(),
        methods: rows,
        paper,
        findings,
        networks: run.networks.clone(),
        episodes: run.episodes.clone(),
    })
}

fn document(r: &ImitationReport) -> Result<Document> {
    let multi = r.seeds.len() > 1;
    let source = paper::table2()?.source;
    let intro = format!(
        "% success over {} object poses per task (the same poses for every method{}); 95 % Wilson interval in \
         brackets{}; *paper* rows: {source}. Oracle: the approach goes to the true bottleneck (the ceiling of this \
         simulation). {}",
        r.poses_per_task,
        if multi { " and every training seed" } else { "" },
        if multi {
            format!(
                " (over all {} seeds' episodes), then ± the standard deviation between the {} training seeds",
                r.seeds.len(),
                r.seeds.len()
            )
        } else {
            String::new()
        },
        r.test_poses.text()
    );
    let mut table =
        Table::new(std::iter::once("Method".to_string()).chain(r.tasks.iter().cloned()).chain(["Avg".into()]));
    for m in &r.methods {
        let mut row = vec![m.name.clone()];
        for t in &r.tasks {
            let (lo, hi) = m.wilson95_pct.get(t).copied().unwrap_or((f64::NAN, f64::NAN));
            let sd = if multi { format!(" ±{}", fmt0(m.seed_sd_pct[t])) } else { String::new() };
            row.push(format!("{} [{}–{}]{sd}", fmt0(m.success_pct[t]), fmt0(lo), fmt0(hi)));
        }
        row.push(if multi {
            format!("{:.1} ±{:.1}", m.average, m.average_seed_sd)
        } else {
            format!("{:.1}", m.average)
        });
        table.push(row);
        if let Some(p) = r.paper.iter().find(|p| p.name == m.name) {
            let mut row = vec![format!("*{} (paper)*", m.name)];
            row.extend(
                r.tasks
                    .iter()
                    .map(|t| p.success_pct.get(t).map(|v| format!("*{}*", fmt0(*v))).unwrap_or_else(|| "–".into())),
            );
            row.push(format!("*{}*", fmt1(p.average)));
            table.push(row);
        }
    }
    let mut sections = Vec::new();
    if multi {
        let mut t = Table::new(
            ["Method".to_string(), "seed".into()].into_iter().chain(r.tasks.iter().cloned()).chain(["Avg".into()]),
        );
        for m in &r.methods {
            for s in &m.per_seed {
                let mut row = vec![m.name.clone(), s.seed.to_string()];
                row.extend(r.tasks.iter().map(|t| fmt0(s.success_pct[t])));
                row.push(fmt1(s.average));
                t.push(row);
            }
        }
        sections.push(("% success per training seed".to_string(), t.markdown()));
    }
    let mut errors = Table::new(std::iter::once("Method".to_string()).chain(r.tasks.iter().cloned()));
    for m in &r.methods {
        let mut row = vec![m.name.clone()];
        for t in &r.tasks {
            let e: Vec<&Episode> = r.episodes.iter().filter(|e| &e.task == t && e.method == m.name).collect();
            let n = e.len().max(1) as f64;
            row.push(format!(
                "{:.1} mm / {:.1}°",
                e.iter().map(|e| e.error_mm).sum::<f64>() / n,
                e.iter().map(|e| e.error_deg).sum::<f64>() / n
            ));
        }
        errors.push(row);
    }
    sections.push((
        format!(
            "Bottleneck error at the end of the approach (mean over poses{})",
            if multi { " and seeds" } else { "" }
        ),
        errors.markdown(),
    ));
    let mut reasons = String::new();
    for t in &r.tasks {
        for m in &r.methods {
            let fails: Vec<&Episode> =
                r.episodes.iter().filter(|e| &e.task == t && e.method == m.name && !e.success).collect();
            if let Some(first) = fails.first() {
                let seed = if multi { format!(" (seed {})", first.seed) } else { String::new() };
                reasons.push_str(&format!(
                    "- {t}, {}: {} failures; e.g. pose {}{seed}: {}\n",
                    m.name,
                    fails.len(),
                    first.pose,
                    first.reason.clone().unwrap_or_else(|| "(no reason given)".into())
                ));
            }
        }
    }
    sections.push(("Failure reasons (most common per task and method)".into(), reasons));
    let mut head = vec!["task"];
    if multi {
        head.push("seed");
    }
    head.extend(["f, validation (D)", "g, validation (E)", "f at h", "g at h", "at h: g better?"]);
    let mut nets = Table::new(head.into_iter().map(String::from));
    nets.numeric = vec![false; nets.header.len()];
    for n in &r.networks {
        let v = |a: &[f64; 3]| format!("{:.1}, {:.1}, {:.1}", a[0], a[1], a[2]);
        let mut row = vec![n.task.clone()];
        if multi {
            row.push(n.seed.to_string());
        }
        let h = &n.at_h;
        let better = |k: usize| if h.g[k] < h.f[k] { "yes" } else { "no" };
        row.extend([
            v(&n.f),
            v(&n.g),
            format!("{} ({:.1} mm)", v(&h.f), h.f_pos_mm),
            format!("{} ({:.1} mm)", v(&h.g), h.g_pos_mm),
            format!("x {}, y {}, yaw {}", better(0), better(1), better(2)),
        ]);
        nets.push(row);
    }
    let images = r.networks.first().map_or(0, |n| n.at_h.n);
    let nets_text = format!(
        "RMS error x mm, y mm, yaw ° (mean horizontal error in brackets). *Validation*: each network on the held-out \
         20 % of its own dataset's trajectories. *At h*: both networks on the same {images} held-out views at the \
         bottleneck height (tcp within ±{:.0} mm and ±{:.0}° of the bottleneck: about where f's approach ends), which \
         neither network saw. The paper's premise is that g is the more accurate there.\n\n{}",
        crate::learn::collect::AT_H_POS * 1e3,
        crate::learn::collect::AT_H_YAW.to_degrees(),
        nets.markdown()
    );
    sections.push(("f and g at the bottleneck height".into(), nets_text));
    let mut episodes = Table::new([
        "task",
        "method",
        "seed",
        "pose",
        "object_x",
        "object_y",
        "object_yaw_deg",
        "bottleneck_error_mm",
        "bottleneck_error_h_mm",
        "bottleneck_error_deg",
        "before_correction_h_mm",
        "before_correction_deg",
        "success",
        "failure_reason",
    ]);
    for e in &r.episodes {
        episodes.push(vec![
            e.task.clone(),
            e.method.clone(),
            e.seed.to_string(),
            e.pose.to_string(),
            format!("{:.5}", e.object[0]),
            format!("{:.5}", e.object[1]),
            format!("{:.3}", e.object[2].to_degrees()),
            format!("{:.3}", e.error_mm),
            format!("{:.3}", e.error_h_mm),
            format!("{:.3}", e.error_deg),
            e.before_correction.map(|b| format!("{:.3}", b[0])).unwrap_or_default(),
            e.before_correction.map(|b| format!("{:.3}", b[1])).unwrap_or_default(),
            e.success.to_string(),
            e.reason.clone().unwrap_or_default(),
        ]);
    }
    let cap: Vec<String> = r
        .tasks
        .iter()
        .map(|t| {
            let mut c = t.chars();
            c.next().map(|f| f.to_uppercase().collect::<String>() + c.as_str()).unwrap_or_default()
        })
        .collect();
    let mut tex = Table::new(std::iter::once("Method".to_string()).chain(cap).chain(["Avg".into()]));
    for m in &r.methods {
        let mut row = vec![m.name.clone()];
        row.extend(r.tasks.iter().map(|t| fmt0(m.success_pct[t])));
        row.push(format!("{:.1}", m.average));
        tex.push(row);
    }
    Ok(Document {
        stem: "imitation".into(),
        title: "Table II in simulation: imitation learning from a single demonstration".into(),
        provenance: r.provenance.clone(),
        intro,
        table,
        after_table: "\n![success per task and method](imitation.png)\n".into(),
        tex: (tex, None),
        findings: r.findings.clone(),
        sections,
        episodes,
        json: serde_json::to_value(r).map_err(|e| crate::Error::Invalid(format!("encoding the report: {e}")))?,
    })
}

/// `DIR/index.md` of a `--record DIR` run: the provenance, then one row per episode with its
/// outcome and links to its video and strip.
pub fn record_index(run: &ImitationRun, provenance: &Provenance) -> String {
    let mut s = provenance.markdown();
    s.push_str("\n# Recorded episodes\n\nEach video shows the third-person view beside the wrist camera (3× larger); the bar \
                under them fills as the episode plays: blue while approaching, orange for g's correction, green for the \
                replay of the demo. Each strip holds the key moments.\n\n");
    s.push_str("| task | method | seed | pose | result | error at h (mm) | video | strip |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for e in &run.episodes {
        let Some(m) = run.methods.iter().find(|m| m.name() == e.method) else { continue };
        let stem = crate::bench::video::episode_stem(Path::new(""), &e.task, &m.slug(), e.seed, e.pose);
        let stem = stem.to_string_lossy();
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.1} | [gif]({stem}.gif) | [png]({stem}.png) |\n",
            e.task,
            e.method,
            e.seed,
            e.pose,
            if e.success { "success".to_string() } else { format!("failure: {}", e.reason.as_deref().unwrap_or("")) },
            e.error_h_mm,
        ));
    }
    s
}
