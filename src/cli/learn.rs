//! `collect` and `train`: datasets D/E and the networks f/g for one scene, with progress bars
//! and caching.

use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use crate::config::Config;
use crate::learn::collect::{load_or_collect, CacheOutcome, Setup};
use crate::learn::dataset::{Dataset, Kind};
use crate::learn::setups::ReachSetup;
use crate::learn::train::{load_or_train, TrainOutcome, Trained};
use crate::tasks::reach::ReachObject;

/// The `--quick` preset: a few trajectories and epochs, for smoke runs.
pub fn quick(cfg: &mut Config) {
    cfg.collect.trajectories_d = cfg.collect.trajectories_d.min(8);
    cfg.collect.trajectories_e = cfg.collect.trajectories_e.min(8);
    cfg.train.max_epochs = cfg.train.max_epochs.min(4);
}

/// The collection setup of a scene name (a reaching object).
pub fn setup_for(scene: &str, cfg: &Config, seed: u64) -> crate::Result<Box<dyn Setup>> {
    let obj = ReachObject::named(scene)?;
    Ok(Box::new(ReachSetup::new(obj, cfg, crate::cli_seed(seed, scene))?))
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

/// Loads or collects one dataset with a progress bar.
pub fn dataset(setup: &dyn Setup, cfg: &Config, kind: Kind, seed: u64, cache: &Path) -> crate::Result<Dataset> {
    let n = match kind {
        Kind::D => cfg.collect.trajectories_d,
        Kind::E => cfg.collect.trajectories_e,
    };
    let pb = bar(n as u64, format!("{} {}", setup.name(), kind.name()));
    let t = Instant::now();
    let (ds, outcome) = load_or_collect(setup, cfg, kind, seed, cache, &|k| pb.set_position(k as u64))?;
    pb.finish_and_clear();
    let how = match &outcome {
        CacheOutcome::Reused => "reused from cache".to_string(),
        CacheOutcome::Collected => format!("collected in {:.1} s", t.elapsed().as_secs_f64()),
        CacheOutcome::Rebuilt(why) => format!("rebuilt ({why}) in {:.1} s", t.elapsed().as_secs_f64()),
    };
    eprintln!(
        "{} {}: {} samples from {} trajectories, {how}",
        setup.name(),
        kind.name(),
        ds.len(),
        ds.meta.trajectories
    );
    Ok(ds)
}

/// Loads or trains one network with a progress bar.
pub fn network(ds: &Dataset, cfg: &Config, seed: u64, scene: &str, role: &str, cache: &Path) -> crate::Result<Trained> {
    let pb = bar(cfg.train.max_epochs as u64, format!("{scene} {role}"));
    let t = Instant::now();
    let (tr, outcome) = load_or_train(ds, &cfg.train, seed, scene, role, cache, &|e, _, tl, vl| {
        pb.set_position(e as u64);
        pb.set_message(format!("{scene} {role} loss {tl:.4}/{vl:.4}"));
    })?;
    pb.finish_and_clear();
    let v = &tr.info.val;
    let how = match &outcome {
        TrainOutcome::Reused => "reused from cache".to_string(),
        TrainOutcome::Trained => {
            format!("trained in {:.1} s ({:.0} img/s)", t.elapsed().as_secs_f64(), tr.info.images_per_s)
        }
        TrainOutcome::Retrained(why) => format!("retrained ({why}) in {:.1} s", t.elapsed().as_secs_f64()),
    };
    eprintln!(
        "{scene} {role}: validation error x {:.1} mm, y {:.1} mm, yaw {:.2}° (RMS), mean position {:.1} mm vs label std {:.1} mm; \
         within 10 cm of h: x {:.1} mm, y {:.1} mm, yaw {:.2}°; best epoch {}/{}; {how}",
        v.rms_x * 1e3,
        v.rms_y * 1e3,
        v.rms_yaw.to_degrees(),
        v.mean_pos * 1e3,
        v.label_std_pos * 1e3,
        v.near_rms[0] * 1e3,
        v.near_rms[1] * 1e3,
        v.near_rms[2].to_degrees(),
        tr.info.best_epoch,
        tr.info.epochs
    );
    Ok(tr)
}

/// `c2f collect`.
pub fn collect(cfg: &Config, scene: &str, kinds: &[Kind], seed: u64, cache: &Path) -> anyhow::Result<()> {
    let setup = setup_for(scene, cfg, seed)?;
    for &k in kinds {
        dataset(setup.as_ref(), cfg, k, seed, cache)?;
    }
    Ok(())
}

/// `c2f train`.
pub fn train(cfg: &Config, scene: &str, kinds: &[Kind], seed: u64, cache: &Path) -> anyhow::Result<()> {
    let setup = setup_for(scene, cfg, seed)?;
    for &k in kinds {
        let ds = dataset(setup.as_ref(), cfg, k, seed, cache)?;
        let role = match k {
            Kind::D => "f",
            Kind::E => "g",
        };
        network(&ds, cfg, seed, scene, role, cache)?;
    }
    Ok(())
}
