//! Measures what batched wrist rendering would buy (issue 12, item 2) before the harness is
//! built around it: `k` wrist views of `k` arm states drawn into viewports of one offscreen
//! buffer and read back once, against the same `k` views drawn one by one through
//! [`Camera`]. Checks that every batched view equals its single render pixel for pixel, then
//! prints both rates (views per second) and their ratio, measured back to back in this process.
//!
//! `cargo run --release --example batch_render -- [k] [seconds]` (defaults 8 and 3).

use std::num::NonZero;
use std::time::Instant;

use c2f::config::Config;
use c2f::sim::pose::vertical;
use c2f::sim::render::Gl;
use c2f::sim::{Camera, World};
use mujoco_rs::prelude::*;

const S: usize = 64;

fn main() {
    let k: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let secs: f64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let cfg = Config::default().world();
    let w0 = World::load("arm", &cfg).expect("arm");
    let model = w0.model().clone();
    let mut worlds: Vec<World> = (0..k)
        .map(|i| {
            let mut w = World::new(model.clone(), &cfg).expect("world");
            let f = i as f64 / k.max(1) as f64;
            w.teleport(&vertical(0.52 + 0.16 * f, -0.08 + 0.16 * f, 0.2 + 0.2 * f, -0.5 + f)).expect("pose");
            w
        })
        .collect();
    let arm = w0.arm.clone();
    let vis = &model.vis().global;
    let cols = (vis.offwidth as usize / S).min(k).max(1);
    let rows = k.div_ceil(cols);
    assert!(rows * S <= vis.offheight as usize, "{k} views do not fit the {}×{} buffer", vis.offwidth, vis.offheight);

    // One by one, through the harness's camera.
    let mut cam = Camera::wrist(&model, &arm, S).expect("EGL camera");
    // Like for like: the batched path below draws every geom, so the single one does too (the
    // harness's camera culls geoms outside the view, which is a separate gain: benches/sim.rs).
    cam.set_culling(false);
    let mut singles = vec![vec![0u8; S * S * 3]; k];
    for (w, img) in worlds.iter_mut().zip(singles.iter_mut()) {
        cam.render_into(&mut w.data, img).expect("render");
    }

    // Batched: one context, one scene updated per view, one viewport each, one readback.
    let mut gl = Gl::new(NonZero::new(S as u32).expect("size"), NonZero::new(S as u32).expect("size")).expect("EGL");
    // SAFETY: a GL context is current in this thread.
    let mut con = unsafe { MjrContext::new(&model) };
    con.offscreen();
    let mut scene = MjvScene::new(&model, model.ffi().ngeom as usize + 100);
    let opt = MjvOption { sitegroup: [0; 6], geomgroup: [1, 1, 1, 0, 0, 0], ..Default::default() };
    let mut mcam = MjvCamera::new_fixed(arm.wrist_cam);
    let (bw, bh) = (cols * S, rows * S);
    let mut buf = vec![0u8; bw * bh * 3];
    let mut draw = |worlds: &mut [World], buf: &mut [u8]| {
        // The camera above makes its own context current when it renders.
        gl.make_current().expect("make current");
        for (i, w) in worlds.iter_mut().enumerate() {
            scene.update(&mut w.data, &opt, &MjvPerturb::default(), &mut mcam);
            let (c, r) = (i % cols, i / cols);
            scene.render(&MjrRectangle::new((c * S) as i32, (r * S) as i32, S as i32, S as i32), &con);
        }
        con.read_pixels(Some(buf), None, &MjrRectangle::new(0, 0, bw as i32, bh as i32)).expect("read");
    };
    draw(&mut worlds, &mut buf);
    // View i: the S×S block at column c, row r counted from the bottom (OpenGL), top row first.
    let view = |buf: &[u8], i: usize| -> Vec<u8> {
        let (c, r) = (i % cols, i / cols);
        let mut out = Vec::with_capacity(S * S * 3);
        for y in (0..S).rev() {
            let row = r * S + y;
            out.extend_from_slice(&buf[(row * bw + c * S) * 3..][..S * 3]);
        }
        out
    };
    let same = (0..k).filter(|&i| view(&buf, i) == singles[i]).count();
    let (mut bytes, mut worst) = (0usize, 0u8);
    for (i, single) in singles.iter().enumerate() {
        for (a, b) in view(&buf, i).iter().zip(single) {
            bytes += usize::from(a != b);
            worst = worst.max(a.abs_diff(*b));
        }
    }
    println!(
        "{same} of {k} batched views equal their single render pixel for pixel; {bytes} of {} bytes differ, by at most {worst}",
        k * S * S * 3
    );

    let rate = |f: &mut dyn FnMut()| {
        for _ in 0..10 {
            f();
        }
        let t = Instant::now();
        let mut n = 0;
        while t.elapsed().as_secs_f64() < secs {
            f();
            n += 1;
        }
        (n * k) as f64 / t.elapsed().as_secs_f64()
    };
    let mut one = vec![0u8; S * S * 3];
    let single = rate(&mut || {
        for w in worlds.iter_mut() {
            cam.render_into(&mut w.data, &mut one).expect("render");
        }
    });
    let batched = rate(&mut || draw(&mut worlds, &mut buf));
    println!("{k} views: single {single:.0} views/s, batched {batched:.0} views/s: {:.2}×", batched / single);
}
