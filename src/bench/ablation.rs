//! `bench ablation`: the experiments that explain f, one factor at a time on the reaching
//! objects with Table I's metrics: the size of D (the paper: the method "can automatically
//! improve in performance with more data collection"), the training budget, the network width
//! (this harness's vs the author's), colour jitter, the MC-dropout sample count K, the size of E
//! (g's error at the bottleneck height against f's), f's training schedule (the one chosen
//! against the one before), and RGB against RGB-D input (the wrist camera's depth as a fourth
//! channel, for f and g alike: the paper names 3D vision as future work).
//!
//! Every level is a whole `bench reaching` run ([`crate::bench::reaching::run`]) of the chosen
//! objects with one setting changed from the base configuration, so its units live in the same
//! cache as Table I's: the base level of every factor is Table I's own units, and a rerun, or a
//! later run at full scale, reuses whatever was built.

use crate::bench::plan::Seeds;
use crate::bench::reaching::{self, ReachingOptions, ReachingRun};
use crate::bench::units::{at_h, network, AtH, Code};
use crate::bench::Hooks;
use crate::cache::Cache;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::Method;
use crate::sim::camera::Channels;
use crate::tasks::poses::PoseRange;
use crate::tasks::reach::ReachObject;
use crate::tasks::setup::ReachSetup;

/// One setting of a factor.
#[derive(Debug, Clone)]
pub struct Level {
    /// "50 trajectories".
    pub label: String,
    /// The number on a curve's x axis (trajectories, epochs, K, …).
    pub value: f64,
    /// The configuration of this level.
    pub cfg: Config,
    /// MC-dropout samples K.
    pub mc_samples: usize,
}

/// A factor and its levels; `base` is the level equal to the base configuration.
#[derive(Debug, Clone)]
pub struct Factor {
    /// Command-line name ("d-size").
    pub name: &'static str,
    /// What it varies, for the report.
    pub what: &'static str,
    /// The levels, in order.
    pub levels: Vec<Level>,
    /// Index of the level equal to the base configuration.
    pub base: usize,
}

/// Every factor's name, in report order.
pub const FACTORS: [&str; 10] =
    ["d-size", "schedule", "budget", "width", "jitter", "mc-k", "e-size", "input", "d-start", "realism"];

/// The realism factor's actuation error per axis (mm) and in yaw (°): sized so the Oracle's
/// mean error is about the paper's real-arm 0.3 mm (the mean norm of three axes of σ s is
/// 1.60 s).
pub const ACTUATION: (f64, f64) = (0.19, 0.02);

/// The methods whose errors an ablation reports (f alone, and fused with each uncertainty that
/// does not need a second network).
pub const METHODS: [Method; 4] =
    [Method::Oracle, Method::VisualServoing, Method::FilteringPrior, Method::FilteringDropout];

/// The factors over `base` (the default levels; `full` adds the costly ones: 200 and 400
/// trajectories, twice the epochs, 200 E trajectories). `given_d`, when given, are D's sizes in
/// place of the default ones (the base configuration's is always among them, so each level has
/// its base; sorted, each once).
pub fn factors(base: &Config, full: bool, given_d: Option<&[usize]>) -> Vec<Factor> {
    let level = |label: String, value: f64, f: &dyn Fn(&mut Config)| {
        let mut cfg = base.clone();
        f(&mut cfg);
        Level { label, value, cfg, mc_samples: 50 }
    };
    let with_base = |name, what, mut levels: Vec<Level>| {
        let base_at = levels.iter().position(|l| l.cfg == *base && l.mc_samples == 50);
        let base_at = match base_at {
            Some(i) => i,
            None => {
                levels.push(Level { label: "base".into(), value: f64::NAN, cfg: base.clone(), mc_samples: 50 });
                levels.len() - 1
            }
        };
        Factor { name, what, levels, base: base_at }
    };
    let d_sizes = match given_d {
        Some(given) => {
            let mut d = given.to_vec();
            d.push(base.collect.trajectories_d);
            d.sort_unstable();
            d.dedup();
            d
        }
        None if full => vec![10, 25, 50, 100, 200, 400],
        None => vec![10, 25, 50, 100],
    };
    let noise = |r: &mut crate::sim::realism::RealismConfig| (r.pixel_noise, r.exposure) = (3.0, 0.1);
    let camera = |r: &mut crate::sim::realism::RealismConfig| (r.camera_shift_mm, r.camera_tilt_deg) = (2.0, 0.5);
    let actuation = |r: &mut crate::sim::realism::RealismConfig| (r.actuation_mm, r.actuation_deg) = ACTUATION;
    let mut epochs = vec![10, 20, base.train.max_epochs];
    let mut e_sizes = vec![25, 50, 100];
    if full {
        epochs.push(2 * base.train.max_epochs);
        e_sizes.push(200);
    }
    epochs.sort_unstable();
    epochs.dedup();
    let d: Vec<Level> = d_sizes
        .iter()
        .map(|&n| level(format!("{n} trajectories"), n as f64, &|c| c.collect.trajectories_d = n))
        .collect();
    let b: Vec<Level> =
        epochs.iter().map(|&n| level(format!("at most {n} epochs"), n as f64, &|c| c.train.max_epochs = n)).collect();
    let w = vec![
        level("this harness's (conv 16/32/32/64, FC 256/128/64)".into(), 0.0, &|c| {
            c.train.net.channels = [16, 32, 32, 64];
            c.train.net.hidden = [256, 128, 64];
        }),
        level("the author's (conv 32/48/64/128, FC 200/200/200)".into(), 1.0, &|c| {
            c.train.net.channels = [32, 48, 64, 128];
            c.train.net.hidden = [200, 200, 200];
        }),
    ];
    let sched = vec![
        level("raw validation loss, 30 epochs, patience 6, LR patience 2 (before)".into(), 0.0, &|c| {
            (c.train.smoothing, c.train.max_epochs, c.train.patience, c.train.lr_patience) = (1.0, 30, 6, 2);
        }),
        level("smoothed (0.3), 60 epochs, patience 10, LR patience 4".into(), 1.0, &|c| {
            (c.train.smoothing, c.train.max_epochs, c.train.patience, c.train.lr_patience) = (0.3, 60, 10, 4);
        }),
    ];
    let j = vec![
        level("no jitter".into(), 0.0, &|c| c.train.jitter = 0.0),
        level("±0.1 per channel (the author's)".into(), 0.1, &|c| c.train.jitter = 0.1),
    ];
    let k = [50usize, 1000]
        .iter()
        .map(|&k| Level { mc_samples: k, ..level(format!("K = {k}"), k as f64, &|_| {}) })
        .collect();
    let e: Vec<Level> = e_sizes
        .iter()
        .map(|&n| level(format!("{n} E trajectories"), n as f64, &|c| c.collect.trajectories_e = n))
        .collect();
    let input = [Channels::Rgb, Channels::Rgbd]
        .iter()
        .enumerate()
        .map(|(i, &ch)| {
            let label = match ch {
                Channels::Rgb => "RGB (the paper's)",
                Channels::Rgbd => "RGB-D (depth as a fourth channel)",
            };
            level(label.into(), i as f64, &|c| c.train.net.input = ch)
        })
        .collect();
    let starts = crate::learn::collect::DStart::ALL
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            let label = match s {
                crate::learn::collect::DStart::Square => "square: over the task space, object at its training pose",
                crate::learn::collect::DStart::Object => "object: every first view a test pose can produce",
                crate::learn::collect::DStart::Edges => "edges: over the task space, favouring its edges",
            };
            level(label.into(), i as f64, &|c| c.collect.d_start = s)
        })
        .collect();
    let real = vec![
        level("a perfect robot (none)".into(), 0.0, &|_| {}),
        level("image noise: σ 3 levels per pixel, exposure ±10 %".into(), 1.0, &|c| noise(&mut c.realism)),
        level("camera moved on its mount at test: 2 mm, 0.5°".into(), 2.0, &|c| camera(&mut c.realism)),
        level(
            format!("actuation error: σ {} mm per axis, {}° in yaw (Oracle ≈ 0.3 mm)", ACTUATION.0, ACTUATION.1),
            3.0,
            &|c| actuation(&mut c.realism),
        ),
        level("all three".into(), 4.0, &|c| {
            noise(&mut c.realism);
            camera(&mut c.realism);
            actuation(&mut c.realism);
        }),
    ];
    vec![
        with_base("d-size", "trajectories in D (f's training data)", d),
        with_base("schedule", "f's training schedule: what early stopping and the LR decay watch", sched),
        with_base("budget", "most training epochs (early stopping as configured)", b),
        with_base("width", "network width", w),
        with_base("jitter", "colour jitter in training", j),
        with_base("mc-k", "MC-dropout samples K per image (the paper: 50; the author's code: 1000)", k),
        with_base("e-size", "trajectories in E (g's training data): g against f at h", e),
        with_base("input", "what the wrist images hold (D, E and the approach alike)", input),
        with_base(
            "d-start",
            "where D's trajectories start (`collect.d_start`): D's coverage of the test's first views",
            starts,
        ),
        with_base("realism", "what a real robot adds: image noise, camera error, actuation error (`realism`)", real),
    ]
}

/// What to run.
#[derive(Debug, Clone)]
pub struct AblationOptions {
    /// Reaching objects.
    pub objects: Vec<String>,
    /// Test poses per object.
    pub poses: usize,
    /// Seed of the bottlenecks and test poses.
    pub seed: u64,
    /// Training seeds.
    pub seeds: Seeds,
    /// Factors to run (names from [`FACTORS`]).
    pub factors: Vec<String>,
    /// The costly levels too.
    pub full: bool,
    /// D's sizes for the d-size factor in place of the default ones (`--d-sizes`).
    pub d_sizes: Option<Vec<usize>>,
    /// Which reading of the test poses.
    pub pose_range: PoseRange,
}

/// One level's measurements.
#[derive(Debug, Clone)]
pub struct LevelRun {
    /// The level.
    pub level: Level,
    /// Its `bench reaching` run (the [`METHODS`]).
    pub run: ReachingRun,
    /// For E's size: f and g at h per object and seed.
    pub at_h: Vec<(String, u64, AtH)>,
    /// What the level's datasets and networks cost to build, s (collect, train): their
    /// manifests' build times, summed over the distinct units the level used, built here or read
    /// back, so a level's cold cost is known however much of it the cache already held.
    pub cold_s: (f64, f64),
}

/// The (collect, train) build seconds of the distinct dataset and network units in `events`, and
/// of the dataset of every network there ([`crate::bench::cold_seconds`]).
pub(crate) fn cold_cost(cache: &Cache, events: &[crate::cache::Event]) -> (f64, f64) {
    let by = crate::bench::cold_seconds(cache, events);
    let of = |kind: &str| by.iter().find(|(k, _)| k == kind).map_or(0.0, |(_, s)| *s);
    (of("datasets"), of("nets"))
}

/// A factor's runs.
#[derive(Debug, Clone)]
pub struct FactorRun {
    /// The factor.
    pub factor: Factor,
    /// One per level, in order.
    pub levels: Vec<LevelRun>,
    /// What built them, besides the configuration and seeds ([`keyed_code`]).
    pub code: String,
}

/// The fingerprint of everything an ablation's cache units are keyed by besides the
/// configuration and the seeds: the source files of the simulation, collection, learning and
/// evaluation, the reaching runner's, the methods' own files, and each object's scene. Two runs
/// with the same fingerprint, configuration and pose seed build the same units, so their
/// measurements may be combined ([`crate::report::combine`]).
pub fn keyed_code(base: &Config, objects: &[String], seed: u64) -> Result<String> {
    use crate::bench::units::{COLLECT_CODE, EVAL_CODE, LEARN_CODE, SIM_CODE};
    let mut patterns: Vec<String> =
        [SIM_CODE, COLLECT_CODE, LEARN_CODE, EVAL_CODE].concat().iter().map(|s| s.to_string()).collect();
    patterns.extend(["src/bench/reaching.rs", "src/tasks/reach.rs"].map(String::from));
    patterns.extend(METHODS.iter().flat_map(|m| m.spec().code.iter().map(|s| s.to_string())));
    let mut text = Code::built().fingerprint(&patterns);
    for name in objects {
        let setup = ReachSetup::new(ReachObject::named(name)?, &base.world(), crate::seeds::bottleneck(seed, name))?;
        text.push_str(&format!(" {name}:{}", crate::tasks::setup::Setup::fingerprint(&setup)));
    }
    Ok(crate::hash::sha256_hex(text.as_bytes())[..16].to_string())
}

/// Runs the selected factors, level by level (each level's units reused from `cache` when
/// they are there).
pub fn run(base: &Config, opts: &AblationOptions, cache: &Cache, hooks: &Hooks) -> Result<Vec<FactorRun>> {
    let all = factors(base, opts.full, opts.d_sizes.as_deref());
    for f in &opts.factors {
        if !FACTORS.contains(&f.as_str()) {
            return Err(Error::Invalid(format!("unknown ablation factor '{f}'; use any of {}", FACTORS.join(", "))));
        }
    }
    if opts.objects.is_empty() {
        return Err(Error::Invalid("an ablation needs at least one reaching object (--objects)".into()));
    }
    for l in all.iter().flat_map(|f| &f.levels) {
        l.cfg
            .validate()
            .map_err(|m| Error::Config { source_name: format!("ablation level '{}'", l.label), message: m })?;
    }
    // Every chosen level's datasets must fit this machine, checked before the first level runs
    // (each level's run checks its own again, but only when its turn comes).
    let chosen: Vec<Factor> = all.into_iter().filter(|f| opts.factors.iter().any(|n| n == f.name)).collect();
    let available = crate::bench::plan::available_memory();
    for f in &chosen {
        for l in &f.levels {
            crate::bench::plan::Workload::estimate(&l.cfg, opts.objects.len(), opts.seeds.0.len(), 1, opts.poses, 1)
                .check(available)
                .map_err(|e| {
                    let fix = if f.name == "d-size" { " (here: lower or drop that size in --d-sizes)" } else { "" };
                    Error::Invalid(format!("ablation level '{}': {e}{fix}", l.label))
                })?;
        }
    }
    let code = keyed_code(base, &opts.objects, opts.seed)?;
    let mut out = Vec::new();
    for factor in chosen {
        let mut levels = Vec::new();
        for level in &factor.levels {
            (hooks.stage)(&format!("ablation {}: {}", factor.name, level.label));
            let before = cache.events().len();
            let ro = ReachingOptions {
                objects: opts.objects.clone(),
                object_files: vec![],
                poses: opts.poses,
                seed: opts.seed,
                seeds: opts.seeds.clone(),
                methods: METHODS.to_vec(),
                mc_samples: level.mc_samples,
                shard: None,
                pose_range: opts.pose_range,
            };
            let run = reaching::run(&level.cfg, &ro, cache, hooks)?
                .ok_or_else(|| Error::Invalid("an ablation level ran as a shard".into()))?;
            let mut hs = Vec::new();
            if matches!(factor.name, "e-size" | "input") {
                let code = Code::built();
                for name in &opts.objects {
                    let setup = ReachSetup::new(
                        ReachObject::named(name)?,
                        &level.cfg.world(),
                        crate::seeds::bottleneck(opts.seed, name),
                    )?;
                    for &s in &opts.seeds.0 {
                        let (f, fu, _) = network(cache, code, &setup, &level.cfg, "f", s, hooks)?;
                        let (g, gu, _) = network(cache, code, &setup, &level.cfg, "g", s, hooks)?;
                        hs.push((name.clone(), s, at_h(cache, code, &setup, &level.cfg, s, (&f, &fu), (&g, &gu))?));
                    }
                }
            }
            let cold_s = cold_cost(cache, &cache.events()[before..]);
            levels.push(LevelRun { level: level.clone(), run, at_h: hs, cold_s });
        }
        out.push(FactorRun { factor, levels, code: code.clone() });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_factor_changes_one_setting_and_holds_the_base_level() {
        let base = Config::default();
        let fs = factors(&base, false, None);
        assert_eq!(fs.iter().map(|f| f.name).collect::<Vec<_>>(), FACTORS.to_vec());
        for f in &fs {
            let b = &f.levels[f.base];
            assert!(b.cfg == base && b.mc_samples == 50, "{}: the base level is not the base configuration", f.name);
            for l in &f.levels {
                assert!(l.cfg.validate().is_ok(), "{}: {}", f.name, l.label);
            }
        }
        let d = &fs[0];
        assert!(fs[1].levels[fs[1].base].label.starts_with("smoothed"), "the default schedule is the smoothed one");
        let sizes: Vec<usize> = d.levels.iter().map(|l| l.cfg.collect.trajectories_d).collect();
        assert_eq!(sizes, vec![10, 25, 50, 100]);
        assert!(factors(&base, true, None)[0].levels.iter().any(|l| l.cfg.collect.trajectories_d == 200));
        // Given sizes replace the default ones, sorted, each once, with the base's among them.
        let given = factors(&base, true, Some(&[200, 10, 200]));
        let sizes: Vec<usize> = given[0].levels.iter().map(|l| l.cfg.collect.trajectories_d).collect();
        assert_eq!(sizes, vec![10, 50, 200]);
        assert_eq!(given[0].levels[given[0].base].cfg, base);
        // The other factors keep --full's levels.
        assert_eq!(
            given[1..].iter().map(|f| f.levels.len()).collect::<Vec<_>>(),
            factors(&base, true, None)[1..].iter().map(|f| f.levels.len()).collect::<Vec<_>>()
        );
        // Only D's size differs between D-size levels.
        let mut a = d.levels[0].cfg.clone();
        a.collect.trajectories_d = base.collect.trajectories_d;
        assert_eq!(a, base);
    }
}
