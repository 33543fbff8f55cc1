//! The eight imitation tasks end to end: every registered task has a scene and a valid demo
//! that starts above the object; the first axiom holds in simulation (the oracle succeeds on
//! ≥ 19 of 20 seeded object poses per task); the null checks fail (a no-op episode fails every
//! task, a start 2 cm off the bottleneck fails the high-precision tasks, a slow push does not
//! drive the nail); episodes are deterministic; bad input gives clear errors.

use std::f64::consts::FRAC_PI_4;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use c2f::config::Config;
use c2f::tasks::demo::Demo;
use c2f::tasks::env::{ObjectPose, TaskEnv};
use c2f::tasks::episode::{self, EpisodeOptions, EpisodeStart, PoseChecks};
use c2f::tasks::poses::PoseRange;
use c2f::tasks::{self, Task};

const SEED: u64 = 0;

fn demo_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("demos")
}

fn demo(task: &dyn Task) -> Demo {
    Demo::load(&demo_dir().join(format!("{}.yaml", task.name())), Some(task.name()), &Config::default().world())
        .unwrap_or_else(|e| panic!("{}: {e}", task.name()))
}

/// `n` test poses of `task` over the whole task space (impossible draws redrawn).
fn test_poses(task: &'static dyn Task, d: &Demo, n: usize, seed: u64) -> Vec<ObjectPose> {
    let cfg = Config::default();
    let mut env = TaskEnv::new(task, &cfg.world()).unwrap();
    episode::sample_object_poses(&mut env, d, &cfg.task_space, n, seed, PoseRange::Centre, PoseChecks::Kinematic)
        .unwrap()
        .poses
}

fn c2f() -> Command {
    Command::new(env!("CARGO_BIN_EXE_c2f"))
}

#[test]
fn registry_has_the_papers_tasks_with_scenes_and_demos_above_the_object() {
    // Every task of the paper's Table II is registered (a user's ninth task is welcome), once.
    let names = tasks::names();
    for t in ["bottle", "plate", "screwdriver", "lid", "hammer", "scoop", "knife", "plug"] {
        assert!(names.iter().any(|n| n == t), "{t} is not registered");
    }
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "a task is registered twice: {names:?}");
    let cfg = Config::default();
    for task in tasks::registry().iter().copied() {
        let mut env = TaskEnv::new(task, &cfg.world()).unwrap_or_else(|e| panic!("{}: {e}", task.name()));
        let r = env.object_radius();
        assert!(r <= task.spec().footprint, "{}: object radius {r:.3} m exceeds its footprint", task.name());
        let d = demo(task);
        episode::check_demo(&mut env, &d).unwrap_or_else(|e| panic!("{e}"));
        assert!(!task.spec().tolerances.is_empty() && !task.spec().success.is_empty(), "{}", task.name());
    }
}

#[test]
fn oracle_succeeds_on_19_of_20_poses_for_every_task() {
    let cfg = Config::default();
    let opts = EpisodeOptions::default();
    let mut failed = Vec::new();
    for task in tasks::registry().iter().copied() {
        let d = demo(task);
        let poses = test_poses(task, &d, 20, SEED);
        let t0 = Instant::now();
        let rep = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
        eprintln!(
            "{}: {}/20 ({:.3} s per episode on {} threads)",
            task.name(),
            rep.successes(),
            t0.elapsed().as_secs_f64() / 20.0,
            rayon::current_num_threads()
        );
        for (p, o) in rep.results.iter().filter(|(_, o)| !o.success) {
            eprintln!("  fail at {p:?}: {:?}", o.reason);
        }
        if rep.successes() < 19 {
            failed.push(task.name());
        }
    }
    assert!(failed.is_empty(), "oracle below 19/20: {failed:?}");
}

#[test]
fn test_poses_span_the_whole_task_space_and_the_inside_reading_keeps_the_fixture_in_it() {
    // 100 poses per task over the whole 40 × 40 cm task space and ±45° of yaw: each extreme
    // within 3 cm (4.5°) of its bound, whatever was redrawn; the inside reading keeps the whole
    // fixture inside the task space.
    let cfg = Config::default();
    let ts = &cfg.task_space;
    for task in tasks::registry().iter().copied() {
        let d = demo(task);
        let mut env = TaskEnv::new(task, &cfg.world()).unwrap();
        let full = episode::sample_object_poses(&mut env, &d, ts, 100, SEED, PoseRange::Centre, PoseChecks::Kinematic)
            .unwrap();
        let span = |ps: &[ObjectPose], f: &dyn Fn(&ObjectPose) -> f64| {
            ps.iter().map(f).fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        let half = ts.size / 2.0;
        let (x, y, yaw) = (
            span(&full.poses, &|p| p.x - ts.center_x),
            span(&full.poses, &|p| p.y - ts.center_y),
            span(&full.poses, &|p| p.yaw),
        );
        let name = task.name();
        eprintln!("{name}: x {x:.3?} y {y:.3?} yaw {yaw:.3?}, redrawn {:?}", full.redrawn);
        for (axis, (lo, hi), b, tol) in [("x", x, half, 0.03), ("y", y, half, 0.03), ("yaw", yaw, FRAC_PI_4, 0.08)] {
            assert!(lo >= -b - 1e-9 && hi <= b + 1e-9, "{name}: {axis} outside its range: [{lo}, {hi}]");
            assert!(lo < -b + tol && hi > b - tol, "{name}: {axis} spans only [{lo:.3}, {hi:.3}] of ±{b:.3}");
        }
        // The inside reading: every point of the fixture (each mesh vertex and box corner, not
        // the hull the draw uses) lies inside the task space at every drawn pose.
        let inside =
            episode::sample_object_poses(&mut env, &d, ts, 100, SEED, PoseRange::Inside, PoseChecks::Kinematic)
                .unwrap();
        let points = c2f::sim::outline::subtree_points(env.world.model(), env.fixture_body());
        for p in &inside.poses {
            let (s, c) = p.yaw.sin_cos();
            for q in &points {
                let (x, y) = (p.x + c * q.x - s * q.y, p.y + s * q.x + c * q.y);
                assert!(
                    (x - ts.center_x).abs() <= half + 1e-9 && (y - ts.center_y).abs() <= half + 1e-9,
                    "{name}: a point of the fixture at ({x:.3}, {y:.3}) sticks out at pose {p:?}"
                );
            }
        }
        assert!(inside.outside > 0, "{name}: some centre draws stick out");
    }
}

#[test]
fn the_benches_poses_are_the_kinematic_draws_on_which_the_oracle_succeeds() {
    // The lid's oracle fails next to the base (README): the Oracle-checked draw must skip exactly
    // those of the kinematic sequence, count them, and keep the rest in order.
    let cfg = Config::default();
    let task = tasks::find("lid").unwrap();
    let d = demo(task);
    let mut env = TaskEnv::new(task, &cfg.world()).unwrap();
    let ts = &cfg.task_space;
    let kin =
        episode::sample_object_poses(&mut env, &d, ts, 60, SEED, PoseRange::Centre, PoseChecks::Kinematic).unwrap();
    let ok: Vec<bool> = kin
        .poses
        .iter()
        .map(|p| {
            episode::run_episode(&mut env, &d, p, &EpisodeStart::Oracle, &EpisodeOptions::default()).unwrap().success
        })
        .collect();
    let n = ok.iter().filter(|&&s| s).count().min(40);
    let last = ok.iter().enumerate().filter(|(_, &s)| s).nth(n - 1).map(|(i, _)| i).unwrap();
    let failed = ok[..=last].iter().filter(|&&s| !s).count();
    assert!(failed > 0, "the lid's oracle succeeded on all of the first {} kinematic poses", last + 1);
    let checked =
        episode::sample_object_poses(&mut env, &d, ts, n, SEED, PoseRange::Centre, PoseChecks::Oracle).unwrap();
    let want: Vec<ObjectPose> = kin.poses[..=last].iter().zip(&ok).filter(|(_, &s)| s).map(|(p, _)| *p).collect();
    assert_eq!(checked.poses, want);
    let counted = checked.redrawn.iter().find(|(r, _)| r == episode::ORACLE_FAILS).map(|(_, k)| *k);
    assert_eq!(counted, Some(failed), "{:?}", checked.redrawn);
    // It stopped earlier in the same raw sequence, so it met no more kinematic redraws.
    assert!(checked.redrawn_total() - failed <= kin.redrawn_total());
}

#[test]
fn noop_episode_fails_every_task() {
    let cfg = Config::default();
    let opts = EpisodeOptions::default();
    for task in tasks::registry().iter().copied() {
        let d = demo(task).noop();
        let poses = test_poses(task, &d, 5, SEED);
        let rep = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
        assert_eq!(rep.successes(), 0, "{}: the no-op episode succeeded", task.name());
        assert!(rep.results.iter().all(|(_, o)| o.reason.is_some()), "{}: failures must say why", task.name());
    }
}

#[test]
fn offset_start_fails_the_high_precision_tasks() {
    let cfg = Config::default();
    let opts = EpisodeOptions::default();
    let high: Vec<_> = tasks::registry().iter().copied().filter(|t| t.spec().high_precision).collect();
    let names: Vec<&str> = high.iter().map(|t| t.name()).collect();
    for t in ["screwdriver", "knife", "plug"] {
        assert!(names.contains(&t), "{t} must be a high-precision task: {names:?}");
    }
    for task in high {
        let d = demo(task);
        let poses = test_poses(task, &d, 3, SEED);
        for off in [[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, -0.02, 0.0]] {
            let rep = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Offset(off), &opts).unwrap();
            assert_eq!(rep.successes(), 0, "{}: a start offset by {off:?} succeeded", task.name());
        }
    }
}

#[test]
fn hammer_needs_a_strike_not_a_slow_push() {
    // The same commanded path at a quarter of the demo's speed (each twist held four times as
    // long at a quarter of its value) must not drive the nail.
    let cfg = Config::default();
    let task = tasks::find("hammer").unwrap();
    let d = demo(task);
    let mut slow = d.clone();
    slow.twists = d
        .twists
        .iter()
        .flat_map(|t| {
            let q = c2f::sim::Twist { v: t.v.map(|x| x / 4.0), w: t.w.map(|x| x / 4.0), gripper: t.gripper };
            [q; 4]
        })
        .collect();
    let poses = test_poses(task, &d, 4, SEED);
    let opts = EpisodeOptions::default();
    let fast = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
    let rep = episode::evaluate(task, &slow, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
    for (_, o) in &rep.results {
        eprintln!("slow push: {:?}", o.metrics);
    }
    assert_eq!(fast.successes(), 4);
    assert_eq!(rep.successes(), 0, "a slow push drove the nail");
}

#[test]
fn episodes_are_deterministic_for_every_task() {
    let cfg = Config::default();
    let opts = EpisodeOptions::default();
    for task in tasks::registry().iter().copied() {
        let name = task.name();
        let d = demo(task);
        let poses = test_poses(task, &d, 2, 5);
        assert_eq!(poses, test_poses(task, &d, 2, 5));
        let a = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
        let b = episode::evaluate(task, &d, &cfg.world(), &poses, EpisodeStart::Oracle, &opts).unwrap();
        // The whole outcome: verdict, reason, every measurement, the steps taken.
        let whole = |o: &episode::Outcome| (o.success, o.reason.clone(), o.metrics.clone(), o.steps);
        let ma: Vec<_> = a.results.iter().map(|(_, o)| whole(o)).collect();
        let mb: Vec<_> = b.results.iter().map(|(_, o)| whole(o)).collect();
        assert_eq!(ma, mb, "{name}");
    }
}

#[test]
fn oracle_cli_prints_one_line_per_task() {
    let out = c2f().args(["oracle", "--tasks", "bottle,plug", "--poses", "3", "--seed", "1"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(stdout.lines().collect::<Vec<_>>(), ["bottle: 3/3", "plug: 3/3"]);
}

#[test]
fn unknown_task_is_a_clear_error() {
    let out = c2f().args(["oracle", "--tasks", "bottle,teapot", "--poses", "1"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("teapot") && err.contains("plug"), "{err}");
    let e = tasks::find("teapot").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("teapot") && e.contains("bottle"), "{e}");
}

#[test]
fn malformed_demo_files_are_rejected_naming_the_field() {
    let good = std::fs::read_to_string(demo_dir().join("plug.yaml")).unwrap();
    let rate_line = good.lines().find(|l| l.starts_with("control_hz:")).unwrap().to_string();
    let first_row = good.lines().find(|l| l.starts_with("  - [")).unwrap().to_string();
    let nan_row = {
        let mut cols: Vec<String> =
            first_row.trim_start_matches("  - [").trim_end_matches(']').split(", ").map(String::from).collect();
        cols[2] = ".nan".into();
        format!("  - [{}]", cols.join(", "))
    };
    let cases = [
        ("missing field", good.replace(&format!("{rate_line}\n"), ""), "control_hz"),
        ("NaN", good.replacen(&first_row, &nan_row, 1), "twists[0]"),
        ("wrong rate", good.replace(&rate_line, "control_hz: 60"), "60 Hz"),
        ("wrong task", good.replace("task: plug", "task: knife"), "task"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text, needle) in cases {
        let e =
            Demo::from_yaml_str(&text, "plug.yaml", Some("plug"), &Config::default().world()).unwrap_err().to_string();
        assert!(e.contains(needle), "{what}: {e}");
        std::fs::write(dir.path().join("plug.yaml"), &text).unwrap();
        let out =
            c2f().args(["oracle", "--tasks", "plug", "--poses", "1", "--demos"]).arg(dir.path()).output().unwrap();
        assert!(!out.status.success(), "{what}: accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle) && err.contains("plug.yaml"), "{what}: {err}");
    }
    let out = c2f().args(["oracle", "--tasks", "plug", "--demos", "/nonexistent/dir"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("plug.yaml"));
}

#[test]
fn render_shows_a_task_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = c2f().args(["render", "--scene", "plug", "--out"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["wrist.png", "scene.png"] {
        let img = image::open(dir.path().join(f)).unwrap().to_rgb8();
        let px: Vec<u8> = img.into_raw();
        let mean = px.iter().map(|&v| v as f64).sum::<f64>() / px.len() as f64;
        let var = px.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / px.len() as f64;
        assert!(var.sqrt() > 5.0, "{f} looks blank");
    }
}

#[test]
fn every_scene_reaches_the_start_poses_its_runs_use() {
    // The benches' preflight (`sim::check::start_poses_reachable`) must pass every default scene.
    let cfg = c2f::config::Config::default();
    for name in c2f::envs::names().unwrap() {
        let setup = c2f::envs::setup(&name, &cfg, 0, &c2f::paths::data("assets/demos")).unwrap();
        let mut scene = setup.new_scene(&cfg.world()).unwrap();
        let yaw = c2f::sim::pose::yaw_of(&setup.bottleneck().rotation);
        c2f::sim::check::start_poses_reachable(scene.world(), yaw, cfg.collect.d_start_yaw_deg.to_radians())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn a_demo_whose_bottleneck_is_out_of_reach_is_named_with_its_fields() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demos/knife.yaml"))
        .unwrap()
        .replace("  position: [0.0, 0.0, 0.255]", "  position: [0.9, 0.0, 0.255]")
        .replace("  position: [0.6, 0.0, 0.255]", "  position: [1.5, 0.0, 0.255]");
    let cfg = Config::default();
    let demo = Demo::from_yaml_str(&text, "far.yaml", Some("knife"), &cfg.world()).unwrap();
    let mut env = TaskEnv::new(tasks::find("knife").unwrap(), &cfg.world()).unwrap();
    let e = episode::check_demo(&mut env, &demo).unwrap_err().to_string();
    assert!(e.contains("knife") && e.contains("bottleneck_in_robot") && e.contains("out of the arm's reach"), "{e}");
}
