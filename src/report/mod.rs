//! The result files, one writer for both benches: a bench's findings, rows and paper numbers
//! are described as data ([`Document`]: a main table, findings, sections, per-episode rows, the
//! full JSON) and written as `.md`, `.csv`, `.tex` and `.json` with their provenance (command,
//! git commit, seeds, configuration hash, wall time). The paper's tables are data files
//! (`assets/paper/table1.yaml`, `table2.yaml`, embedded at build time).
//!
//! Nothing here shapes a cache unit: editing a writer rebuilds no dataset, network or episode.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::report::stats::{Comparison, Verdict};

pub mod ablation;
pub mod equivalence;
pub mod figure;
pub mod imitation;
pub mod paper;
pub mod reaching;
pub mod stats;

/// Where a result file came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The command line that produced it.
    pub command: String,
    /// `git rev-parse HEAD` of the source tree (with `-dirty` if it had uncommitted changes outside
    /// `results/`, which a run regenerates).
    pub git_commit: String,
    /// The run's seed (object poses, bottlenecks; the default training seed).
    pub seed: u64,
    /// The training seeds (each its own D, E, f and g).
    pub seeds: Vec<u64>,
    /// The effective configuration.
    pub config: serde_json::Value,
    /// sha256 (16 hex) of the configuration's YAML.
    pub config_hash: String,
    /// Wall time of the whole run, s.
    pub wall_time_s: f64,
    /// Wall time per stage, s.
    pub stages: Vec<(String, f64)>,
    /// UTC date and time of the run.
    pub date: String,
    /// The machine: logical CPUs.
    pub cpus: usize,
    /// Cache units read back by this run (not rebuilt).
    pub units_reused: usize,
    /// Cache units this run built.
    pub units_built: usize,
    /// Build seconds per unit kind, summed over every unit the run used: this run's builds and,
    /// for units read back, their original builds (what the run costs from a cold cache; units
    /// built side by side each count).
    #[serde(default)]
    pub build_s: Vec<(String, f64)>,
    /// A smoke run (`--quick`): too few trajectories, epochs and poses for its verdicts to mean
    /// anything.
    #[serde(default)]
    pub smoke: bool,
    /// Set when the files were written again from the run's `.json` by `c2f report` (the numbers
    /// are the run's; the layout is the rendering commit's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rendered: Option<Rendered>,
}

/// A later rendering of a finished run's files from its `.json` (`c2f report`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rendered {
    /// The command line that rendered it.
    pub command: String,
    /// The git commit of the rendering code.
    pub git_commit: String,
    /// UTC date and time of the rendering.
    pub date: String,
}

/// The git commit of the source tree, `-dirty` when it has uncommitted changes, and a note when
/// the running binary was not built from the checkout's `src/` (a copied or stale binary: the
/// commit would not name the code that ran).
pub fn git_commit() -> String {
    let root = crate::paths::data_root().to_string_lossy().into_owned();
    let root = root.as_str();
    let out = std::process::Command::new("git").args(["-C", root, "rev-parse", "HEAD"]).output();
    let Ok(out) = out else { return "unknown (git not found)".into() };
    if !out.status.success() {
        return "unknown (not a git checkout)".into();
    }
    let mut c = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let dirty = std::process::Command::new("git")
        .args(["-C", root, "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"])
        .output()
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    if dirty {
        c.push_str("-dirty");
    }
    let other = crate::bench::units::Code::built().differences_on_disk(std::path::Path::new(root));
    if !other.is_empty() {
        c.push_str(&format!(
            " (but this binary was built from other sources: {} of src/ differ, e.g. {})",
            other.len(),
            other[0]
        ));
    }
    c
}

/// The current UTC time as `YYYY-MM-DD HH:MM:SS UTC` (no timezone database needed).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86400, secs % 86400);
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days as i64 + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, (rem % 3600) / 60, rem % 60)
}

/// This process's command line, as `c2f ARGS…` (whatever the binary's path).
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        "c2f".into()
    } else {
        format!("c2f {}", args.join(" "))
    }
}

impl Provenance {
    /// Provenance for a run of `cfg` with pose seed `seed` and training seeds `seeds`, started by
    /// the current process's command line.
    pub fn new(cfg: &crate::config::Config, seed: u64, seeds: &[u64]) -> Provenance {
        let command = command_line();
        let yaml = cfg.to_yaml();
        Provenance {
            command,
            git_commit: git_commit(),
            seed,
            seeds: seeds.to_vec(),
            config: serde_json::to_value(cfg).unwrap_or(serde_json::Value::Null),
            config_hash: crate::hash::sha256_hex(yaml.as_bytes())[..16].to_string(),
            wall_time_s: 0.0,
            stages: vec![],
            date: utc_now(),
            cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            units_reused: 0,
            units_built: 0,
            build_s: vec![],
            smoke: false,
            rendered: None,
        }
    }

    /// The sentence saying that the files were rendered again from the run's `.json` (empty when
    /// the run wrote them itself).
    pub fn rendered_text(&self) -> String {
        match &self.rendered {
            None => String::new(),
            Some(r) => format!(
                "\n> Rendered again from this run's .json by `{}` at git commit `{}`, {}: the episodes, errors and \
                 findings are the run's; the layout, and what the report computes from the episodes, are that commit's.\n",
                r.command, r.git_commit, r.date
            ),
        }
    }

    /// How a finding reads in this run: "holds" / "does not hold" / "inconclusive", or, for a
    /// smoke run, that its verdict means nothing.
    pub fn verdict(&self, f: &Finding) -> &'static str {
        if self.smoke {
            "smoke run: verdict not meaningful"
        } else {
            f.verdict.text()
        }
    }

    /// "seed 0" for one training seed equal to the pose seed, else both.
    pub fn seeds_text(&self) -> String {
        if self.seeds == [self.seed] {
            format!("seed {}", self.seed)
        } else {
            let s: Vec<String> = self.seeds.iter().map(|s| s.to_string()).collect();
            format!("pose seed {}, training seeds {}", self.seed, s.join(","))
        }
    }

    /// For a run that read units back: what building all its units took, per kind (empty
    /// when it built everything itself, whose cost the wall time already says).
    pub fn build_cost_text(&self) -> String {
        let total: f64 = self.build_s.iter().map(|(_, t)| t).sum();
        if self.units_reused == 0 || total <= 0.0 {
            return String::new();
        }
        let kinds: Vec<String> = self.build_s.iter().map(|(k, t)| format!("{k} {t:.0} s")).collect();
        format!(
            " {} of its {} cache units were read back, not rebuilt: building all of them took {total:.0} s ({}; units \
             built side by side each count).",
            self.units_reused,
            self.units_reused + self.units_built,
            kinds.join(", ")
        )
    }

    /// A Markdown header block.
    pub fn markdown(&self) -> String {
        let stages: Vec<String> = self.stages.iter().map(|(s, t)| format!("{s} {t:.0} s")).collect();
        format!(
            "<!-- Generated by `{}`; do not edit by hand. -->\n\
             > Generated by `{}` at git commit `{}`, {}, config hash `{}` (full configuration in the .json), \
             {} on {} CPUs; wall time {:.0} s ({}).{}{}\n{}",
            self.command,
            self.command,
            self.git_commit,
            self.seeds_text(),
            self.config_hash,
            self.date,
            self.cpus,
            self.wall_time_s,
            stages.join(", "),
            self.build_cost_text(),
            if self.smoke {
                " **Smoke run (`--quick`): too little data for its verdicts to mean anything.**"
            } else {
                ""
            },
            self.rendered_text()
        )
    }

    /// A one-line comment header for CSV / TeX (`prefix` is `#` or `%`).
    pub fn comment(&self, prefix: &str) -> String {
        let mut s = format!(
            "{prefix} Generated by `{}` at git commit {}, {}, config hash {}, {}, wall time {:.0} s; do not edit by hand.\n",
            self.command,
            self.git_commit,
            self.seeds_text(),
            self.config_hash,
            self.date,
            self.wall_time_s
        );
        if let Some(r) = &self.rendered {
            s.push_str(&format!(
                "{prefix} Rendered again from the run's .json by `{}` at git commit {}, {}.\n",
                r.command, r.git_commit, r.date
            ));
        }
        s
    }
}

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
}

impl Finding {
    /// Decides a finding from its comparisons.
    pub fn new(claim: &str, evidence: String, comparisons: Vec<Comparison>, per_scene: Vec<Comparison>) -> Finding {
        let verdict = Verdict::all(&comparisons.iter().map(|c| c.verdict).collect::<Vec<_>>());
        Finding { claim: claim.to_string(), verdict, evidence, comparisons, per_scene }
    }
}

/// A comparison in words: "VS+C − VS: +1.3 pp [−5.0, +7.5], p = 0.82 (exact McNemar, ...)".
pub fn comparison_text(c: &Comparison) -> String {
    format!(
        "{}: {:+.1} {} [{:+.1}, {:+.1}], p {} ({}, {} pairs)",
        c.what,
        c.effect,
        c.unit,
        c.interval.0,
        c.interval.1,
        if c.p < 1e-4 { "< 0.0001".to_string() } else { format!("= {}", fmt_p(c.p)) },
        c.test,
        c.pairs
    )
}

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

/// How a run drew its test poses: the range and, per scene, the impossible draws it replaced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestPoses {
    /// `full` (the whole task space) or `inset` (shrunk by each object's footprint).
    pub range: crate::tasks::poses::PoseRange,
    /// Per scene: (reason, count) of the redrawn poses.
    pub redrawn: Vec<(String, Vec<(String, usize)>)>,
}

impl TestPoses {
    /// From a run's scenes (in order) and their redraws.
    pub fn new(range: crate::tasks::poses::PoseRange, scenes: &[String], redrawn: &[Vec<(String, usize)>]) -> Self {
        TestPoses { range, redrawn: scenes.iter().cloned().zip(redrawn.iter().cloned()).collect() }
    }

    /// One sentence for a table's introduction.
    pub fn text(&self) -> String {
        use crate::tasks::poses::{reasons_text, PoseRange};
        let range = match self.range {
            PoseRange::Full => "object position uniform over the whole task space",
            PoseRange::Inset => {
                "object position uniform over the task space shrunk by each object's footprint radius (`--pose-range \
                 inset`, easier than the paper's)"
            }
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
        format!("Test poses: {range}, yaw uniform over ±45° of the training pose; {redrawn}.")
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

/// Which bench wrote a result file, from its provenance's command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultKind {
    /// `bench imitation` (Table II).
    Imitation,
    /// `bench reaching` (Table I).
    Reaching,
    /// `bench ablation`.
    Ablation,
}

impl ResultKind {
    /// The bench named after `bench` or `merge` in a provenance's command line.
    pub fn of_command(command: &str) -> Option<ResultKind> {
        let words: Vec<&str> = command.split_whitespace().collect();
        let at = words.iter().position(|w| *w == "bench" || *w == "merge")?;
        match *words.get(at + 1)? {
            "imitation" => Some(ResultKind::Imitation),
            "reaching" => Some(ResultKind::Reaching),
            "ablation" => Some(ResultKind::Ablation),
            _ => None,
        }
    }
}

/// `c2f report`: writes a finished run's files (`.md`, `.csv`, `.tex`, `.png` and the `.json`
/// itself) again from its `.json` into `out`, under the JSON's file stem, with `rendered`
/// recorded in the provenance: nothing is simulated or trained. Returns the kind and the stem.
pub fn rerender(json: &Path, out: &Path, rendered: Rendered) -> Result<(ResultKind, String)> {
    let bytes = std::fs::read(json).map_err(Error::io("reading", json))?;
    let mut value: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| Error::Invalid(format!("{} is not JSON ({e}); give a result's .json", json.display())))?;
    let command = value.pointer("/provenance/command").and_then(|c| c.as_str()).ok_or_else(|| {
        Error::Invalid(format!(
            "{} has no provenance.command: not a result file of c2f's benches (results/*.json)",
            json.display()
        ))
    })?;
    let kind = ResultKind::of_command(command).ok_or_else(|| {
        Error::Invalid(format!(
            "{}: its command `{command}` is none of bench imitation, reaching or ablation",
            json.display()
        ))
    })?;
    let stem = json
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .ok_or_else(|| Error::Invalid(format!("{}: no usable file name", json.display())))?
        .to_string();
    let decode = |what: &str, e: serde_json::Error| {
        Error::Invalid(format!(
            "{} does not read as a {what} result ({e}); it was written by a c2f too different from this one",
            json.display()
        ))
    };
    std::fs::create_dir_all(out).map_err(Error::io("creating", out))?;
    value["provenance"]["rendered"] =
        serde_json::to_value(&rendered).map_err(|e| Error::Invalid(format!("encoding the rendering: {e}")))?;
    match kind {
        ResultKind::Imitation => {
            imitation::write(&serde_json::from_value(value).map_err(|e| decode("bench imitation", e))?, out, &stem)?
        }
        ResultKind::Reaching => {
            reaching::write(&serde_json::from_value(value).map_err(|e| decode("bench reaching", e))?, out, &stem)?
        }
        ResultKind::Ablation => {
            ablation::write(&serde_json::from_value(value).map_err(|e| decode("bench ablation", e))?, out, &stem)?
        }
    }
    Ok((kind, stem))
}
