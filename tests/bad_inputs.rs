//! Bad input, as a new user would give it: every configuration value NaN, negative, zero and
//! huge; malformed files; duplicate selections; nothing to test; unwritable outputs; a demo far
//! faster than the arm. Each must exit with code 1 (never a panic) and name the offending field or
//! file, and the checks that guard long runs must fail before any work starts.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn c2f(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_c2f")).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails with exit code 1 and a message containing every one of `names`.
fn rejects(o: &Output, names: &[&str], case: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{case}: exit code {:?}\n{e}", o.status.code());
    assert!(!e.contains("panicked"), "{case}: panicked\n{e}");
    for n in names {
        assert!(e.contains(n), "{case}: the message does not name {n:?}:\n{e}");
    }
}

/// Every leaf of the default configuration, as (dotted path, YAML path to set it).
fn leaves(
    v: &serde_yaml::Value,
    prefix: String,
    out: &mut Vec<(String, Vec<serde_yaml::Value>)>,
    path: Vec<serde_yaml::Value>,
) {
    match v {
        serde_yaml::Value::Mapping(m) => {
            for (k, c) in m {
                let name = k.as_str().unwrap();
                let p = if prefix.is_empty() { name.to_string() } else { format!("{prefix}.{name}") };
                let mut path = path.clone();
                path.push(k.clone());
                leaves(c, p, out, path);
            }
        }
        serde_yaml::Value::Sequence(s) => {
            for (i, c) in s.iter().enumerate() {
                let mut path = path.clone();
                path.push(serde_yaml::Value::Number(i.into()));
                leaves(c, format!("{prefix}[{i}]"), out, path);
            }
        }
        serde_yaml::Value::Number(_) => out.push((prefix, path)),
        _ => {}
    }
}

fn set(doc: &mut serde_yaml::Value, path: &[serde_yaml::Value], value: serde_yaml::Value) {
    let mut cur = doc;
    for k in path {
        cur = match k {
            serde_yaml::Value::Number(n) => &mut cur.as_sequence_mut().unwrap()[n.as_u64().unwrap() as usize],
            _ => cur.get_mut(k).unwrap(),
        };
    }
    *cur = value;
}

#[test]
fn every_numeric_config_value_is_checked() {
    let defaults = c2f(&["config"]);
    assert!(defaults.status.success());
    let doc: serde_yaml::Value = serde_yaml::from_slice(&defaults.stdout).unwrap();
    let mut keys = Vec::new();
    leaves(&doc, String::new(), &mut keys, vec![]);
    assert!(keys.len() > 50, "only {} numeric keys found", keys.len());
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.yaml");
    let mut accepted = Vec::new();
    for (key, path) in &keys {
        for (label, value, must_fail) in [
            ("NaN", serde_yaml::Value::from(f64::NAN), true),
            ("huge", serde_yaml::Value::from(1e12), true),
            ("negative", serde_yaml::Value::from(-1), false),
            ("zero", serde_yaml::Value::from(0), false),
        ] {
            let mut d = doc.clone();
            set(&mut d, path, value);
            std::fs::write(&file, serde_yaml::to_string(&d).unwrap()).unwrap();
            let o = c2f(&["--config", file.to_str().unwrap(), "config"]);
            let case = format!("{key} = {label}");
            if o.status.success() {
                assert!(!must_fail, "{case} was accepted");
                accepted.push(case);
            } else {
                // The key itself, or its section and the element (serde names e.g. `channels[0]`).
                let leaf = key.rsplit('.').next().unwrap();
                rejects(&o, &[leaf, "bad.yaml"], &case);
            }
        }
    }
    eprintln!("accepted as valid: {accepted:?}");
    // Zero or negative is never a valid rate, step, size or count of these.
    for k in ["sim.control_hz", "sim.timestep", "train.batch_size", "task_space.size", "train.adam.lr"] {
        assert!(!accepted.iter().any(|a| a.starts_with(&format!("{k} ="))), "{k} accepted 0 or -1");
    }
}

#[test]
fn shapes_that_must_agree_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.yaml");
    std::fs::write(&f, "camera:\n  wrist_size: 32\n").unwrap();
    rejects(&c2f(&["--config", f.to_str().unwrap(), "config"]), &["camera.wrist_size", "64"], "wrist size");
    std::fs::write(&f, "train:\n  net:\n    channels: [0, 0, 0, 0]\n").unwrap();
    rejects(&c2f(&["--config", f.to_str().unwrap(), "config"]), &["train.net.channels[0]"], "zero channels");
    std::fs::write(&f, "sim: [1, 2\n").unwrap();
    rejects(&c2f(&["--config", f.to_str().unwrap(), "config"]), &["c.yaml"], "malformed YAML");
    rejects(&c2f(&["--config", "/nonexistent/c.yaml", "config"]), &["/nonexistent/c.yaml"], "missing file");
}

/// Runs a bench that must fail before doing any work; returns how long it took.
fn fails_fast(args: &[&str], names: &[&str], case: &str) -> Duration {
    let t = Instant::now();
    let o = c2f(args);
    let el = t.elapsed();
    rejects(&o, names, case);
    el
}

#[test]
fn bench_inputs_fail_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cache = d.join("cache");
    let cache = cache.to_str().unwrap();
    // A broken demo of the last selected task.
    let demos = d.join("demos");
    std::fs::create_dir_all(&demos).unwrap();
    for t in ["bottle", "plate"] {
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/demos/{t}.yaml")),
            demos.join(format!("{t}.yaml")),
        )
        .unwrap();
    }
    let plate = std::fs::read_to_string(demos.join("plate.yaml")).unwrap();
    std::fs::write(demos.join("plate.yaml"), plate.replacen("control_hz:", "control_hz: x\nold_hz:", 1)).unwrap();
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let mut times = vec![fails_fast(
        &[
            "bench",
            "imitation",
            "--tasks",
            "bottle,plate",
            "--demos",
            demos.to_str().unwrap(),
            "--out",
            out,
            "--cache",
            cache,
        ],
        &["plate.yaml"],
        "bad demo of the last task",
    )];
    // A demo far faster than the arm, naming the row.
    let bottle = std::fs::read_to_string(demos.join("bottle.yaml")).unwrap();
    let mut lines: Vec<String> = bottle.lines().map(String::from).collect();
    let row = lines.iter().position(|l| l.starts_with("  - [")).unwrap();
    lines[row] = "  - [100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04]".into();
    std::fs::write(demos.join("bottle.yaml"), lines.join("\n")).unwrap();
    times.push(fails_fast(
        &[
            "bench",
            "imitation",
            "--tasks",
            "bottle",
            "--demos",
            demos.to_str().unwrap(),
            "--out",
            out,
            "--cache",
            cache,
        ],
        &["bottle.yaml", "twists[0]", "m/s"],
        "100 m/s demo",
    ));
    // Outputs that cannot be written.
    let file = d.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    for bad in ["/proc/c2f-out", file.to_str().unwrap()] {
        times.push(fails_fast(&["bench", "imitation", "--out", bad, "--cache", cache], &["--out", bad], "bad --out"));
        times.push(fails_fast(&["bench", "reaching", "--out", bad, "--cache", cache], &["--out", bad], "bad --out"));
        times.push(fails_fast(&["bench", "imitation", "--out", out, "--cache", bad], &["--cache", bad], "bad --cache"));
    }
    // A bad configuration value.
    let cfg = d.join("c.yaml");
    std::fs::write(&cfg, "train:\n  adam:\n    beta1: .nan\n").unwrap();
    times.push(fails_fast(
        &["--config", cfg.to_str().unwrap(), "bench", "imitation", "--out", out, "--cache", cache],
        &["train.adam.beta1"],
        "NaN beta1",
    ));
    // Selections.
    times.push(fails_fast(
        &["bench", "imitation", "--tasks", "bottle,bottle", "--out", out, "--cache", cache],
        &["bottle", "twice"],
        "dup task",
    ));
    times.push(fails_fast(
        &["bench", "reaching", "--objects", "mug,mug", "--out", out, "--cache", cache],
        &["mug", "twice"],
        "dup object",
    ));
    times.push(fails_fast(
        &["bench", "imitation", "--seeds", "0", "--out", out, "--cache", cache],
        &["--seeds"],
        "no seeds",
    ));
    times.push(fails_fast(
        &["bench", "imitation", "--seeds", "1,1", "--out", out, "--cache", cache],
        &["--seeds", "twice"],
        "dup seeds",
    ));
    times.push(fails_fast(
        &["bench", "imitation", "--shard", "4/3", "--out", out, "--cache", cache],
        &["--shard"],
        "bad shard",
    ));
    times.push(fails_fast(
        &["bench", "imitation", "--poses", "0", "--out", out, "--cache", cache],
        &["--poses"],
        "no poses",
    ));
    // --record is written at the end: it is probed at the start.
    let blocker = d.join("a-file");
    std::fs::write(&blocker, b"x").unwrap();
    let rec = blocker.join("videos");
    times.push(fails_fast(
        &[
            "bench",
            "imitation",
            "--tasks",
            "knife",
            "--quick",
            "--record",
            rec.to_str().unwrap(),
            "--out",
            out,
            "--cache",
            cache,
        ],
        &["--record", "a-file"],
        "unwritable --record",
    ));
    // Counts with no sane size: each flag has an upper bound, checked before any work.
    for (args, flag) in [
        (vec!["bench", "reaching", "--objects", "mug", "--poses", "1000000000"], "--poses"),
        (vec!["bench", "reaching", "--objects", "mug", "--quick", "--trajectories", "100000000"], "--trajectories"),
        (vec!["bench", "reaching", "--objects", "mug", "--quick", "--seeds", "1000000"], "--seeds"),
        (vec!["bench", "ablation", "--objects", "mug", "--poses", "99999999"], "--poses"),
        (vec!["oracle", "--poses", "18446744073709551615"], "--poses"),
        // In range (≤ 100000), but no machine holds the dataset: refused by the workload check.
        (vec!["bench", "reaching", "--objects", "mug", "--trajectories", "100000"], "--trajectories"),
    ] {
        let mut a = args.clone();
        a.extend(["--out", out, "--cache", cache]);
        if a[0] == "oracle" {
            a.truncate(3);
        }
        times.push(fails_fast(&a, &[flag], &format!("{} {flag} too large", args[1])));
    }
    for (i, t) in times.iter().enumerate() {
        assert!(*t < Duration::from_secs(1), "case {i} took {t:?}: checked after work started?");
    }
    assert!(!Path::new(cache).join("datasets").exists(), "work started before an input was checked");
}

#[test]
fn an_ablations_levels_are_checked_before_its_first_level_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("out"), dir.path().join("cache"));
    let (out, cache) = (out.to_str().unwrap(), cache.to_str().unwrap());
    for (sizes, extra, names) in [
        ("0", None, &["--d-sizes", "0 trajectories", "1 to 100000"][..]),
        ("100001", None, &["--d-sizes", "100001"][..]),
        ("10", Some("width"), &["--d-sizes", "d-size", "--factors"][..]),
        // In range, but the last level's dataset fits no machine: refused before the 10-trajectory level runs.
        ("10,100000", None, &["100000 trajectories", "--d-sizes"][..]),
    ] {
        let mut a = vec!["bench", "ablation", "--objects", "mug", "--d-sizes", sizes, "--out", out, "--cache", cache];
        if let Some(f) = extra {
            a.extend(["--factors", f]);
        }
        let t = fails_fast(&a, names, &format!("--d-sizes {sizes}"));
        assert!(t < Duration::from_secs(1), "--d-sizes {sizes} took {t:?}: checked after work started?");
    }
    assert!(!Path::new(cache).join("datasets").exists(), "work started before the levels were checked");
}

#[test]
fn nothing_to_test_is_an_error() {
    rejects(&c2f(&["oracle", "--poses", "0"]), &["--poses"], "oracle with no poses");
    rejects(&c2f(&["check-robot", "--poses", "0"]), &["--poses"], "check-robot with no poses");
    rejects(&c2f(&["oracle", "--tasks", "bottle,bottle", "--poses", "1"]), &["bottle", "twice"], "oracle dup");
}

#[test]
fn io_errors_print_their_cause_once() {
    let o = c2f(&["oracle", "--tasks", "plug", "--demos", "/nonexistent/dir", "--poses", "1"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
}

#[test]
fn a_diverged_network_stops_the_run_and_writes_no_table() {
    // In range, but it makes f diverge (validation RMS ~1e10 m): the run must stop, name the
    // learning rate, and write no table.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("lr.yaml");
    std::fs::write(&cfg, "train:\n  adam:\n    lr: 1.0\n").unwrap();
    let out = dir.path().join("out");
    let o = c2f(&[
        "--config",
        cfg.to_str().unwrap(),
        "bench",
        "reaching",
        "--objects",
        "mug",
        "--quick",
        "--methods",
        "oracle",
        "--out",
        out.to_str().unwrap(),
        "--cache",
        dir.path().join("cache").to_str().unwrap(),
    ]);
    rejects(&o, &["diverged", "train.adam.lr", "mug"], "lr 1.0");
    assert!(!out.join("reaching.md").exists(), "a table was written from a diverged network");
}

#[test]
fn speeds_that_would_hang_a_run_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("m.yaml");
    for key in ["linear_speed", "angular_speed", "joint_speed_scale"] {
        std::fs::write(&f, format!("motion:\n  {key}: 1.0e-9\n")).unwrap();
        rejects(&c2f(&["--config", f.to_str().unwrap(), "config"]), &[key, "60 s"], key);
    }
}

#[test]
fn help_lists_only_the_options_a_subcommand_accepts() {
    let help = |args: &[&str]| String::from_utf8_lossy(&c2f(args).stdout).into_owned();
    assert!(help(&["bench", "reaching", "--help"]).contains("--shard"));
    for bench in ["reaching", "imitation"] {
        let h = help(&["merge", bench, "--help"]);
        assert!(h.contains("--poses") && !h.contains("--shard"), "merge {bench} --help:\n{h}");
    }
    let h = help(&["merge", "--help"]);
    assert!(h.contains("reaching") && !h.contains("ablation"), "merge --help:\n{h}");
    rejects(&c2f(&["merge", "ablation"]), &["ablation"], "merge ablation");
}

#[test]
fn messages_name_the_real_fault_once() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.yaml");
    std::fs::write(&f, "sim:\n  timestep: 0.0011\n").unwrap();
    let o = c2f(&["--config", f.to_str().unwrap(), "config"]);
    rejects(&o, &["sim.timestep", "whole number"], "odd timestep");
    assert_eq!(stderr(&o).matches("configuration error").count(), 1, "{}", stderr(&o));
    std::fs::write(&f, "sim: {control_hz: 30.0 motion: 1}\n").unwrap();
    rejects(&c2f(&["--config", f.to_str().unwrap(), "config"]), &["sim.control_hz", "comma"], "flow map");
    // A start height no object fits under is the task space's fault, not the object's.
    std::fs::write(&f, "task_space:\n  start_height: 0.05\n").unwrap();
    let o = c2f(&[
        "--config",
        f.to_str().unwrap(),
        "bench",
        "reaching",
        "--objects",
        "mug",
        "--quick",
        "--out",
        dir.path().join("out").to_str().unwrap(),
        "--cache",
        dir.path().join("cache").to_str().unwrap(),
    ]);
    rejects(&o, &["task_space.start_height", "raise"], "start height");
    assert!(!stderr(&o).contains("scale it down"), "{}", stderr(&o));
}

#[test]
fn a_run_stopped_and_continued_is_not_called_stalled() {
    // A run held by SIGSTOP (a job shell's ^Z, a paused queue) for three times the stall limit,
    // then continued: the watchdog must not count the time it was stopped as a stall.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["bench", "reaching", "--objects", "mug", "--quick", "--methods", "oracle", "--out"])
        .arg(&out)
        .arg("--cache")
        .arg(dir.path().join("cache"))
        .env("C2F_STALL_S", "6")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be stopped");
    let pid = child.id() as libc::pid_t;
    // SAFETY: signalling our own child, which has not been waited for, so its pid is still its own.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0);
    std::thread::sleep(Duration::from_secs(18));
    // SAFETY: as above.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGCONT) }, 0);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "a continued run stopped: {}", stderr(&o));
    assert!(out.join("reaching.md").exists(), "no table after the run was continued");
}

#[test]
fn a_stage_that_makes_no_progress_stops_the_run_and_writes_no_table() {
    // A stall limit far below one trajectory's collection (≥ 0.1 s) stands in for a stage that
    // hangs: the watchdog must stop the run, name the stage and the limit, and write no table.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["bench", "reaching", "--objects", "mug", "--quick", "--methods", "oracle", "--out"])
        .arg(&out)
        .arg("--cache")
        .arg(dir.path().join("cache"))
        .env("C2F_STALL_S", "0.02")
        .output()
        .unwrap();
    // Which stage it names depends on how far the run got in 0.02 s (the machine's load): any.
    rejects(&o, &["no progress", "in stage \"", "C2F_STALL_S", "motion.linear_speed"], "stall");
    assert!(!out.join("reaching.md").exists(), "a table was written by a stalled run");
    let bad = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["bench", "reaching", "--objects", "mug", "--quick", "--out"])
        .arg(&out)
        .env("C2F_STALL_S", "soon")
        .output()
        .unwrap();
    rejects(&bad, &["C2F_STALL_S", "seconds"], "C2F_STALL_S=soon");
}
