//! The seven target-reaching objects: every scene loads with a usable mocap `object`, its
//! footprint is 5–25 cm, the artificial bottleneck is seeded, above the top by ≥ 2 cm and over
//! the footprint, poses round-trip, the wrist camera sees the yaw (not rotationally symmetric),
//! and a user's object file is wrapped into a scene (bad ones fail clearly).
//!
//! `cargo test --release --test reach -- --ignored contact_sheet` renders every object's wrist
//! views into `results/reach_objects.png`.

use std::path::Path;

use c2f::config::Config;
use c2f::sim::pose::{vertical, yaw_of, Pose};
use c2f::sim::{Camera, Image, World};
use c2f::tasks::reach::{self, ReachObject, CLEARANCE, HEIGHT_SPREAD, OBJECTS, YAW_RANGE};
use c2f::Error;

/// Mean absolute per-byte difference (0–255) that a 45° turn of the object must exceed in the
/// 64×64 wrist image from 30 cm above it (tcp at z = 0.30 over the object). Measured with
/// MuJoCo 3.17 on llvmpipe: 4.1 (mug), 5.7 (stapler), 6.0 (teapot), 11.3 (truck), 13.8 (cereal),
/// 14.5 (shoe), 18.8 (kettle); rendering the same state twice differs by 0.
const ROTATION_DIFF_MIN: f64 = 3.0;

/// Farthest the wrist camera's near clip plane may be, m. At the lowest bottleneck (tcp 2 cm
/// above the object's top) the camera, 5.9 cm behind the tcp, is ~8 cm above the top: a nearer
/// plane must leave that in view.
const ZNEAR_MAX: f64 = 0.04;

fn world(name: &str) -> World {
    reach::load(name, &Config::default().world()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_object_loads_with_a_sized_footprint() {
    assert_eq!(OBJECTS.len(), 7);
    for name in OBJECTS {
        let w = world(name);
        let ext = reach::extent(&w).unwrap();
        let f = ext.footprint;
        eprintln!(
            "{name:8} {:5.1} x {:4.1} cm, top {:4.1} cm, x [{:+.3}, {:+.3}] y [{:+.3}, {:+.3}]",
            f.width() * 100.0,
            f.depth() * 100.0,
            ext.top * 100.0,
            f.min_x,
            f.max_x,
            f.min_y,
            f.max_y
        );
        assert!(f.size() >= 0.05 && f.size() <= 0.25, "{name}: {:.1} cm across", f.size() * 100.0);
        assert!(f.width().min(f.depth()) >= 0.03, "{name}: thinner than 3 cm");
        assert!(f.contains(0.0, 0.0), "{name}: the object frame is not over the object");
        assert!(ext.top > 0.02 && ext.top < 0.25, "{name}: top at {:.1} cm", ext.top * 100.0);
        // The object stands on the table at the training pose.
        let p = reach::object_pose(&w).unwrap();
        assert!((p.translation.vector - nalgebra::Vector3::new(0.6, 0.0, 0.0)).norm() < 1e-12, "{name}");
        assert!(p.rotation.angle() < 1e-12, "{name}");
    }
}

#[test]
fn unknown_object_lists_the_registered_ones() {
    let e = ReachObject::named("anvil").expect_err("must fail");
    assert!(matches!(e, Error::UnknownScene { .. }));
    let s = e.to_string();
    assert!(s.contains("anvil") && OBJECTS.iter().all(|o| s.contains(o)), "{s}");
    // A scene that exists but is not a reaching object is refused too.
    assert!(ReachObject::named("arm").is_err());
}

#[test]
fn bottleneck_is_above_the_top_over_the_footprint_and_seeded() {
    for name in OBJECTS {
        let w = world(name);
        let ext = reach::extent(&w).unwrap();
        for seed in 0..50 {
            let b = reach::artificial_bottleneck(&w, seed).unwrap();
            let t = b.translation.vector;
            assert!(ext.footprint.contains(t.x, t.y), "{name} seed {seed}: ({:.3}, {:.3}) off the footprint", t.x, t.y);
            assert!(
                t.z >= ext.top + CLEARANCE - 1e-12,
                "{name} seed {seed}: only {:.1} mm above the top",
                (t.z - ext.top) * 1e3
            );
            assert!(t.z <= ext.top + CLEARANCE + HEIGHT_SPREAD + 1e-12, "{name} seed {seed}");
            // Vertical (tcp z straight down) with a yaw inside ±45°.
            let z = b.rotation * nalgebra::Vector3::z();
            assert!((z + nalgebra::Vector3::z()).norm() < 1e-12, "{name}: not vertical");
            assert!(yaw_of(&b.rotation).abs() <= YAW_RANGE + 1e-12, "{name}");
            assert_eq!(b, reach::artificial_bottleneck(&w, seed).unwrap(), "{name}: same seed, other bottleneck");
        }
        assert_ne!(reach::artificial_bottleneck(&w, 1).unwrap(), reach::artificial_bottleneck(&w, 2).unwrap());
    }
}

#[test]
fn object_pose_round_trips_and_carries_the_bottleneck() {
    let mut w = world("truck");
    let b_obj = reach::artificial_bottleneck(&w, 3).unwrap();
    for (x, y, yaw) in [(0.5, -0.15, 0.7), (0.75, 0.12, -0.785), (0.6, 0.0, 0.0)] {
        reach::set_object_pose(&mut w, x, y, yaw).unwrap();
        let p = reach::object_pose(&w).unwrap();
        let want = vertical(x, y, 0.0, yaw) * vertical(0.0, 0.0, 0.0, 0.0).inverse();
        assert!((p.translation.vector - want.translation.vector).norm() < 1e-12);
        assert!(p.rotation.angle_to(&want.rotation) < 1e-12);
        // The simulation's body frame follows the mocap pose after set_object_pose.
        let body = w.model().name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, "object").unwrap();
        let xp = w.data.xpos()[body];
        assert!((xp[0] - x).abs() < 1e-12 && (xp[1] - y).abs() < 1e-12 && xp[2].abs() < 1e-12);
        // The bottleneck is fixed to the object: T_RB = T_RO · T_OB, still vertical, yaws add.
        let b = reach::bottleneck_in_world(&w, 3).unwrap();
        assert!((b.translation.vector - (p * b_obj).translation.vector).norm() < 1e-12);
        let dyaw = c2f::sim::pose::wrap_angle(yaw_of(&b.rotation) - yaw_of(&b_obj.rotation) - yaw);
        assert!(dyaw.abs() < 1e-9);
        assert!((b.rotation * nalgebra::Vector3::z() + nalgebra::Vector3::z()).norm() < 1e-12);
    }
    // reset() puts the object back at its training pose.
    reach::set_object_pose(&mut w, 0.5, 0.1, 0.3).unwrap();
    w.reset();
    assert!(
        (reach::object_pose(&w).unwrap().translation.vector - nalgebra::Vector3::new(0.6, 0.0, 0.0)).norm() < 1e-12
    );
}

#[test]
fn bottleneck_is_reachable_at_the_edges_of_the_test_range() {
    // Object yaw ±45° (the 90° test range) plus bottleneck yaw ±45°: the arm must reach it.
    for name in OBJECTS {
        let mut w = world(name);
        for (x, y, yaw) in
            [(0.4, -0.2, -YAW_RANGE), (0.8, 0.2, YAW_RANGE), (0.4, 0.2, YAW_RANGE), (0.8, -0.2, -YAW_RANGE)]
        {
            reach::set_object_pose(&mut w, x, y, yaw).unwrap();
            for seed in 0..4 {
                let b = reach::bottleneck_in_world(&w, seed).unwrap();
                w.teleport(&b).unwrap_or_else(|e| panic!("{name} at ({x}, {y}, {yaw:.2}), seed {seed}: {e}"));
            }
        }
    }
}

#[test]
fn near_clip_plane_keeps_the_object_in_view_at_the_bottleneck() {
    for name in OBJECTS {
        let w = world(name);
        let m = w.model();
        let (znear, extent) = (m.vis().map.znear as f64, m.stat().extent);
        let near = znear * extent;
        assert!(
            near <= ZNEAR_MAX,
            "{name}: the wrist camera clips everything nearer than {:.1} cm (<visual><map znear=\"{znear:.4}\"> x model \
             extent {extent:.2} m), so the object's top vanishes at the bottleneck (~8 cm below the camera); \
             lower znear or pin <statistic extent> in scenes/common/arena.xml",
            near * 100.0
        );
    }
}

fn wrist_image(w: &mut World, cam: &mut Camera, pose: &Pose) -> Image {
    w.teleport(pose).unwrap_or_else(|e| panic!("teleport: {e}"));
    cam.render(&mut w.data).expect("render")
}

#[test]
fn wrist_image_shows_the_yaw() {
    let mut weak = Vec::new();
    for name in OBJECTS {
        let mut w = world(name);
        let mut cam = Camera::wrist(w.model(), &w.arm, 64).expect("EGL renderer");
        let above = vertical(0.6, 0.0, 0.30, 0.0);
        reach::set_object_pose(&mut w, 0.6, 0.0, 0.0).unwrap();
        let a = wrist_image(&mut w, &mut cam, &above);
        let a2 = wrist_image(&mut w, &mut cam, &above);
        assert_eq!(a, a2, "{name}: rendering is not deterministic");
        reach::set_object_pose(&mut w, 0.6, 0.0, YAW_RANGE).unwrap();
        let b = wrist_image(&mut w, &mut cam, &above);
        let d = a.mean_abs_diff(&b);
        eprintln!("{name:8} 45° turn: mean abs diff {d:.2}");
        if d <= ROTATION_DIFF_MIN {
            weak.push(format!("{name}: {d:.2}"));
        }
    }
    assert!(weak.is_empty(), "a 45° turn barely changes the image (mean abs diff <= {ROTATION_DIFF_MIN}): {weak:?}");
}

#[test]
fn object_file_is_wrapped_into_a_scene() {
    let dir = tempfile::tempdir().unwrap();
    // A textured block: its texture sits next to the file and is found relative to it.
    let tex = image::RgbImage::from_fn(16, 16, |x, y| image::Rgb([(x * 16) as u8, (y * 16) as u8, 90]));
    tex.save(dir.path().join("block.png")).unwrap();
    let file = dir.path().join("block.xml");
    std::fs::write(
        &file,
        r#"<mujoco model="block">
  <asset>
    <texture name="block" type="2d" file="block.png"/>
    <material name="block" texture="block"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0">
      <geom type="box" size="0.08 0.04 0.03" pos="0 0 0.03" material="block" contype="2" conaffinity="3"/>
      <geom type="box" size="0.01 0.01 0.01" pos="0.06 0 0.07" rgba="1 0 0 1"/>
    </body>
  </worldbody>
</mujoco>
"#,
    )
    .unwrap();
    let obj = ReachObject::from_object_file(&file, dir.path()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(obj.name(), "block");
    assert!(obj.scene().is_file());
    let mut w = obj.load(&Config::default().world()).unwrap();
    let ext = reach::extent(&w).unwrap();
    assert!((ext.footprint.width() - 0.16).abs() < 1e-9 && (ext.footprint.depth() - 0.08).abs() < 1e-9, "{ext:?}");
    assert!((ext.top - 0.08).abs() < 1e-9);
    reach::set_object_pose(&mut w, 0.55, 0.05, 0.4).unwrap();
    let b = reach::bottleneck_in_world(&w, 0).unwrap();
    w.teleport(&b).unwrap();
    let mut cam = Camera::wrist(w.model(), &w.arm, 64).unwrap();
    assert!(cam.render(&mut w.data).unwrap().std_dev() > 5.0);
}

#[test]
fn bad_object_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // Missing file.
    let e = ReachObject::from_object_file(&dir.path().join("nope.xml"), dir.path()).expect_err("must fail").to_string();
    assert!(e.contains("nope.xml"), "{e}");
    // Malformed XML: MuJoCo's message and the user's path.
    let p = write(
        "broken.xml",
        "<mujoco><worldbody><body name='object' mocap='true'><geom type='sphere' size='0.05'/></body></worldbody>",
    );
    let e = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail");
    assert!(matches!(e, Error::ModelLoad { .. }), "{e:?}");
    let s = e.to_string();
    assert!(s.contains("broken.xml") && s.contains("MuJoCo could not load") && s.to_lowercase().contains("xml"), "{s}");
    // A missing texture file: MuJoCo names it.
    let p = write(
        "notex.xml",
        r#"<mujoco><asset><texture name="t" type="2d" file="missing.png"/><material name="m" texture="t"/></asset>
  <worldbody><body name="object" mocap="true" pos="0.6 0 0"><geom type="box" size="0.05 0.05 0.05" material="m"/></body></worldbody></mujoco>"#,
    );
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("notex.xml") && s.contains("missing.png"), "{s}");
    // No body named object.
    let p = write(
        "noobj.xml",
        r#"<mujoco><worldbody><body name="thing" mocap="true"><geom type="sphere" size="0.05"/></body></worldbody></mujoco>"#,
    );
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("noobj.xml") && s.contains("object"), "{s}");
    // Not a mocap body.
    let p = write(
        "free.xml",
        r#"<mujoco><worldbody><body name="object" pos="0.6 0 0.05"><geom type="sphere" size="0.05"/></body></worldbody></mujoco>"#,
    );
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("free.xml") && s.contains("mocap"), "{s}");
    // A name clash with the arena.
    let p = write(
        "clash.xml",
        r#"<mujoco><worldbody><body name="object" mocap="true"><geom name="table" type="sphere" size="0.05"/></body></worldbody></mujoco>"#,
    );
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("clash.xml") && s.contains("table"), "{s}");
    eprintln!("{s}");
}

/// Pastes `img` scaled up by `k` at (x0, y0).
fn paste(sheet: &mut image::RgbImage, img: &Image, k: u32, x0: u32, y0: u32) {
    for y in 0..img.height as u32 * k {
        for x in 0..img.width as u32 * k {
            let i = ((y / k) as usize * img.width + (x / k) as usize) * 3;
            sheet.put_pixel(x0 + x, y0 + y, image::Rgb([img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]));
        }
    }
}

/// The contact sheet results/reach_objects.png: one column per object (OBJECTS order); rows:
/// (1) the start view, 50 cm above the task-space centre, object at its training pose; (2) 10 cm
/// above the bottleneck (seed 0), training pose; (3) the start view with the object moved to
/// (0.68, −0.1) and turned by 45°; (4) 10 cm above that pose's bottleneck for seed 1 (for seed 0
/// it would repeat row 2: the bottleneck moves with the object). Each 64×64 wrist image is
/// scaled ×3 (nearest) with a 4 px gap.
#[test]
#[ignore = "writes results/reach_objects.png; run with --ignored contact_sheet"]
fn contact_sheet() {
    let (k, gap) = (3u32, 4u32);
    let tile = 64 * k + gap;
    let mut sheet =
        image::RgbImage::from_pixel(tile * OBJECTS.len() as u32 + gap, tile * 4 + gap, image::Rgb([255, 255, 255]));
    let cfg = Config::default();
    let ts = &cfg.task_space;
    let start = vertical(ts.center_x, ts.center_y, ts.start_height, 0.0);
    for (col, name) in OBJECTS.iter().enumerate() {
        let mut w = world(name);
        let mut cam = Camera::wrist(w.model(), &w.arm, cfg.camera.wrist_size).unwrap();
        for (row, (x, y, yaw)) in [(0.6, 0.0, 0.0), (0.68, -0.1, YAW_RANGE)].into_iter().enumerate() {
            reach::set_object_pose(&mut w, x, y, yaw).unwrap();
            let a = wrist_image(&mut w, &mut cam, &start);
            let mut near = reach::bottleneck_in_world(&w, row as u64).unwrap();
            near.translation.vector.z += 0.10;
            let b = wrist_image(&mut w, &mut cam, &near);
            let x0 = gap + col as u32 * tile;
            paste(&mut sheet, &a, k, x0, gap + (2 * row as u32) * tile);
            paste(&mut sheet, &b, k, x0, gap + (2 * row as u32 + 1) * tile);
        }
    }
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/reach_objects.png");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    sheet.save(&out).unwrap();
    eprintln!("wrote {}", out.display());
}

/// An OBJ box of half-sizes (hx, hy, hz) with its base at z = 0.
fn obj_box(hx: f64, hy: f64, hz: f64) -> String {
    let mut s = String::new();
    for k in 0..8 {
        let x = if k & 1 != 0 { hx } else { -hx };
        let y = if k & 2 != 0 { hy } else { -hy };
        let z = if k & 4 != 0 { 2.0 * hz } else { 0.0 };
        s.push_str(&format!("v {x} {y} {z}\n"));
    }
    // Twelve outward triangles (1-based vertex indices).
    for f in [
        [1, 3, 4],
        [1, 4, 2],
        [5, 6, 8],
        [5, 8, 7],
        [1, 2, 6],
        [1, 6, 5],
        [3, 7, 8],
        [3, 8, 4],
        [1, 5, 7],
        [1, 7, 3],
        [2, 4, 8],
        [2, 8, 6],
    ] {
        s.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
    }
    s
}

/// An OBJ right-triangle prism: legs `a` along x and `b` along y, `h` tall, base at z = 0. Its
/// principal axes are not x and y, so a box in its inertia frame overstates its extent.
fn obj_wedge(a: f64, b: f64, h: f64) -> (String, Vec<[f64; 3]>) {
    let v = vec![[0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, h], [a, 0.0, h], [0.0, b, h]];
    let mut s: String = v.iter().map(|p| format!("v {} {} {}\n", p[0], p[1], p[2])).collect();
    for f in [[1, 3, 2], [4, 5, 6], [1, 2, 5], [1, 5, 4], [2, 3, 6], [2, 6, 5], [3, 1, 4], [3, 4, 6]] {
        s.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
    }
    (s, v)
}

#[test]
fn mesh_extents_come_from_the_vertices_of_a_rotated_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let (text, verts) = obj_wedge(0.12, 0.04, 0.02);
    std::fs::write(dir.path().join("wedge.obj"), text).unwrap();
    let file = dir.path().join("wedge.xml");
    std::fs::write(
        &file,
        r#"<mujoco><asset><mesh name="m" file="wedge.obj"/></asset>
  <worldbody><body name="object" mocap="true" pos="0.6 0 0">
    <geom type="mesh" mesh="m" pos="-0.03 -0.01 0" euler="0 0 0.5" contype="2" conaffinity="3"/>
  </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let obj = ReachObject::from_object_file(&file, dir.path()).unwrap_or_else(|e| panic!("{e}"));
    let w = obj.load(&Config::default().world()).unwrap();
    let ext = reach::extent(&w).unwrap();
    // The wedge's own vertices, turned by 0.5 rad about z and moved by the geom's pos.
    let (c, s) = (0.5f64.cos(), 0.5f64.sin());
    let pts: Vec<[f64; 3]> =
        verts.iter().map(|p| [c * p[0] - s * p[1] - 0.03, s * p[0] + c * p[1] - 0.01, p[2]]).collect();
    let max = |k: usize| pts.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
    let min = |k: usize| pts.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let f = ext.footprint;
    for (got, want) in [(f.max_x, max(0)), (f.min_x, min(0)), (f.max_y, max(1)), (f.min_y, min(1)), (ext.top, 0.02)] {
        assert!((got - want).abs() < 1e-6, "extent {ext:?}: {got} vs {want}");
    }
}

#[test]
fn object_files_explain_themselves() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let body = |geom: &str| {
        format!(
            "<mujoco>\n<worldbody>\n<body name=\"object\" mocap=\"true\" pos=\"0.6 0 0\">\n{geom}\n</body>\n</worldbody>\n</mujoco>\n"
        )
    };
    // A <compiler> element, by line.
    let p = write(
        "comp.xml",
        &format!("<!-- mine -->\n<compiler angle=\"degree\"/>\n{}", body("<geom type='sphere' size='0.05'/>")),
    );
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("comp.xml") && s.contains("line 2") && s.contains("<compiler>"), "{s}");
    // A schema error, with its line in the user's file (not the include's "line 0").
    let p = write("attr.xml", &body("<geom type='sphere' size='0.05' bogus='1'/>"));
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("attr.xml") && s.contains("bogus") && s.contains("line 4"), "{s}");
    // A name the arena already uses.
    let p = write("clash2.xml", &body("<geom name='table' type='sphere' size='0.05'/>"));
    let s = ReachObject::from_object_file(&p, dir.path()).expect_err("must fail").to_string();
    assert!(s.contains("'table'") && s.contains("arena or the arm") && s.contains("rename"), "{s}");
    // Too large for the task space, and too tall for an approach: the limits are named.
    let ts = Config::default().task_space;
    let p = write("wide.xml", &body("<geom type='box' size='0.3 0.05 0.02' pos='0 0 0.02'/>"));
    let obj = ReachObject::from_object_file(&p, dir.path()).unwrap();
    let e = reach::check_size("wide", &reach::extent(&obj.load(&Config::default().world()).unwrap()).unwrap(), &ts);
    let s = e.expect_err("must fail").to_string();
    assert!(s.contains("too large") && s.contains("20.0 cm of radius"), "{s}");
    let p = write("tall.xml", &body("<geom type='box' size='0.04 0.04 0.2' pos='0 0 0.2'/>"));
    let obj = ReachObject::from_object_file(&p, dir.path()).unwrap();
    let e = reach::check_size("tall", &reach::extent(&obj.load(&Config::default().world()).unwrap()).unwrap(), &ts);
    let s = e.expect_err("must fail").to_string();
    assert!(s.contains("tall") && s.contains("approach") && s.contains("30.0 cm tall"), "{s}");
    // Below the table: the error names the object and how far down it reaches.
    let p = write("sunk.xml", &body("<geom type='box' size='0.04 0.04 0.05' pos='0 0 -0.3'/>"));
    let obj = ReachObject::from_object_file(&p, dir.path()).unwrap();
    let e = reach::check_size("sunk", &reach::extent(&obj.load(&Config::default().world()).unwrap()).unwrap(), &ts);
    let s = e.expect_err("must fail").to_string();
    assert!(s.contains("sunk") && s.contains("below the table") && s.contains("z = -25.0 cm"), "{s}");
    // Every built-in object passes.
    for name in OBJECTS {
        reach::check_size(name, &reach::extent(&world(name)).unwrap(), &ts).unwrap();
    }
}

#[test]
fn render_object_writes_the_three_views() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("box.obj"), obj_box(0.06, 0.03, 0.04)).unwrap();
    let file = dir.path().join("crate.xml");
    std::fs::write(
        &file,
        r#"<mujoco><asset><mesh name="m" file="box.obj"/></asset>
  <worldbody><body name="object" mocap="true" pos="0.6 0 0">
    <geom type="mesh" mesh="m" rgba="0.8 0.4 0.1 1" contype="2" conaffinity="3"/>
  </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let out = dir.path().join("views");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["render", "--object"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--cache")
        .arg(dir.path().join("my-cache"))
        .env("C2F_CACHE", dir.path().join("cache"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The wrapper scene goes to --cache's objects/, not $C2F_CACHE's.
    assert!(std::fs::read_dir(dir.path().join("my-cache/objects")).unwrap().next().is_some());
    assert!(!dir.path().join("cache/objects").exists());
    for f in ["wrist_start.png", "wrist_bottleneck.png", "scene.png"] {
        let img = image::open(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(img.width() >= 64, "{f}");
    }
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("12.0 × 6.0 cm, 8.0 cm tall, fits the protocol"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn render_object_runs_the_protocols_checks_first() {
    // A 2 m box: `render` must say what `bench` says (too large, scale it down), not an IK failure.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("huge.xml");
    std::fs::write(
        &file,
        r#"<mujoco><worldbody><body name="object" mocap="true" pos="0.6 0 0">
    <geom type="box" size="1 1 0.05" pos="0 0 0.05" contype="2" conaffinity="3"/>
  </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["render", "--object"])
        .arg(&file)
        .arg("--out")
        .arg(dir.path().join("views"))
        .env("C2F_CACHE", dir.path().join("cache"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("too large") && e.contains("scale it down") && !e.contains("IK"), "{e}");
    assert!(!dir.path().join("views/scene.png").exists());
}
