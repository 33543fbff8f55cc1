//! `c2f report`: a committed result's files written again from its `.json` hold the same numbers
//! (the JSON carries everything the report shows), say that they were rendered again, and bad
//! input is refused with a message that names it.
//!
//! When a report's layout changes on purpose, this test fails on the committed files until they
//! are rendered again (`c2f report results/X.json`), which keeps `results/` in step with the code.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn c2f(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_c2f")).args(args).output().unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The JSON without the fields a later rendering adds: `provenance.rendered`, and `build_s`
/// when it is empty (older runs did not write it; it defaults to empty).
fn normalised(p: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    let prov = v.get_mut("provenance").and_then(|p| p.as_object_mut()).unwrap();
    prov.remove("rendered");
    if prov.get("build_s").is_some_and(|b| b.as_array().is_some_and(|a| a.is_empty())) {
        prov.remove("build_s");
    }
    v
}

fn table_rows(md: &str) -> Vec<&str> {
    md.lines().filter(|l| l.starts_with("| ") && l.chars().any(|c| c.is_ascii_digit())).collect()
}

#[test]
fn rendering_a_committed_result_again_keeps_every_number() {
    let results = root().join("results");
    // Every result's JSON, in results/ and every folder below it (results/ablation-schedule/,
    // results/ablation-width/per-seed-author/ ...).
    let mut jsons = Vec::new();
    let mut dirs = vec![results.clone()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|e| e == "json") {
                jsons.push(p);
            }
        }
    }
    jsons.sort();
    assert!(jsons.len() >= 3, "expected the committed tables' JSON in results/, found {jsons:?}");
    let tmp = tempfile::tempdir().unwrap();
    for json in &jsons {
        let stem = json.file_stem().unwrap().to_str().unwrap();
        let out = tmp.path().join(json.strip_prefix(&results).unwrap()).with_extension("");
        let o = c2f(&["report", json.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{stem}: {}", String::from_utf8_lossy(&o.stderr));
        let new_json = out.join(format!("{stem}.json"));
        assert_eq!(normalised(json), normalised(&new_json), "{stem}: the JSON changed on the way through");
        let old_md = std::fs::read_to_string(json.with_extension("md")).unwrap();
        let new_md = std::fs::read_to_string(out.join(format!("{stem}.md"))).unwrap();
        assert!(new_md.contains("Rendered again from this run's .json by `c2f report"), "{stem}: no rendering note");
        let rows = table_rows(&new_md);
        assert!(!rows.is_empty(), "{stem}: no table rows");
        for row in table_rows(&old_md) {
            assert!(rows.contains(&row), "{stem}: the committed row\n{row}\nis not in the rendered report");
        }
        assert!(out.join(format!("{stem}.csv")).exists(), "{stem}.csv not written");
        // The figure, where the run drew one (an ablation without D's size has none).
        if json.with_extension("png").exists() {
            assert!(out.join(format!("{stem}.png")).exists(), "{stem}.png not written");
        }
        // Rendering the rendered files again changes nothing but the note's date.
        let again = out.with_extension("again");
        let o = c2f(&["report", new_json.to_str().unwrap(), "--out", again.to_str().unwrap()]);
        assert!(o.status.success(), "{stem} again: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(
            table_rows(&new_md),
            table_rows(&std::fs::read_to_string(again.join(format!("{stem}.md"))).unwrap())
        );
    }
}

#[test]
fn report_refuses_what_is_not_a_result() {
    let tmp = tempfile::tempdir().unwrap();
    let check = |o: Output, names: &[&str]| {
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        for n in names {
            assert!(e.contains(n), "the message does not name {n:?}:\n{e}");
        }
    };
    let missing = tmp.path().join("missing.json");
    check(c2f(&["report", missing.to_str().unwrap()]), &["missing.json"]);
    let not_json = tmp.path().join("notes.json");
    std::fs::write(&not_json, "not json").unwrap();
    check(c2f(&["report", not_json.to_str().unwrap()]), &["notes.json", "not JSON"]);
    let other = tmp.path().join("other.json");
    std::fs::write(&other, r#"{"name": 1}"#).unwrap();
    check(c2f(&["report", other.to_str().unwrap()]), &["other.json", "provenance"]);
    let tasks = tmp.path().join("tasks.json");
    std::fs::write(&tasks, r#"{"provenance": {"command": "c2f tasks-report"}}"#).unwrap();
    check(c2f(&["report", tasks.to_str().unwrap()]), &["tasks.json", "c2f tasks-report"]);
    let broken = tmp.path().join("reaching.json");
    std::fs::write(&broken, r#"{"provenance": {"command": "c2f bench reaching"}}"#).unwrap();
    check(c2f(&["report", broken.to_str().unwrap()]), &["reaching.json", "bench reaching"]);
    // Nothing was written beside the refused files.
    let mut names: Vec<String> =
        std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["notes.json", "other.json", "reaching.json", "tasks.json"]);
}

#[test]
fn readings_puts_two_runs_findings_side_by_side_and_refuses_two_benches() {
    let r = root().join("results");
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (r.join("reaching.json"), r.join("reaching-thorough.json"));
    let o = c2f(&["readings", a.to_str().unwrap(), b.to_str().unwrap(), "--out", tmp.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(tmp.path().join("readings.md")).unwrap();
    // Every finding of each side, with its verdict, and each comparison's numbers from its own report.
    let side: serde_json::Value = serde_json::from_slice(&std::fs::read(&b).unwrap()).unwrap();
    for f in side["findings"].as_array().unwrap() {
        assert!(md.contains(f["claim"].as_str().unwrap()), "missing finding {}", f["claim"]);
        let c = &f["comparisons"][0];
        let cell = format!(
            "{:+.1} {} [{:+.1}, {:+.1}]",
            c["effect"].as_f64().unwrap(),
            c["unit"].as_str().unwrap(),
            c["interval"][0].as_f64().unwrap(),
            c["interval"][1].as_f64().unwrap()
        );
        assert!(md.contains(&cell), "missing {cell}");
    }
    assert!(tmp.path().join("readings.csv").exists() && tmp.path().join("readings.json").exists());
    let o = c2f(&[
        "readings",
        a.to_str().unwrap(),
        r.join("imitation.json").to_str().unwrap(),
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("same bench"));
}

#[test]
fn report_refuses_a_file_that_disagrees_with_itself() {
    let r = root().join("results");
    let tmp = tempfile::tempdir().unwrap();
    let doc =
        |name: &str| -> serde_json::Value { serde_json::from_slice(&std::fs::read(r.join(name)).unwrap()).unwrap() };
    let refuse = |v: serde_json::Value, names: &[&str], case: &str| {
        let f = tmp.path().join(format!("{case}.json"));
        std::fs::write(&f, serde_json::to_vec(&v).unwrap()).unwrap();
        let out = tmp.path().join(case);
        let o = c2f(&["report", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{case}: {e}");
        for n in names {
            assert!(e.contains(n), "{case}: the message does not name {n:?}:\n{e}");
        }
        assert!(!out.join(format!("{case}.md")).exists(), "{case}: rendered anyway");
    };
    let mut v = doc("reaching.json");
    v["episodes"] = serde_json::json!([]);
    refuse(v, &["has 0 episodes", "does not agree with itself"], "no-episodes");
    let mut v = doc("reaching.json");
    v["poses_per_object"] = serde_json::json!(1_000_000_000u64);
    refuse(v, &["1000000000 poses"], "huge-poses");
    let mut v = doc("reaching.json");
    let e = v["episodes"][0]["pos_mm"].as_f64().unwrap();
    v["episodes"][0]["pos_mm"] = serde_json::json!(e + 50.0);
    refuse(v, &["from its episodes"], "edited-error");
    let mut v = doc("imitation.json");
    let s = v["episodes"][0]["success"].as_bool().unwrap();
    v["episodes"][0]["success"] = serde_json::json!(!s);
    refuse(v, &["success on", "from its episodes"], "edited-success");
}
