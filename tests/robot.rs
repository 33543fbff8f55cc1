//! The foundation's acceptance checks: reachability, IK + servo accuracy through the physics,
//! straight-line tracking, the first axiom (twist replay is invariant to the start pose), the
//! wrist camera, and clear errors for bad scenes.

use c2f::config::Config;
use c2f::sim::camera::{depth_byte, DEPTH_RANGE_M};
use c2f::sim::check;
use c2f::sim::pose::{vertical, Pose};
use c2f::sim::{Camera, Channels, Twist, World};
use std::process::Command;

fn world() -> World {
    World::load("arm", &Config::default().world()).expect("arm scene loads")
}

#[test]
fn whole_task_space_is_reachable() {
    let mut w = world();
    let rep = check::reachability(&mut w, 500, 1);
    assert!(rep.failures.is_empty(), "unreachable: {:?}", &rep.failures[..rep.failures.len().min(5)]);
}

#[test]
fn ik_and_servos_reach_100_random_poses() {
    let mut w = world();
    let rep = check::accuracy(&mut w, 100, 7);
    eprintln!("max {:.4} mm / {:.5}°", rep.max_pos_err * 1e3, rep.max_rot_err.to_degrees());
    assert!(rep.max_pos_err <= 1e-3, "max position error {:.3} mm", rep.max_pos_err * 1e3);
    assert!(rep.max_rot_err.to_degrees() <= 0.2, "max orientation error {:.3}°", rep.max_rot_err.to_degrees());
}

#[test]
fn straight_line_is_straight_and_steady() {
    let mut w = world();
    for (a, b) in [
        (vertical(0.45, -0.15, 0.40, -0.5), vertical(0.75, 0.12, 0.10, 0.6)),
        (vertical(0.60, 0.00, 0.50, 0.0), vertical(0.62, 0.03, 0.05, -0.3)),
        (vertical(0.78, 0.18, 0.30, 1.2), vertical(0.42, -0.18, 0.30, -1.2)),
    ] {
        let rep = check::line_tracking(&mut w, &a, &b);
        eprintln!("{rep:?}");
        assert!(rep.max_deviation <= 1e-3, "deviation {:.3} mm", rep.max_deviation * 1e3);
        assert!(rep.max_speed_err <= 0.05, "speed error {:.1} %", rep.max_speed_err * 100.0);
    }
}

/// A 3 s demonstration-like motion: down, sideways, twisting, back up.
fn scripted_path(start: &Pose, t: f64) -> Pose {
    let s = (t / 3.0).min(1.0);
    let local = vertical(0.06 * (std::f64::consts::PI * s).sin(), 0.04 * s, 0.0, 0.6 * s);
    // `local` is a vertical pose (z down) expressed at the origin; express it relative to start.
    let down = vertical(0.0, 0.0, 0.0, 0.0);
    let rel = down.inverse() * local;
    let mut p = start * rel;
    p.translation.vector.z -= 0.08 * (std::f64::consts::PI * s).sin();
    p
}

fn run_stream(w: &mut World, start: &Pose, stream: &[Twist]) -> Vec<Pose> {
    w.reset();
    w.teleport(start).expect("start reachable");
    let mut out = vec![start.inverse() * w.tcp_pose()];
    for tw in stream {
        w.step_twist(tw);
        out.push(start.inverse() * w.tcp_pose());
    }
    out
}

#[test]
fn first_axiom_twist_replay_is_invariant_to_start_pose() {
    let mut w = world();
    let dt = w.dt();
    let a = vertical(0.55, -0.05, 0.25, 0.2);
    // Record: execute the scripted path from A and log the measured tcp-frame twists.
    w.reset();
    w.teleport(&a).unwrap();
    let mut poses = vec![w.tcp_pose()];
    for k in 1..=90 {
        w.step_toward(&scripted_path(&a, k as f64 * dt));
        poses.push(w.tcp_pose());
    }
    let stream: Vec<Twist> = poses.windows(2).map(|p| Twist::between(&p[0], &p[1], dt, 0.04)).collect();
    assert_eq!(stream.len(), 90); // 3 s at 30 Hz
                                  // Replay from A and from A' shifted by (12, −9) cm and rotated 40° about the vertical.
    let b = vertical(0.67, 0.04, 0.25, 0.2 + 40f64.to_radians());
    let ra = run_stream(&mut w, &a, &stream);
    let rb = run_stream(&mut w, &b, &stream);
    let mut drift: f64 = 0.0;
    let mut rot: f64 = 0.0;
    for (pa, pb) in ra.iter().zip(&rb) {
        drift = drift.max((pa.translation.vector - pb.translation.vector).norm());
        rot = rot.max(pa.rotation.angle_to(&pb.rotation));
    }
    let travelled = (ra[45].translation.vector - ra[0].translation.vector).norm();
    eprintln!(
        "drift {:.4} mm, {:.4}°, path reaches {:.1} cm from start",
        drift * 1e3,
        rot.to_degrees(),
        travelled * 100.0
    );
    assert!(travelled > 0.05, "the stream must actually move the arm");
    assert!(drift <= 1e-3, "replays differ by {:.3} mm in the start frame", drift * 1e3);
}

#[test]
fn wrist_image_is_not_blank_and_changes_when_the_arm_moves() {
    let mut w = world();
    let mut cam = Camera::wrist(w.model(), &w.arm, 64).expect("EGL renderer");
    w.teleport(&vertical(0.6, 0.0, 0.3, 0.0)).unwrap();
    let a = cam.render(&mut w.data).unwrap();
    assert_eq!(a.rgb.len(), 64 * 64 * 3);
    assert!(a.std_dev() > 5.0, "wrist image looks blank (std {:.2})", a.std_dev());
    w.move_line(&vertical(0.65, 0.05, 0.25, 0.3));
    let b = cam.render(&mut w.data).unwrap();
    let d = a.mean_abs_diff(&b);
    assert!(d > 2.0, "image did not change after moving (mean abs diff {d:.2})");
    // Same state, same image: rendering is deterministic.
    let c = cam.render(&mut w.data).unwrap();
    assert_eq!(b, c);
}

/// Mean depth (m) of an RGB-D image's depth bytes.
fn mean_depth(rgbd: &[u8]) -> f64 {
    let d: Vec<f64> = rgbd.chunks_exact(4).map(|p| p[3] as f64 / 255.0 * DEPTH_RANGE_M as f64).collect();
    d.iter().sum::<f64>() / d.len() as f64
}

#[test]
fn rgbd_wrist_image_is_the_rgb_image_plus_a_depth_that_follows_the_camera() {
    let mut w = world();
    let mut rgb = Camera::wrist(w.model(), &w.arm, 64).expect("EGL renderer");
    let mut rgbd = Camera::wrist_for(w.model(), &w.arm, 64, Channels::Rgbd).expect("EGL renderer");
    assert_eq!(rgbd.channels(), Channels::Rgbd);
    let mut depth_at = |w: &mut World, z: f64| {
        w.teleport(&vertical(0.6, 0.0, z, 0.0)).unwrap();
        let colour = rgb.render(&mut w.data).unwrap();
        let mut px = vec![0u8; 64 * 64 * 4];
        rgbd.render_into(&mut w.data, &mut px).unwrap();
        let colours: Vec<u8> = px.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        assert_eq!(colours, colour.rgb, "RGB-D's colours differ from the RGB render at z = {z}");
        assert!(px.chunks_exact(4).all(|p| p[3] > 0 && p[3] < 255), "depth saturates at z = {z}");
        mean_depth(&px)
    };
    let (low, high) = (depth_at(&mut w, 0.25), depth_at(&mut w, 0.35));
    // 10 cm higher is about 10 cm further from the table (the camera looks down; one depth step
    // is 3.1 mm).
    assert!((high - low - 0.10).abs() < 0.015, "depth {low:.3} m at 0.25, {high:.3} m at 0.35");
    // A wrong-sized buffer is an error naming both sizes.
    let e = rgbd.render_into(&mut w.data, &mut [0u8; 64 * 64 * 3]).unwrap_err().to_string();
    assert!(e.contains("12288") && e.contains("16384"), "{e}");
    assert_eq!((depth_byte(0.0), depth_byte(DEPTH_RANGE_M), depth_byte(2.0)), (0, 255, 255));
}

#[test]
fn unknown_scene_lists_the_available_names() {
    let e = World::load("no-such-scene", &Config::default().world()).err().expect("must fail");
    let s = e.to_string();
    assert!(s.contains("no-such-scene") && s.contains("arm"), "{s}");
    let out = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["render", "--out", "/tmp/c2f-x", "--scene", "nope"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown scene 'nope'") && err.contains("arm"), "{err}");
}

#[test]
fn malformed_mjcf_reports_mujocos_message_and_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.xml");
    std::fs::write(&bad, "<mujoco><worldbody><body name='a'><geom type='sphere'/></body></worldbody>").unwrap();
    let e = c2f::sim::scene::load_file(&bad).expect_err("must fail");
    let s = e.to_string();
    assert!(s.contains("broken.xml") && s.to_lowercase().contains("xml"), "{s}");
    let out = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .env("C2F_SCENES", dir.path())
        .args(["render", "--out", dir.path().join("o").to_str().unwrap(), "--scene", "broken"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.xml") && err.contains("MuJoCo could not load"), "{err}");
}

#[test]
fn bad_config_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.yaml");
    std::fs::write(&f, "motion:\n  linear_sped: 0.2\n").unwrap();
    let out =
        Command::new(env!("CARGO_BIN_EXE_c2f")).args(["--config", f.to_str().unwrap(), "config"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("linear_sped") && err.contains("line 2"), "{err}");
}

/// Culling (src/sim/render.rs) drops geoms wholly outside the view before MuJoCo draws: every
/// scene, from wrist poses over the approach region and at the bottleneck height, and the
/// third-person view, must come out the same byte for byte (colour and depth) as drawing
/// every geom, while culling really drops geoms.
#[test]
fn culled_renders_equal_full_renders_in_every_scene() {
    let cfg = Config::default().world();
    let (mut culled, mut drawn, mut views) = (0u64, 0u64, 0usize);
    for name in c2f::sim::scene::list().unwrap() {
        let mut w = World::load(&name, &cfg).unwrap();
        let mut cull = Camera::wrist_for(w.model(), &w.arm, 64, Channels::Rgbd).unwrap();
        let mut full = Camera::wrist_for(w.model(), &w.arm, 64, Channels::Rgbd).unwrap();
        full.set_culling(false);
        assert!(cull.culls() && !full.culls(), "{name}: culling should be on for a scene without shadows");
        let mut third = Camera::scene(w.model(), &w.arm, 160, 120).unwrap();
        let mut third_full = Camera::scene(w.model(), &w.arm, 160, 120).unwrap();
        third_full.set_culling(false);
        let (mut a, mut b) = (vec![0u8; cull.image_len()], vec![0u8; full.image_len()]);
        for i in 0..12 {
            // A low-discrepancy walk over x 0.4–0.8, y ±0.2, height 0.06–0.5 m, yaw ±0.8.
            let u = |k: f64| (i as f64 * k).fract();
            let pose =
                vertical(0.4 + 0.4 * u(0.618), -0.2 + 0.4 * u(0.755), 0.06 + 0.44 * u(0.569), -0.8 + 1.6 * u(0.848));
            if w.teleport(&pose).is_err() {
                continue;
            }
            cull.render_into(&mut w.data, &mut a).unwrap();
            full.render_into(&mut w.data, &mut b).unwrap();
            let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
            assert_eq!(differ, 0, "{name}, wrist pose {i}: {differ} bytes differ between culled and full renders");
            assert_eq!(
                third.render(&mut w.data).unwrap(),
                third_full.render(&mut w.data).unwrap(),
                "{name}, third view {i}"
            );
            views += 1;
        }
        let (c, d) = cull.cull_counts();
        culled += c;
        drawn += d;
    }
    assert!(views >= 100, "only {views} poses could be reached");
    // The arm's links are mostly behind the wrist camera: culling must drop many of them.
    assert!(culled > drawn, "culling dropped {culled} geoms and drew {drawn}");
}
