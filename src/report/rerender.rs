//! `c2f report RESULT.json`: a finished run's files written again from its `.json` with this
//! commit's layout (nothing simulated or trained).

use std::path::Path;

use super::{ablation, imitation, reaching, BenchReport, Rendered};
use crate::error::{Error, Result};

/// Which bench wrote a result file, from its provenance's command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultKind {
    /// `bench imitation` (Table II).
    Imitation,
    /// `bench reaching` (Table I).
    Reaching,
    /// `bench ablation`, or `combine` (ablation runs made into one).
    Ablation,
    /// `equivalence` (two Table I runs compared).
    Equivalence,
    /// `readings` (two runs' findings side by side).
    Readings,
}

impl ResultKind {
    /// The bench named after `bench` or `merge` in a provenance's command line (`combine` writes
    /// an ablation).
    /// The program may be `c2f`, a path to it, or `python -m c2f`.
    pub fn of_command(command: &str) -> Option<ResultKind> {
        let all: Vec<&str> = command.split_whitespace().collect();
        let program = all.iter().position(|w| *w == "c2f" || w.ends_with("/c2f")).unwrap_or(0);
        let words = &all[program..];
        match words.get(1) {
            Some(&"equivalence") => return Some(ResultKind::Equivalence),
            Some(&"readings") => return Some(ResultKind::Readings),
            Some(&"combine") => return Some(ResultKind::Ablation),
            _ => {}
        }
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
            "{}: its command `{command}` is none of bench imitation, reaching, ablation, combine, equivalence or readings",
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
            again::<imitation::ImitationReport>(value, json, out, &stem, "bench imitation", &decode)?
        }
        ResultKind::Reaching => again::<reaching::ReachingReport>(value, json, out, &stem, "bench reaching", &decode)?,
        ResultKind::Equivalence => {
            let e: super::equivalence::Equivalence =
                serde_json::from_value(value).map_err(|e| decode("equivalence", e))?;
            e.write(out, &stem)?
        }
        ResultKind::Readings => {
            let r: super::readings::Readings = serde_json::from_value(value).map_err(|e| decode("readings", e))?;
            r.write(out, &stem)?
        }
        ResultKind::Ablation => {
            ablation::write(&serde_json::from_value(value).map_err(|e| decode("bench ablation", e))?, out, &stem)?
        }
    }
    Ok((kind, stem))
}

/// A table's result decoded (errors worded by `decode`, as for every kind), checked against itself
/// and written again.
fn again<R: BenchReport>(
    value: serde_json::Value,
    json: &Path,
    out: &Path,
    stem: &str,
    what: &str,
    decode: &dyn Fn(&str, serde_json::Error) -> Error,
) -> Result<()> {
    let r: R = serde_json::from_value(value).map_err(|e| decode(what, e))?;
    r.check().map_err(|e| Error::Invalid(format!("{}: {e}", json.display())))?;
    r.write(out, stem)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bench_is_found_after_c2f_or_python_dash_m_c2f() {
        let k = ResultKind::of_command;
        assert_eq!(k("c2f bench reaching --quick"), Some(ResultKind::Reaching));
        assert_eq!(k("/usr/bin/c2f merge imitation"), Some(ResultKind::Imitation));
        assert_eq!(k("python -m c2f bench ablation --factors realism"), Some(ResultKind::Ablation));
        assert_eq!(k("c2f bench reaching --out x (from Python: c2f.bench.reaching)"), Some(ResultKind::Reaching));
        assert_eq!(k("python -m c2f readings a.json b.json"), Some(ResultKind::Readings));
        assert_eq!(k("c2f equivalence a.json b.json"), Some(ResultKind::Equivalence));
        assert_eq!(k("c2f combine s0/ablations.json s1/ablations.json --out d"), Some(ResultKind::Ablation));
        assert_eq!(k("c2f train --scene mug"), None);
    }
}
