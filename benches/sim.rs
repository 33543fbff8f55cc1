//! Simulation benchmarks: the 64×64 wrist render (the harness's culled camera against the same
//! camera drawing every geom, MuJoCo's default visual settings and MuJoCo's own Python renderer,
//! as ratios measured back to back in the same run), one physics step and one control step of
//! the arm scene, and one IK update.
//!
//! Run: `cargo bench --bench sim`; with `C2F_PEER_PYTHON=/path/to/python` (a Python with
//! `pip install mujoco==3.17.0`) it times MuJoCo's Python renderer too. It also times the wrist
//! render on each offscreen backend, EGL and OSMesa, side by side: one backend per process (MuJoCo
//! binds its GL loader once), so the bench runs itself once per backend, alternating.

use std::sync::Arc;
use std::time::{Duration, Instant};

use c2f::config::Config;
use c2f::sim::pose::vertical;
use c2f::sim::robot::Joints;
use c2f::sim::{scene, Camera, World};
use criterion::{criterion_group, Criterion};

fn default_visual_model() -> Arc<mujoco_rs::prelude::MjModel> {
    let mut model = scene::load("arm").expect("arm scene");
    let m = Arc::get_mut(&mut model).expect("fresh model");
    // SAFETY: the model is not shared; we only write visual settings and light flags that the
    // renderer reads when it builds its context.
    unsafe {
        let raw = m.ffi_mut();
        raw.vis.quality.shadowsize = 4096;
        raw.vis.quality.offsamples = 4;
        for i in 0..raw.nlight as usize {
            *raw.light_castshadow.add(i) = true;
        }
    }
    model
}

fn fps(cam: &mut Camera, world: &mut World, secs: f64) -> f64 {
    let mut buf = vec![0u8; cam.image_len()];
    for _ in 0..20 {
        cam.render_into(&mut world.data, &mut buf).expect("render");
    }
    let t = Instant::now();
    let mut n = 0u64;
    while t.elapsed().as_secs_f64() < secs {
        cam.render_into(&mut world.data, &mut buf).expect("render");
        n += 1;
    }
    n as f64 / t.elapsed().as_secs_f64()
}

/// MuJoCo's own Python renderer on the same scene and view (`scripts/peer_render.py`), when a
/// Python with `mujoco` is found (`C2F_PEER_PYTHON`, else `python3`).
fn python_fps(secs: f64) -> Option<f64> {
    let python = std::env::var("C2F_PEER_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/peer_render.py");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/arm.xml");
    let out = std::process::Command::new(python)
        .args([script, scene, &secs.to_string()])
        .env("LP_NUM_THREADS", "0")
        .env("MUJOCO_GL", "egl")
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace().rev().nth(1)?.parse().ok()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_render(c: &mut Criterion) {
    let cfg = Config::default();
    // The view MuJoCo's Python renderer is timed on: the arm at home, the wrist camera.
    let mut world = World::load("arm", &cfg.world()).expect("arm");
    world.teleport_joints(&Joints::from(c2f::sim::robot::HOME));
    let mut cam = Camera::wrist(world.model(), &world.arm, 64).expect("EGL");
    let mut full = Camera::wrist(world.model(), &world.arm, 64).expect("EGL");
    full.set_culling(false);
    let mut img = vec![0u8; cam.image_len()];
    c.bench_function("wrist render 64x64 (harness: culled)", |b| {
        b.iter(|| cam.render_into(&mut world.data, &mut img).expect("render"))
    });
    c.bench_function("wrist render 64x64 (every geom drawn)", |b| {
        b.iter(|| full.render_into(&mut world.data, &mut img).expect("render"))
    });
    // Back to back, three rounds: the harness's camera, the same camera drawing every geom (what
    // MuJoCo's renderers do), MuJoCo's default visual settings, and MuJoCo's Python renderer.
    let dmodel = default_visual_model();
    let mut dworld = World::new(dmodel.clone(), &cfg.world()).expect("world");
    dworld.teleport_joints(&Joints::from(c2f::sim::robot::HOME));
    let mut dcam = Camera::wrist(&dmodel, &dworld.arm, 64).expect("EGL");
    let (mut ours, mut all, mut defaults, mut python) = (vec![], vec![], vec![], vec![]);
    for _ in 0..3 {
        ours.push(fps(&mut cam, &mut world, 2.0));
        all.push(fps(&mut full, &mut world, 2.0));
        defaults.push(fps(&mut dcam, &mut dworld, 1.0));
        python.extend(python_fps(2.0));
    }
    let (ours, all, defaults) = (median(ours), median(all), median(defaults));
    let (culled, drawn) = cam.cull_counts();
    println!(
        "wrist render 64x64, arm at home (median of 3 rounds, back to back):\n  \
         harness (culling {:.0} % of the geoms): {ours:.0} fps\n  \
         every geom drawn: {all:.0} fps (culling: {:.2}x)\n  \
         MuJoCo's default visual settings (shadows, 4x MSAA), every geom: {defaults:.0} fps (harness: {:.1}x)",
        100.0 * culled as f64 / (culled + drawn).max(1) as f64,
        ours / all,
        ours / defaults
    );
    if python.is_empty() {
        println!(
            "  MuJoCo's Python renderer: not measured (no `mujoco` module; `pip install mujoco==3.17.0` and set \
             C2F_PEER_PYTHON to that python)"
        );
    } else {
        let py = median(python);
        println!("  MuJoCo's Python renderer (scripts/peer_render.py): {py:.0} fps (harness: {:.2}x)", ours / py);
    }
    let mut scene_cam = Camera::scene(world.model(), &world.arm, 640, 480).expect("EGL");
    c.bench_function("scene render 640x480", |b| b.iter(|| scene_cam.render(&mut world.data).expect("render")));
}

fn bench_physics(c: &mut Criterion) {
    let cfg = Config::default();
    let mut world = World::load("arm", &cfg.world()).expect("arm");
    world.teleport(&vertical(0.6, 0.0, 0.35, 0.0)).expect("pose");
    c.bench_function("physics step (mj_step, arm scene)", |b| b.iter(|| world.data.step()));
    let target = vertical(0.6, 0.0, 0.35, 0.0);
    c.bench_function("control step (IK + 16 physics steps)", |b| b.iter(|| world.step_toward(&target)));
}

fn bench_ik(c: &mut Criterion) {
    let cfg = Config::default();
    let mut world = World::load("arm", &cfg.world()).expect("arm");
    let start = vertical(0.6, 0.0, 0.35, 0.0);
    world.teleport(&start).expect("pose");
    let q0: Joints = world.commanded_joints();
    let near = vertical(0.6033, 0.0, 0.35, 0.01); // one 30 Hz step at 0.1 m/s
    c.bench_function("IK update (one control step away)", |b| b.iter(|| world.solve_ik(&q0, &near)));
    let home = Joints::from(c2f::sim::robot::HOME);
    let far = vertical(0.75, 0.15, 0.05, 1.2);
    c.bench_function("IK solve from home (cold)", |b| b.iter(|| world.solve_ik(&home, &far)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500)).sample_size(30);
    targets = bench_render, bench_physics, bench_ik
}

/// The culled wrist render's fps on this process's backend (`C2F_GL`), for the parent's table.
fn backend_child() {
    let cfg = Config::default();
    let mut world = World::load("arm", &cfg.world()).expect("arm");
    world.teleport_joints(&Joints::from(c2f::sim::robot::HOME));
    let mut cam = Camera::wrist(world.model(), &world.arm, 64).expect("wrist camera");
    let f = fps(&mut cam, &mut world, 2.0);
    let b = c2f::sim::gl::chosen().map(|b| b.name()).unwrap_or("none");
    println!("BACKEND {b} FPS {f:.1}");
}

/// The wrist render on EGL and on OSMesa, three alternating rounds in child processes.
fn backends_side_by_side() {
    let Ok(me) = std::env::current_exe() else { return };
    let run = |b: &str| -> Option<(String, f64)> {
        let out = std::process::Command::new(&me).env("C2F_BENCH_BACKEND_CHILD", "1").env("C2F_GL", b).output().ok()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text.lines().find(|l| l.starts_with("BACKEND "))?;
        let w: Vec<&str> = line.split_whitespace().collect();
        Some((w.get(1)?.to_string(), w.get(3)?.parse().ok()?))
    };
    let (mut egl, mut osmesa) = (vec![], vec![]);
    for _ in 0..3 {
        egl.extend(run("egl").filter(|(b, _)| b == "egl").map(|(_, f)| f));
        osmesa.extend(run("osmesa").filter(|(b, _)| b == "osmesa").map(|(_, f)| f));
    }
    println!("wrist render 64x64 by offscreen backend (median of 3 alternating rounds, one process each):");
    let show = |name: &str, v: &Vec<f64>| {
        if v.is_empty() {
            println!("  {name}: not available on this machine");
        } else {
            println!("  {name}: {:.0} fps", median(v.clone()));
        }
    };
    show("EGL", &egl);
    show("OSMesa", &osmesa);
    if !egl.is_empty() && !osmesa.is_empty() {
        println!("  OSMesa / EGL: {:.2}x", median(osmesa) / median(egl));
    }
}

fn main() {
    if std::env::var_os("C2F_BENCH_BACKEND_CHILD").is_some() {
        backend_child();
        return;
    }
    backends_side_by_side();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
