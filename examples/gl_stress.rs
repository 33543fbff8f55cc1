//! Stress for the renderer's thread safety: several threads each create a wrist camera, render
//! `frames` views of a moving arm and drop it, over and over, until `seconds` have passed (checked
//! between cameras). Without the process-wide GL lock (src/sim/render.rs), two threads rendering
//! at once crashed Mesa 22.3's llvmpipe (`lp_scene_is_resource_referenced`) after about 6 minutes
//! of `gl_stress 2 300 100000`; with it, 600,000 renders in 6.7 minutes ran clean.
//!
//! `cargo run --release --example gl_stress -- [threads] [seconds] [frames per camera]`
//! (defaults 3, 60 and 5).
use c2f::config::Config;
use c2f::sim::pose::vertical;
use c2f::sim::{Camera, World};
use std::time::Instant;

fn main() {
    let arg = |i: usize, d: f64| std::env::args().nth(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (threads, secs, frames) = (arg(1, 3.0) as usize, arg(2, 60.0), arg(3, 5.0) as usize);
    let t0 = Instant::now();
    let counts: Vec<(usize, usize)> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads)
            .map(|t| {
                s.spawn(move || {
                    let mut w = World::load("arm", &Config::default().world()).expect("arm");
                    let (mut cams, mut renders) = (0, 0);
                    while t0.elapsed().as_secs_f64() < secs {
                        let mut cam = Camera::wrist(w.model(), &w.arm, 64).expect("EGL");
                        cams += 1;
                        for i in 0..frames {
                            let f = ((cams * 7 + i + t) % 10) as f64 / 10.0;
                            w.teleport(&vertical(0.5 + 0.2 * f, -0.1 + 0.2 * f, 0.2 + 0.2 * f, f)).expect("pose");
                            cam.render(&mut w.data).expect("render");
                            renders += 1;
                        }
                    }
                    (cams, renders)
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().expect("thread")).collect()
    });
    let (c, r): (usize, usize) = counts.iter().fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    println!("{threads} threads, {secs} s: {c} cameras created and dropped, {r} renders, no crash");
}
