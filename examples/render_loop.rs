//! Renders the wrist camera in a loop for a few seconds and prints frames per second (for
//! profiling the renderer with `perf`).
use c2f::config::Config;
use c2f::sim::pose::vertical;
use c2f::sim::{Camera, World};
fn main() {
    let secs: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let mut w = World::load("arm", &Config::default().world()).expect("arm");
    // The home posture, so that MuJoCo's Python renderer can be timed on the same view
    // (scripts/peer_render.py).
    w.teleport_joints(&c2f::sim::robot::Joints::from(c2f::sim::robot::HOME));
    let _ = vertical;
    let mut cam = Camera::wrist(w.model(), &w.arm, 64).expect("EGL");
    let mut buf = vec![0u8; 64 * 64 * 3];
    for _ in 0..50 {
        cam.render_into(&mut w.data, &mut buf).expect("render");
    }
    let t = std::time::Instant::now();
    let mut n = 0;
    while t.elapsed().as_secs_f64() < secs {
        cam.render_into(&mut w.data, &mut buf).expect("render");
        n += 1;
    }
    println!("{:.0} fps", n as f64 / t.elapsed().as_secs_f64());
}
