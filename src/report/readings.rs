//! `c2f readings A.json B.json`: the findings of two runs of the same bench side by side, e.g.
//! Table I under the two readings of the paper's test poses (`--pose-range inside` and
//! `centre`): per finding its verdict under each, and per comparison its effect, interval and p
//! under each. Nothing is recomputed: each side is what its own report decided.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::report::document::{fmt_p, Finding, TestPoses};
use crate::report::equivalence::EqProvenance;
use crate::report::stats::Comparison;
use crate::report::{command_line, git_commit, utc_now, Table};

/// One side: a run's findings and where they came from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Side {
    /// The result file.
    pub path: String,
    /// Its command and commit.
    pub command: String,
    /// See `command`.
    pub git_commit: String,
    /// Its test-pose reading (`inside`, `centre`).
    pub reading: String,
    /// Its findings.
    pub findings: Vec<Finding>,
}

/// The side-by-side comparison.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Readings {
    /// This comparison's command, commit and date (and, rendered again, the rendering's).
    pub provenance: EqProvenance,
    /// The two runs.
    pub sides: [Side; 2],
}

fn read_side(path: &Path) -> Result<(Side, String)> {
    let bytes = std::fs::read(path).map_err(Error::io("reading", path))?;
    let v: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| Error::Invalid(format!("{} is not JSON ({e}); give a bench result's .json", path.display())))?;
    let command = v.pointer("/provenance/command").and_then(|c| c.as_str()).unwrap_or("").to_string();
    let kind = crate::report::ResultKind::of_command(&command);
    let kind = match kind {
        Some(k @ (crate::report::ResultKind::Reaching | crate::report::ResultKind::Imitation)) => k,
        _ => {
            return Err(Error::Invalid(format!(
                "{}: not a bench reaching or imitation result (its command is `{command}`)",
                path.display()
            )))
        }
    };
    let findings: Vec<Finding> = serde_json::from_value(v.get("findings").cloned().unwrap_or_default())
        .map_err(|e| Error::Invalid(format!("{}: its findings do not read ({e})", path.display())))?;
    let poses: TestPoses = serde_json::from_value(v.get("test_poses").cloned().unwrap_or_default())
        .map_err(|e| Error::Invalid(format!("{}: its test poses do not read ({e})", path.display())))?;
    let git_commit = v.pointer("/provenance/git_commit").and_then(|c| c.as_str()).unwrap_or("").to_string();
    let side =
        Side { path: path.display().to_string(), command, git_commit, reading: poses.range.to_string(), findings };
    Ok((side, format!("{kind:?}")))
}

/// Reads two results of the same bench.
pub fn compare(a: &Path, b: &Path) -> Result<Readings> {
    let (sa, ka) = read_side(a)?;
    let (sb, kb) = read_side(b)?;
    if ka != kb {
        return Err(Error::Invalid(format!(
            "{} is a {ka} result and {} a {kb} one: compare two runs of the same bench",
            a.display(),
            b.display()
        )));
    }
    let provenance =
        EqProvenance { command: command_line(), git_commit: git_commit(), date: utc_now(), rendered: None };
    Ok(Readings { provenance, sides: [sa, sb] })
}

fn cell(c: Option<&Comparison>) -> String {
    match c {
        None => "–".into(),
        Some(c) => format!(
            "{:+.1} {} [{:+.1}, {:+.1}], p {}: {}",
            c.effect,
            c.unit,
            c.interval.0,
            c.interval.1,
            fmt_p(c.p),
            c.verdict.text()
        ),
    }
}

impl Readings {
    /// The table: per finding its verdicts, then per comparison both sides' effects.
    pub fn table(&self) -> Table {
        let [a, b] = &self.sides;
        let mut t = Table::new([
            "finding / comparison",
            &format!("{} ({})", a.reading, a.path),
            &format!("{} ({})", b.reading, b.path),
        ]);
        for f in &a.findings {
            let g = b.findings.iter().find(|g| g.claim == f.claim);
            t.push(vec![
                format!("**{}**", f.claim),
                format!("**{}**", f.verdict.text()),
                format!("**{}**", g.map(|g| g.verdict.text()).unwrap_or("–")),
            ]);
            for c in &f.comparisons {
                let other = g.and_then(|g| g.comparisons.iter().find(|d| d.what == c.what));
                t.push(vec![c.what.clone(), cell(Some(c)), cell(other)]);
            }
        }
        for g in b.findings.iter().filter(|g| !a.findings.iter().any(|f| f.claim == g.claim)) {
            t.push(vec![format!("**{}**", g.claim), "–".into(), format!("**{}**", g.verdict.text())]);
        }
        t
    }

    /// Writes `STEM.md`, `.csv` and `.json` into `out`, atomically.
    pub fn write(&self, out: &Path, stem: &str) -> Result<()> {
        std::fs::create_dir_all(out).map_err(Error::io("creating", out))?;
        let [a, b] = &self.sides;
        let t = self.table();
        let p = &self.provenance;
        let rendered = p
            .rendered
            .as_ref()
            .map(|r| {
                format!(
                    "\n> Rendered again from this run's .json by `{}` at git commit `{}`, {}: the sides' findings are \
                     the comparison's; the layout is that commit's.\n\n",
                    r.command, r.git_commit, r.date
                )
            })
            .unwrap_or_default();
        let md = format!(
            "<!-- Generated by `{}`; do not edit by hand. -->\n# The findings under two runs, side by side\n\n\
             - command: `{}`\n- git commit (comparing code): {}\n- date: {}\n{rendered}- {}: `{}` (`{}`, commit {})\n\
             - {}: `{}` (`{}`, commit {})\n\nEach side is its own report's paired tests (effect, 95 % interval, p, \
             verdict); nothing is recomputed here.\n\n{}",
            p.command,
            p.command,
            p.git_commit,
            p.date,
            a.reading,
            a.path,
            a.command,
            a.git_commit,
            b.reading,
            b.path,
            b.command,
            b.git_commit,
            t.markdown()
        );
        write_atomic(&out.join(format!("{stem}.md")), md.as_bytes())?;
        write_atomic(&out.join(format!("{stem}.csv")), t.csv().as_bytes())?;
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Invalid(e.to_string()))?;
        write_atomic(&out.join(format!("{stem}.json")), &json)
    }
}
