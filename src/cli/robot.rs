//! `render` and `check-robot`.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context};

use crate::config::Config;
use crate::sim::check;
use crate::sim::pose::vertical;
use crate::sim::{Camera, World};

pub fn render(cfg: &Config, scene: &str, out: &Path) -> anyhow::Result<()> {
    let mut world = World::load(scene, &cfg.world())?;
    let ts = &cfg.task_space;
    // A view from 35 cm above the task space centre, gripper half open.
    world.teleport(&vertical(ts.center_x, ts.center_y, 0.35, 0.0))?;
    world.step();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut wrist = Camera::wrist(world.model(), &world.arm, cfg.camera.wrist_size)?;
    let mut third = Camera::scene(world.model(), &world.arm, cfg.camera.scene_width, cfg.camera.scene_height)?;
    wrist.render(&mut world.data)?.save_png(&out.join("wrist.png"))?;
    third.render(&mut world.data)?.save_png(&out.join("scene.png"))?;
    println!("wrote {} and {}", out.join("wrist.png").display(), out.join("scene.png").display());
    Ok(())
}

/// `render --object FILE.xml`: what the robot will see of a user's object, before any run: the
/// wrist view from the start of an approach (above the task-space centre) and at the object's
/// artificial bottleneck (seed 0), and a third-person view; the object's size is checked too.
/// (`wrappers`: where the generated wrapper scene goes, `<cache>/objects`.)
pub fn render_object(cfg: &Config, file: &Path, out: &Path, wrappers: &Path) -> anyhow::Result<()> {
    use crate::tasks::reach::{self, ReachObject};
    use crate::tasks::setup::{ReachSetup, Setup};
    crate::files::ensure_writable_dir(out, "--out")?;
    let obj = ReachObject::from_object_file(file, wrappers)?;
    let name = obj.name().to_string();
    let mut world = obj.load(&cfg.world())?;
    let ext = reach::extent(&world)?;
    // The protocol's checks first, the same `bench` runs: a bad object is named before any view.
    reach::check_size(&name, &ext, &cfg.task_space)?;
    let setup = ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(0, &name))?;
    let b = setup.bottleneck();
    let ts = &cfg.task_space;
    let mut wrist = Camera::wrist(world.model(), &world.arm, cfg.camera.wrist_size)?;
    let mut third = Camera::scene(world.model(), &world.arm, cfg.camera.scene_width, cfg.camera.scene_height)?;
    let yaw = crate::sim::pose::yaw_of(&b.rotation);
    world.teleport(&vertical(ts.center_x, ts.center_y, ts.start_height, yaw))?;
    world.step();
    wrist.render(&mut world.data)?.save_png(&out.join("wrist_start.png"))?;
    world.teleport(&b)?;
    world.step();
    wrist.render(&mut world.data)?.save_png(&out.join("wrist_bottleneck.png"))?;
    third.render(&mut world.data)?.save_png(&out.join("scene.png"))?;
    let f = ext.footprint;
    println!(
        "{name}: {:.1} × {:.1} cm, {:.1} cm tall, fits the protocol (on the table, inside the task space at any yaw, \
         its bottleneck reachable); bottleneck (seed 0) {:.1} cm above the table; wrote \
         {}/{{wrist_start,wrist_bottleneck,scene}}.png",
        f.width() * 100.0,
        f.depth() * 100.0,
        ext.top * 100.0,
        b.translation.z * 100.0,
        out.display()
    );
    Ok(())
}

pub fn check(cfg: &Config, poses: usize, seed: u64) -> anyhow::Result<()> {
    if poses == 0 {
        bail!("--poses must be at least 1: with no poses there is nothing to check");
    }
    let mut world = World::load("arm", &cfg.world())?;
    let t0 = Instant::now();
    let reach = check::reachability(&mut world, poses.max(1) * 10, seed);
    println!(
        "reachability: {}/{} vertical poses (x, y over the {:.0}×{:.0} cm task space, z {:.0}–{:.0} cm, yaw ±90°) \
         reachable without limits or self-collision; max IK error {:.4} mm / {:.5}° ({:.1} s)",
        reach.checked - reach.failures.len(),
        reach.checked,
        cfg.task_space.size * 100.0,
        cfg.task_space.size * 100.0,
        check::HEIGHTS.0 * 100.0,
        check::HEIGHTS.1 * 100.0,
        reach.max_pos_err * 1e3,
        reach.max_rot_err.to_degrees(),
        t0.elapsed().as_secs_f64()
    );
    for (p, why) in reach.failures.iter().take(10) {
        let t = p.translation.vector;
        println!(
            "  unreachable: ({:.3}, {:.3}, {:.3}) yaw {:.1}°: {why}",
            t.x,
            t.y,
            t.z,
            crate::sim::pose::yaw_of(&p.rotation).to_degrees()
        );
    }
    let t0 = Instant::now();
    let acc = check::accuracy(&mut world, poses, seed);
    println!(
        "accuracy: {} moves through the physics; final tcp error max {:.3} mm / {:.4}°, mean {:.3} mm ({:.1} s)",
        acc.n,
        acc.max_pos_err * 1e3,
        acc.max_rot_err.to_degrees(),
        acc.mean_pos_err * 1e3,
        t0.elapsed().as_secs_f64()
    );
    let ts = &cfg.task_space;
    let a = vertical(ts.center_x - 0.15, ts.center_y - 0.15, 0.40, -0.5);
    let b = vertical(ts.center_x + 0.15, ts.center_y + 0.12, 0.10, 0.6);
    let line = check::line_tracking(&mut world, &a, &b);
    println!(
        "straight line: max deviation {:.3} mm from the line, overshoot past its end {:.3} mm; speed {:.4} m/s commanded, {:.4} m/s measured, per-step error max {:.1} %",
        line.max_deviation * 1e3,
        line.overshoot.max(0.0) * 1e3,
        line.commanded_speed,
        line.measured_speed,
        line.max_speed_err * 100.0
    );
    let ok = reach.failures.is_empty()
        && acc.max_pos_err <= 1e-3
        && acc.max_rot_err.to_degrees() <= 0.2
        && line.max_deviation <= 1e-3
        && line.max_speed_err <= 0.05;
    if !ok {
        bail!("robot check failed (limits: all poses reachable, ≤ 1 mm / 0.2°, line ≤ 1 mm and speed within 5 %)");
    }
    println!("robot check passed");
    Ok(())
}
