//! The document model every result is written through: [`Table`] (Markdown, CSV, TeX),
//! [`Finding`] (a paper's claim and its paired comparisons) and [`Document`] (a result's files:
//! `.md`, `.csv`, `.tex`, `.json`, each written atomically).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::stats::{Comparison, Verdict};
use super::Provenance;
use crate::error::{Error, Result};
use crate::files::write_atomic;

/// Escapes a string for a CSV field.
pub fn csv_field(s: &str) -> String {
    if s.contains(',') || s.contains('"') || s.contains('\n') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A paper finding and what the simulation says of it, decided by paired tests at 95 %.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Finding {
    /// The claim.
    pub claim: String,
    /// Holds, does not hold (significant the other way) or inconclusive: all of `comparisons`
    /// must hold for it to hold.
    pub verdict: Verdict,
    /// The averages behind it, beside the paper's.
    pub evidence: String,
    /// The paired comparisons that decide it (over every task or object).
    pub comparisons: Vec<Comparison>,
    /// The same comparisons scene by scene (task or object), for the detail section.
    pub per_scene: Vec<Comparison>,
    /// The same comparisons within each ring of the object's offset from the task space's
    /// centre ([`crate::tasks::poses::RINGS`]): `per_ring[i][r]` is comparison `i` in ring `r`
    /// (empty for older runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_ring: Vec<Vec<Comparison>>,
}

/// One comparison of a finding: over everything, scene by scene, ring by ring.
pub type Parts = (Comparison, Vec<Comparison>, Vec<Comparison>);

impl Finding {
    /// Decides a finding from its comparisons.
    pub fn new(claim: &str, evidence: String, comparisons: Vec<Comparison>, per_scene: Vec<Comparison>) -> Finding {
        let verdict = Verdict::all(&comparisons.iter().map(|c| c.verdict).collect::<Vec<_>>());
        Finding { claim: claim.to_string(), verdict, evidence, comparisons, per_scene, per_ring: vec![] }
    }

    /// Decides a finding from its parts (each comparison overall, per scene, per ring).
    pub fn from_parts(claim: &str, evidence: String, parts: Vec<Parts>) -> Finding {
        let mut all = Vec::new();
        let mut per_scene = Vec::new();
        let mut per_ring = Vec::new();
        for (a, s, r) in parts {
            all.push(a);
            per_scene.extend(s);
            per_ring.push(r);
        }
        Finding { per_ring, ..Finding::new(claim, evidence, all, per_scene) }
    }
}

/// `one` applied to the pairs of each ring ([`crate::tasks::poses::RINGS`]); `pairs` holds
/// (ring, pair). `one` gets the ring's label.
pub fn per_ring(
    pairs: &[(usize, crate::report::stats::Pair)],
    one: impl Fn(&str, &[crate::report::stats::Pair]) -> Comparison,
) -> Vec<Comparison> {
    crate::tasks::poses::RINGS
        .iter()
        .enumerate()
        .map(|(r, (label, _, _))| {
            let p: Vec<_> = pairs.iter().filter(|(k, _)| *k == r).map(|(_, p)| *p).collect();
            if p.is_empty() {
                return Comparison {
                    what: label.to_string(),
                    effect: 0.0,
                    unit: String::new(),
                    interval: (0.0, 0.0),
                    p: 1.0,
                    test: "no pairs".into(),
                    pairs: 0,
                    verdict: crate::report::stats::Verdict::Inconclusive,
                };
            }
            one(label, &p)
        })
        .collect()
}

/// The ring comparisons of `findings` as a table: one row per comparison, one column per ring
/// (effect [interval], p, verdict), so a reader sees where a method breaks.
pub fn per_ring_table(findings: &[Finding]) -> Option<Table> {
    use crate::tasks::poses::RINGS;
    if findings.iter().all(|f| f.per_ring.is_empty()) {
        return None;
    }
    let mut t = Table::new(std::iter::once("comparison".to_string()).chain(RINGS.iter().map(|r| r.0.to_string())));
    for f in findings {
        for (c, rings) in f.comparisons.iter().zip(&f.per_ring) {
            let mut row = vec![c.what.clone()];
            for r in rings {
                row.push(if r.pairs == 0 {
                    "no pairs".into()
                } else {
                    format!(
                        "{:+.1} {} [{:+.1}, {:+.1}], p {}, {} ({} pairs)",
                        r.effect,
                        r.unit,
                        r.interval.0,
                        r.interval.1,
                        fmt_p(r.p),
                        r.verdict.text(),
                        r.pairs
                    )
                });
            }
            t.push(row);
        }
    }
    Some(t)
}

/// A comparison in words: "VS+C − VS: +1.3 pp [−5.0, +7.5], p = 0.82 (exact McNemar, ...)",
/// saying so where the test and the interval disagree ([`Comparison::narrow`]).
pub fn comparison_text(c: &Comparison) -> String {
    format!(
        "{}: {:+.1} {} [{:+.1}, {:+.1}], p {} ({}, {} pairs){}",
        c.what,
        c.effect,
        c.unit,
        c.interval.0,
        c.interval.1,
        fmt_p_rel(c.p),
        c.test,
        c.pairs,
        if c.narrow() { NARROW } else { "" }
    )
}

/// What [`comparison_text`] adds to a narrow comparison.
pub const NARROW: &str = "; narrow: p < 0.05, but the interval (training seeds, then poses, resampled) holds 0";

/// A p-value with two significant digits (`< 0.0001` below that).
pub fn fmt_p(p: f64) -> String {
    if p < 1e-4 {
        "< 0.0001".into()
    } else if p < 0.01 {
        format!("{p:.4}")
    } else {
        format!("{p:.2}")
    }
}

/// A p value after "p": "< 0.0001" below the shown precision, "= 0.0123" otherwise.
pub fn fmt_p_rel(p: f64) -> String {
    if p < 1e-4 {
        fmt_p(p)
    } else {
        format!("= {}", fmt_p(p))
    }
}

/// The per-scene comparisons of `findings` as a table.
pub fn per_scene_table(findings: &[Finding]) -> Table {
    let mut t = Table::new(["comparison", "effect", "95 % interval", "p", "verdict"]);
    let mut seen = std::collections::BTreeSet::new();
    for f in findings {
        for c in f.per_scene.iter().filter(|c| seen.insert(c.what.clone())) {
            t.push(vec![
                c.what.clone(),
                format!("{:+.1} {}", c.effect, c.unit),
                format!("[{:+.1}, {:+.1}]", c.interval.0, c.interval.1),
                fmt_p(c.p),
                c.verdict.text().into(),
            ]);
        }
    }
    t
}

/// A table as text cells: the header, which columns are numeric (right-aligned), the rows.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Column titles.
    pub header: Vec<String>,
    /// Right-align column `i` (numbers).
    pub numeric: Vec<bool>,
    /// Rows of cells, as many as the header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column titles; every column but the first is numeric.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Table {
        let header: Vec<String> = header.into_iter().map(Into::into).collect();
        let numeric = (0..header.len()).map(|i| i > 0).collect();
        Table { header, numeric, rows: Vec::new() }
    }

    /// Appends a row.
    pub fn push(&mut self, row: Vec<String>) {
        self.rows.push(row);
    }

    /// GitHub Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n|", self.header.join(" | "));
        for &n in &self.numeric {
            s.push_str(if n { " ---: |" } else { " --- |" });
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("| {} |\n", r.join(" | ")));
        }
        s
    }

    /// CSV (fields quoted where needed).
    pub fn csv(&self) -> String {
        let line = |r: &[String]| r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(",") + "\n";
        let mut s = line(&self.header);
        for r in &self.rows {
            s.push_str(&line(r));
        }
        s
    }

    /// A booktabs `tabular`; `head` replaces the plain header line (multi-row headers).
    pub fn tex(&self, head: Option<&str>) -> String {
        let cols: String = self.numeric.iter().map(|&n| if n { 'c' } else { 'l' }).collect();
        let mut s = format!("\\begin{{tabular}}{{{cols}}}\n\\toprule\n");
        match head {
            Some(h) => s.push_str(h),
            None => s.push_str(&format!("{} \\\\\n", self.header.join(" & "))),
        }
        s.push_str("\\midrule\n");
        for r in &self.rows {
            s.push_str(&format!("{} \\\\\n", r.join(" & ")));
        }
        s.push_str("\\bottomrule\n\\end{tabular}\n");
        s
    }
}

/// One result file set: what a bench reports, as data.
#[derive(Debug, Clone)]
pub struct Document {
    /// File stem (`imitation` → imitation.md, .csv, .tex, .json).
    pub stem: String,
    /// The Markdown title.
    pub title: String,
    /// Where it came from.
    pub provenance: Provenance,
    /// The paragraph under the header that says what the table shows.
    pub intro: String,
    /// The main table (Markdown).
    pub table: Table,
    /// Markdown placed right after the main table (a figure link).
    pub after_table: String,
    /// The main table for TeX (the paper's layout) and its header lines.
    pub tex: (Table, Option<String>),
    /// The paper's findings, checked.
    pub findings: Vec<Finding>,
    /// Further Markdown sections: (heading, body).
    pub sections: Vec<(String, String)>,
    /// One row per episode.
    pub episodes: Table,
    /// Everything, for the .json.
    pub json: serde_json::Value,
}

/// How a run drew its test poses: the reading and, per scene, the draws it replaced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestPoses {
    /// The reading of the paper's test poses (`inside` or `centre`; older runs' `full` reads as
    /// `centre`).
    pub range: crate::tasks::poses::PoseRange,
    /// Per scene: (reason, count) of the redrawn (impossible) poses.
    pub redrawn: Vec<(String, Vec<(String, usize)>)>,
    /// Per scene: draws replaced because the object stuck out of the task space (the inside
    /// reading's support; empty for older runs and the centre reading).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outside: Vec<(String, usize)>,
    /// D's start sampling (`collect.d_start`) and, per scene, (test first views outside its
    /// support, test poses): how much of the test D never showed f (empty for older runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<Coverage>,
}

/// How much of a run's test first views D's start distribution holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// D's start sampling (`square`, `object`, `edges`).
    pub d_start: String,
    /// Per scene: (name, first views outside D's support, test poses).
    pub uncovered: Vec<(String, usize, usize)>,
}

impl Coverage {
    /// (outside, all) over every scene.
    pub fn total(&self) -> (usize, usize) {
        self.uncovered.iter().fold((0, 0), |(a, b), (_, u, n)| (a + u, b + n))
    }

    /// One sentence.
    pub fn text(&self) -> String {
        let (u, n) = self.total();
        let per: Vec<String> = self.uncovered.iter().map(|(s, u, n)| format!("{s} {u}/{n}")).collect();
        format!(
            "D's coverage of the test (`collect.d_start: {}`): {u} of {n} first views ({:.0} %) pair an offset and a \
             relative yaw that D's start distribution never holds ({})",
            self.d_start,
            100.0 * u as f64 / n.max(1) as f64,
            per.join(", ")
        )
    }
}

impl TestPoses {
    /// From a run's scenes (in order), their redraws and their draws outside the reading.
    pub fn new(
        range: crate::tasks::poses::PoseRange,
        scenes: &[String],
        redrawn: &[Vec<(String, usize)>],
        outside: &[usize],
    ) -> Self {
        TestPoses {
            range,
            redrawn: scenes.iter().cloned().zip(redrawn.iter().cloned()).collect(),
            outside: scenes.iter().cloned().zip(outside.iter().copied()).collect(),
            coverage: None,
        }
    }

    /// With D's coverage: `uncovered` first views per scene, of `poses` each.
    pub fn with_coverage(mut self, d_start: &str, uncovered: &[usize], poses: usize) -> Self {
        let uncovered =
            self.redrawn.iter().map(|(s, _)| s.clone()).zip(uncovered).map(|(s, &u)| (s, u, poses)).collect();
        self.coverage = Some(Coverage { d_start: d_start.to_string(), uncovered });
        self
    }

    /// One sentence for a table's introduction.
    pub fn text(&self) -> String {
        use crate::tasks::poses::{reasons_text, PoseRange};
        let range = match self.range {
            PoseRange::Inside => {
                "the whole object inside the 40 × 40 cm task space (`--pose-range inside`, the default reading: centre \
                 uniform, a draw kept when the object's outline at the drawn yaw lies inside the square)"
            }
            PoseRange::Centre => {
                "the object's centre uniform over the whole task space (`--pose-range centre`, the stress reading: \
                 objects near the edges stick out of it)"
            }
        };
        let out: usize = self.outside.iter().map(|(_, k)| k).sum();
        let outside = if out == 0 {
            String::new()
        } else {
            let per: Vec<String> =
                self.outside.iter().filter(|(_, k)| *k > 0).map(|(s, k)| format!("{s}: {k}")).collect();
            format!("; {out} draws that stuck out of the task space were replaced ({})", per.join(", "))
        };
        let total: usize = self.redrawn.iter().flat_map(|(_, r)| r.iter().map(|(_, k)| k)).sum();
        let redrawn = if total == 0 {
            "no draw was impossible".to_string()
        } else {
            let per: Vec<String> = self
                .redrawn
                .iter()
                .filter(|(_, r)| !r.is_empty())
                .map(|(s, r)| format!("{s}: {}", reasons_text(r)))
                .collect();
            format!("{total} impossible draws were redrawn ({})", per.join("; "))
        };
        let coverage = self.coverage.as_ref().map(|c| format!(" {}.", c.text())).unwrap_or_default();
        format!("Test poses: {range}, yaw uniform over ±45° of the training pose{outside}; {redrawn}.{coverage}")
    }
}

/// A number with one decimal, or "–" for a missing (NaN) one.
pub fn fmt1(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.1}")
    }
}

/// A number with no decimals, or "–".
pub fn fmt0(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.0}")
    }
}

impl Document {
    /// The Markdown file.
    pub fn markdown(&self) -> String {
        let mut md = format!("# {}\n\n", self.title);
        md.push_str(&self.provenance.markdown());
        md.push_str(&format!("\n{}\n\n", self.intro));
        md.push_str(&self.table.markdown());
        md.push_str(&self.after_table);
        md.push_str(
            "\n## The paper's findings\n\nEach claim is decided by paired tests over the same poses and networks at \
             95 %: it *holds* when every comparison behind it is significant in the claimed direction, *does not hold* \
             when one is significant the other way, and is *inconclusive* otherwise. Effects are differences of the \
             second method minus the first, averaged over scenes, with a hierarchical bootstrap interval (training \
             seeds, then poses within each scene).\n\n",
        );
        for f in &self.findings {
            md.push_str(&format!("- **{}** — {}: {}\n", self.provenance.verdict(f), f.claim, f.evidence));
            for c in &f.comparisons {
                md.push_str(&format!("  - {}: {}\n", comparison_text(c), c.verdict.text()));
            }
        }
        if self.findings.iter().any(|f| !f.per_scene.is_empty()) {
            md.push_str(&format!(
                "\n## The findings' comparisons scene by scene\n\nThe same paired tests, one scene at a time (each at \
                 95 %, not corrected for the number of comparisons: read them as where an effect comes from, not as \
                 findings of their own).\n\n{}",
                per_scene_table(&self.findings).markdown()
            ));
        }
        if let Some(t) = per_ring_table(&self.findings) {
            md.push_str(&format!(
                "\n## The findings' comparisons by the object's offset from the task space's centre\n\nThe same paired \
                 tests within each ring of the object's larger offset (|x| or |y|) from the task space's centre, so a \
                 reader sees where a method breaks (each ring at 95 %, not corrected for the number of comparisons).\n\n{}",
                t.markdown()
            ));
        }
        for (h, body) in &self.sections {
            md.push_str(&format!("\n## {h}\n\n{body}"));
        }
        md.push_str("\n## Wall time by stage\n\n");
        for (s, t) in &self.provenance.stages {
            md.push_str(&format!("- {s}: {t:.0} s\n"));
        }
        md.push_str(&format!(
            "- total: {:.0} s ({} cache units reused, {} built)\n",
            self.provenance.wall_time_s, self.provenance.units_reused, self.provenance.units_built
        ));
        if !self.provenance.build_cost_text().is_empty() {
            md.push_str("- building every unit, reused ones included (their manifests keep the time):\n");
            for (k, t) in &self.provenance.build_s {
                md.push_str(&format!("  - {k}: {t:.0} s\n"));
            }
        }
        md
    }

    /// Writes `STEM.md`, `.csv`, `.tex` and `.json` into `out`, each atomically.
    pub fn write(&self, out: &Path) -> Result<()> {
        write_atomic(&out.join(format!("{}.md", self.stem)), self.markdown().as_bytes())?;
        let csv = self.provenance.comment("#") + &self.episodes.csv();
        write_atomic(&out.join(format!("{}.csv", self.stem)), csv.as_bytes())?;
        let tex = self.provenance.comment("%") + &self.tex.0.tex(self.tex.1.as_deref());
        write_atomic(&out.join(format!("{}.tex", self.stem)), tex.as_bytes())?;
        let json =
            serde_json::to_vec_pretty(&self.json).map_err(|e| Error::Invalid(format!("encoding the JSON: {e}")))?;
        write_atomic(&out.join(format!("{}.json", self.stem)), &json)
    }
}

/// Whether two recomputed numbers agree (NaN agrees with NaN: an empty cell).
pub fn same_number(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}
