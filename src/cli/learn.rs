//! `collect` and `train`: datasets D/E and the networks f/g for one scene, with progress bars,
//! through the same cache units the benches use.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use crate::bench::units::{self, Code};
use crate::bench::Hooks;
use crate::cache::{Cache, Outcome};
use crate::config::Config;
use crate::learn::dataset::Kind;
use crate::tasks::reach::ReachObject;
use crate::tasks::setup::{ReachSetup, Setup};

/// The `--quick` preset: a few trajectories and epochs, for smoke runs.
pub fn quick(cfg: &mut Config) {
    cfg.collect.trajectories_d = cfg.collect.trajectories_d.min(8);
    cfg.collect.trajectories_e = cfg.collect.trajectories_e.min(8);
    cfg.train.max_epochs = cfg.train.max_epochs.min(4);
}

/// The collection setup of a scene name (a reaching object; its bottleneck seeded by `seed`).
pub fn setup_for(scene: &str, cfg: &Config, seed: u64) -> crate::Result<Box<dyn Setup>> {
    let obj = ReachObject::named(scene)?;
    Ok(Box::new(ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(seed, scene))?))
}

fn bar(len: u64, msg: String) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg:24} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(msg);
    pb
}

/// How the cache's last unit came about, in words.
fn how(cache: &Cache, t: Instant) -> String {
    match cache.events().last().map(|e| e.outcome.clone()) {
        Some(Outcome::Reused) => "reused from cache".to_string(),
        Some(Outcome::Rebuilt(why)) => format!("rebuilt ({why}) in {:.1} s", t.elapsed().as_secs_f64()),
        _ => format!("built in {:.1} s", t.elapsed().as_secs_f64()),
    }
}

/// `c2f collect`.
pub fn collect(cfg: &Config, scene: &str, kinds: &[Kind], seed: u64, cache: &Cache) -> anyhow::Result<()> {
    let setup = setup_for(scene, cfg, seed)?;
    for &kind in kinds {
        let n = units::trajectories(cfg, kind);
        let pb = bar(n as u64, format!("{scene} {}", kind.name()));
        let t = Instant::now();
        let ds = units::dataset(cache, Code::built(), setup.as_ref(), cfg, kind, seed, &|k| pb.set_position(k as u64))?;
        pb.finish_and_clear();
        eprintln!(
            "{scene} {}: {} samples from {} trajectories, {}",
            kind.name(),
            ds.len(),
            ds.meta.trajectories,
            how(cache, t)
        );
    }
    Ok(())
}

/// `c2f train`.
pub fn train(cfg: &Config, scene: &str, kinds: &[Kind], seed: u64, cache: &Cache) -> anyhow::Result<()> {
    let setup = setup_for(scene, cfg, seed)?;
    for &kind in kinds {
        let role = match kind {
            Kind::D => "f",
            Kind::E => "g",
        };
        let pb = bar(cfg.train.max_epochs as u64, format!("{scene} {role}"));
        let t = Instant::now();
        let hooks = Hooks {
            stage: &|s: &str| pb.set_message(s.to_string()),
            episode: &|_, _| {},
            collect: &|k, n| {
                pb.set_length(n as u64);
                pb.set_position(k as u64);
            },
            epoch: &|e, _, tl, vl| {
                pb.set_position(e as u64);
                pb.set_message(format!("{scene} {role} loss {tl:.4}/{vl:.4}"));
            },
        };
        let (tr, _, _) = units::network(cache, Code::built(), setup.as_ref(), cfg, role, seed, &hooks)?;
        pb.finish_and_clear();
        let v = &tr.info.val;
        eprintln!(
            "{scene} {role}: validation error x {:.1} mm, y {:.1} mm, yaw {:.2}° (RMS), mean position {:.1} mm vs label std {:.1} mm; \
             within 10 cm of h: x {:.1} mm, y {:.1} mm, yaw {:.2}°; best epoch {}/{}; {} ({:.0} img/s when trained)",
            v.rms_x * 1e3,
            v.rms_y * 1e3,
            v.rms_yaw.to_degrees(),
            v.mean_pos * 1e3,
            v.label_std_pos * 1e3,
            v.near_rms[0] * 1e3,
            v.near_rms[1] * 1e3,
            v.near_rms[2].to_degrees(),
            tr.info.best_epoch,
            tr.info.epochs,
            how(cache, t),
            tr.info.images_per_s
        );
    }
    Ok(())
}
