//! `bench imitation` end to end on two tasks with a quick configuration: every method and the
//! Oracle row are present and the files parse; a run killed part-way resumes from its cache and
//! gives the same table as an uninterrupted run with the same seed.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bench(out: &Path, cache: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_c2f"));
    c.args(["bench", "imitation", "--tasks", "lid,bottle", "--quick", "--seed", "4"])
        .arg("--out")
        .arg(out)
        .arg("--cache")
        .arg(cache)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn table(out: &Path) -> Vec<(String, Vec<(String, f64)>)> {
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("imitation.json")).unwrap()).unwrap();
    j["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let cells =
                m["success_pct"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())).collect();
            (m["name"].as_str().unwrap().to_string(), cells)
        })
        .collect()
}

fn count_episodes(cache: &Path) -> usize {
    fn walk(p: &Path) -> usize {
        std::fs::read_dir(p)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .map(|e| {
                        let p = e.path();
                        if p.is_dir() {
                            walk(&p)
                        } else {
                            usize::from(p.extension().is_some_and(|x| x == "json"))
                        }
                    })
                    .sum()
            })
            .unwrap_or(0)
    }
    walk(&cache.join("episodes"))
}

#[test]
fn quick_imitation_bench_has_every_row_and_resumes_after_a_kill() {
    let dir = tempfile::tempdir().unwrap();
    // Uninterrupted reference run.
    let (out_a, cache_a) = (dir.path().join("a"), dir.path().join("cache-a"));
    let st = bench(&out_a, &cache_a).status().unwrap();
    assert!(st.success());
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out_a.join("imitation.json")).unwrap()).unwrap();
    for key in ["provenance", "tasks", "poses_per_task", "methods", "paper", "findings", "episodes"] {
        assert!(j.get(key).is_some(), "imitation.json lacks {key}");
    }
    let names: Vec<&str> = j["methods"].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    for n in ["Visual Servoing", "Visual Servoing + Correction", "Filtering", "Filtering + Correction", "Oracle"] {
        assert!(names.contains(&n), "missing row {n}");
    }
    assert_eq!(j["episodes"].as_array().unwrap().len(), 2 * 3 * 5);
    for f in ["imitation.md", "imitation.csv", "imitation.tex", "imitation.png"] {
        assert!(out_a.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out_a.join("imitation.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 1 + 30);
    // The Oracle row is the ceiling: every oracle episode succeeds on these two tasks.
    let oracle = table(&out_a).into_iter().find(|(n, _)| n == "Oracle").unwrap();
    assert!(oracle.1.iter().all(|(_, v)| *v == 100.0), "{oracle:?}");

    // Interrupted run: kill it once some episodes are finished, then rerun.
    let (out_b, cache_b) = (dir.path().join("b"), dir.path().join("cache-b"));
    let mut child = bench(&out_b, &cache_b).spawn().unwrap();
    let t = Instant::now();
    while count_episodes(&cache_b) < 3 && t.elapsed() < Duration::from_secs(600) {
        if let Some(s) = child.try_wait().unwrap() {
            panic!("bench ended ({s}) before it could be interrupted");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let done = count_episodes(&cache_b);
    assert!((3..30).contains(&done), "{done} episodes finished before the kill");
    let out = bench(&out_b, &cache_b).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let jb: serde_json::Value = serde_json::from_slice(&std::fs::read(out_b.join("imitation.json")).unwrap()).unwrap();
    assert!(jb["resumed"].as_u64().unwrap() >= done as u64, "finished episodes were rerun");
    assert_eq!(table(&out_a), table(&out_b), "resumed run differs from the uninterrupted one");
}
