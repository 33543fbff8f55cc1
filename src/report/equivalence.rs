//! `c2f equivalence OLD.json NEW.json`: do two runs of Table I measure the same errors? Paired
//! two one-sided tests (TOST) per method and over all methods: episodes are matched by (object,
//! training seed, pose, method), and the runs are *equivalent* on a metric when the 90 %
//! hierarchical bootstrap interval of the stratified mean difference (new − old; training
//! seeds, then poses within each object) lies inside ±margin, which is TOST at 5 %. What it is
//! for: a change that only reorders floating-point sums (new kernels) changes every network, so
//! its tables can only be shown to agree with the old ones within a margin, never equal.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::bench::reaching::Episode;
use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::report::stats::{bootstrap_interval_at, stratified_mean_difference, Pair};
use crate::report::{command_line, git_commit, utc_now, Rendered, Table};

/// Margins of the test (the issue's ±1 mm / ±1° by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// Position error margin, mm.
    pub mm: f64,
    /// Yaw error margin, degrees.
    pub deg: f64,
}

impl Default for Margins {
    fn default() -> Self {
        Margins { mm: 1.0, deg: 1.0 }
    }
}

/// One metric of one method (or of all methods together).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Test {
    /// Method, or "all methods".
    pub method: String,
    /// "position (mm)" or "yaw (deg)".
    pub metric: String,
    /// Matched pairs.
    pub pairs: usize,
    /// Mean error of the old and of the new run (stratified by object).
    pub old_mean: f64,
    /// See `old_mean`.
    pub new_mean: f64,
    /// Stratified mean difference new − old.
    pub difference: f64,
    /// 90 % hierarchical bootstrap interval of the difference.
    pub interval: (f64, f64),
    /// The margin it is tested against.
    pub margin: f64,
    /// Whether the interval lies inside ±margin.
    pub equivalent: bool,
    /// Share of pairs whose values are bit-identical.
    pub identical_share: f64,
}

/// Where a comparison came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EqProvenance {
    /// The command line of this comparison.
    pub command: String,
    /// Commit of the comparing code.
    pub git_commit: String,
    /// UTC date.
    pub date: String,
    /// Set when the files were written again from the `.json` by `c2f report`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rendered: Option<Rendered>,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Equivalence {
    /// The command, commit and date of this comparison.
    pub provenance: EqProvenance,
    /// (path, its provenance's command, its commit) of the old and the new run.
    pub old: (String, String, String),
    /// See `old`.
    pub new: (String, String, String),
    /// The margins.
    pub margins: Margins,
    /// Episodes in one run but not the other (left out).
    pub unmatched: usize,
    /// Per method and metric, then "all methods".
    pub tests: Vec<Test>,
}

fn read_run(path: &Path) -> Result<(Vec<Episode>, String, String)> {
    let bytes = std::fs::read(path).map_err(Error::io("reading", path))?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| {
        Error::Invalid(format!("{} is not JSON ({e}); give a bench reaching result's .json", path.display()))
    })?;
    let command = v.pointer("/provenance/command").and_then(|c| c.as_str()).unwrap_or("").to_string();
    if !command.split_whitespace().any(|w| w == "reaching") {
        return Err(Error::Invalid(format!(
            "{}: not a bench reaching result (its command is `{command}`); equivalence compares two Table I runs",
            path.display()
        )));
    }
    let commit = v.pointer("/provenance/git_commit").and_then(|c| c.as_str()).unwrap_or("").to_string();
    let episodes: Vec<Episode> = serde_json::from_value(v.get("episodes").cloned().unwrap_or_default())
        .map_err(|e| Error::Invalid(format!("{}: its episodes do not read ({e})", path.display())))?;
    Ok((episodes, command, commit))
}

/// Compares the runs in `old` and `new` (results' `.json`).
pub fn compare(old: &Path, new: &Path, margins: Margins) -> Result<Equivalence> {
    for (m, what) in [(margins.mm, "--margin-mm"), (margins.deg, "--margin-deg")] {
        if !(m.is_finite() && m > 0.0) {
            return Err(Error::Invalid(format!("{what} must be a positive number, got {m}")));
        }
    }
    let (a, a_cmd, a_commit) = read_run(old)?;
    let (b, b_cmd, b_commit) = read_run(new)?;
    type Key = (String, u64, usize, String);
    let key = |e: &Episode| -> Key { (e.object.clone(), e.seed, e.pose, e.method.clone()) };
    let old_by: BTreeMap<Key, &Episode> = a.iter().map(|e| (key(e), e)).collect();
    let mut matched: Vec<(&Episode, &Episode)> = Vec::new();
    for e in &b {
        if let Some(o) = old_by.get(&key(e)) {
            matched.push((o, e));
        }
    }
    if matched.is_empty() {
        return Err(Error::Invalid(format!(
            "{} and {} share no episode (object, training seed, pose, method): run the same objects, seeds and poses",
            old.display(),
            new.display()
        )));
    }
    let unmatched = a.len() + b.len() - 2 * matched.len();
    let objects: Vec<String> = {
        let mut o: Vec<String> = matched.iter().map(|(x, _)| x.object.clone()).collect();
        o.sort();
        o.dedup();
        o
    };
    let seeds: Vec<u64> = {
        let mut s: Vec<u64> = matched.iter().map(|(x, _)| x.seed).collect();
        s.sort();
        s.dedup();
        s
    };
    let mut methods: Vec<String> = Vec::new();
    for (x, _) in &matched {
        if !methods.contains(&x.method) {
            methods.push(x.method.clone());
        }
    }
    let test = |label: &str, sel: &[&(&Episode, &Episode)], metric: &str, get: fn(&Episode) -> f64, margin: f64| {
        let pairs: Vec<Pair> = sel
            .iter()
            .map(|(o, n)| Pair {
                stratum: objects.iter().position(|x| *x == o.object).unwrap_or(0),
                seed: seeds.iter().position(|s| *s == o.seed).unwrap_or(0),
                a: get(o),
                b: get(n),
            })
            .collect();
        let mean_of = |f: fn(&Pair) -> f64| {
            let p: Vec<Pair> = pairs.iter().map(|q| Pair { a: 0.0, b: f(q), ..*q }).collect();
            stratified_mean_difference(&p)
        };
        let interval = bootstrap_interval_at(&pairs, 0xE0_1A, 0.10);
        Test {
            method: label.to_string(),
            metric: metric.to_string(),
            pairs: pairs.len(),
            old_mean: mean_of(|p| p.a),
            new_mean: mean_of(|p| p.b),
            difference: stratified_mean_difference(&pairs),
            interval,
            margin,
            equivalent: interval.0 > -margin && interval.1 < margin,
            identical_share: pairs.iter().filter(|p| p.a.to_bits() == p.b.to_bits()).count() as f64
                / pairs.len().max(1) as f64,
        }
    };
    type Metric = (&'static str, fn(&Episode) -> f64, f64);
    let metrics: [Metric; 2] = [("position (mm)", |e| e.pos_mm, margins.mm), ("yaw (deg)", |e| e.ori_deg, margins.deg)];
    let mut tests = Vec::new();
    for m in &methods {
        let sel: Vec<&(&Episode, &Episode)> = matched.iter().filter(|(o, _)| &o.method == m).collect();
        for (metric, get, margin) in metrics {
            tests.push(test(m, &sel, metric, get, margin));
        }
    }
    let all: Vec<&(&Episode, &Episode)> = matched.iter().collect();
    for (metric, get, margin) in metrics {
        tests.push(test("all methods", &all, metric, get, margin));
    }
    Ok(Equivalence {
        provenance: EqProvenance { command: command_line(), git_commit: git_commit(), date: utc_now(), rendered: None },
        old: (old.display().to_string(), a_cmd, a_commit),
        new: (new.display().to_string(), b_cmd, b_commit),
        margins,
        unmatched,
        tests,
    })
}

impl Equivalence {
    /// The Markdown report.
    pub fn markdown(&self) -> String {
        let mut md = String::from("# Do two Table I runs measure the same errors?\n\n");
        md.push_str(&format!(
            "- command: `{}`\n- git commit (comparing code): {}\n- date: {}\n- old run: `{}` (`{}`, commit {})\n- new \
             run: `{}` (`{}`, commit {})\n- margins: ±{} mm, ±{}°; episodes in only one run (left out): {}\n",
            self.provenance.command,
            self.provenance.git_commit,
            self.provenance.date,
            self.old.0,
            self.old.1,
            self.old.2,
            self.new.0,
            self.new.1,
            self.new.2,
            self.margins.mm,
            self.margins.deg,
            self.unmatched
        ));
        if let Some(r) = &self.provenance.rendered {
            md.push_str(&format!(
                "\n> Rendered again from this run's .json by `{}` at git commit `{}`, {}: the numbers are the \
                 comparison's; the layout is that commit's.\n",
                r.command, r.git_commit, r.date
            ));
        }
        md.push('\n');
        md.push_str(
            "Episodes are matched by object, training seed, pose and method. A method is *equivalent* on a metric when \
             the 90 % interval of the mean paired difference (new − old, averaged over objects; hierarchical bootstrap \
             over training seeds, then poses) lies inside ±margin: two one-sided tests at 5 %. *Not shown* means the \
             interval reaches past a margin: the runs may differ by that much, or the pairs are too few to tell.\n\n",
        );
        md.push_str(&self.table().markdown());
        md
    }

    /// The table of tests (Markdown in the report, CSV beside it).
    pub fn table(&self) -> Table {
        let mut t = Table::new(["method", "metric", "pairs", "old", "new", "new − old [90 %]", "verdict", "identical"]);
        for x in &self.tests {
            t.push(vec![
                x.method.clone(),
                x.metric.clone(),
                x.pairs.to_string(),
                format!("{:.2}", x.old_mean),
                format!("{:.2}", x.new_mean),
                format!("{:+.2} [{:+.2}, {:+.2}]", x.difference, x.interval.0, x.interval.1),
                if x.equivalent {
                    format!("equivalent (±{})", x.margin)
                } else {
                    format!("not shown (±{})", x.margin)
                },
                format!("{:.0} %", 100.0 * x.identical_share),
            ]);
        }
        t
    }

    /// Writes `STEM.md`, `STEM.csv` and `STEM.json` into `out`, atomically.
    pub fn write(&self, out: &Path, stem: &str) -> Result<()> {
        std::fs::create_dir_all(out).map_err(Error::io("creating", out))?;
        write_atomic(&out.join(format!("{stem}.md")), self.markdown().as_bytes())?;
        let csv = format!(
            "# {} at {} ({}); old {}, new {}\n{}",
            self.provenance.command,
            self.provenance.git_commit,
            self.provenance.date,
            self.old.0,
            self.new.0,
            self.table().csv()
        );
        write_atomic(&out.join(format!("{stem}.csv")), csv.as_bytes())?;
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Invalid(format!("encoding the JSON: {e}")))?;
        write_atomic(&out.join(format!("{stem}.json")), &json)
    }
}
