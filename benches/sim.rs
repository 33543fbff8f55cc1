//! Simulation benchmarks: the 64×64 wrist render (the harness' settings vs MuJoCo's default
//! visual settings, as a ratio in the same process), one physics step and one control step of
//! the arm scene, and one IK update.
//!
//! Run: `cargo bench --bench sim`. The peer: MuJoCo's own Python renderer draws a small scene at
//! 64×64 at ~2700 fps on these 2 cores with shadows and MSAA off and `LP_NUM_THREADS=0`.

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
    let t = Instant::now();
    let mut n = 0u64;
    while t.elapsed().as_secs_f64() < secs {
        let _ = cam.render(&mut world.data).expect("render");
        n += 1;
    }
    n as f64 / t.elapsed().as_secs_f64()
}

fn bench_render(c: &mut Criterion) {
    let cfg = Config::default();
    let mut world = World::load("arm", &cfg.world()).expect("arm");
    world.teleport(&vertical(0.6, 0.0, 0.35, 0.0)).expect("pose");
    let mut cam = Camera::wrist(world.model(), &world.arm, 64).expect("EGL");
    c.bench_function("wrist render 64x64 (harness settings)", |b| {
        b.iter(|| cam.render(&mut world.data).expect("render"))
    });
    // Same scene and state with MuJoCo's default visual quality (4096² shadow map, 4× MSAA,
    // shadow-casting lights): the ratio is what the scene's settings buy.
    let dmodel = default_visual_model();
    let mut dworld = World::new(dmodel.clone(), &cfg.world()).expect("world");
    dworld.teleport(&vertical(0.6, 0.0, 0.35, 0.0)).expect("pose");
    let mut dcam = Camera::wrist(&dmodel, &dworld.arm, 64).expect("EGL");
    let ours = fps(&mut cam, &mut world, 2.0);
    let theirs = fps(&mut dcam, &mut dworld, 2.0);
    println!(
        "wrist render 64x64: harness settings {ours:.0} fps, MuJoCo default visual settings {theirs:.0} fps, ratio {:.1}x \
         (peer: MuJoCo's Python renderer ~2700 fps on a small scene)",
        ours / theirs
    );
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

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
}
