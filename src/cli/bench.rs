//! `bench reaching`, `bench imitation` and `merge`: progress bars, the cache, shards, stage
//! timings, result files.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

use crate::bench::plan::Shard;
use crate::bench::reaching::{self, ReachingOptions};
use crate::bench::Hooks;
use crate::cache::{Cache, Policy};
use crate::cli::LearnArgs;
use crate::config::Config;
use crate::estimate::Method;
use crate::report::Provenance;
use crate::tasks::poses::PoseRange;

/// Options of `bench reaching`.
#[derive(Debug, clap::Args)]
pub struct ReachingArgs {
    /// Comma-separated reaching objects (default: all seven; see `c2f list`).
    #[arg(long, value_delimiter = ',')]
    pub objects: Option<Vec<String>>,
    /// A user's own object: an MJCF file with one mocap body named `object` (see README). May be
    /// repeated; with no --objects, only these are run.
    #[arg(long = "object", value_name = "PATH.xml")]
    pub object_files: Vec<PathBuf>,
    /// Test poses per object (the paper: 5; --thorough: 25; at most 10000).
    #[arg(long, value_parser = super::poses_count)]
    pub poses: Option<usize>,
    /// The thorough preset and where test poses are drawn.
    #[command(flatten)]
    pub draw: PoseArgs,
    /// Comma-separated methods (default: all eleven), e.g. `oracle,filtering-prior`.
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Output directory of reaching.{md,csv,tex,json,png}.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Seeds, trajectories, --quick (here also at most 2 poses), cache and shard.
    #[command(flatten)]
    pub common: LearnArgs,
    /// Run only shard i of n (1-based) of the units into the cache and write no tables; `c2f
    /// merge reaching` with the same options writes them once every shard is done.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<Shard>,
}

fn style() -> ProgressStyle {
    ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// Plain progress lines for logs (Slurm, CI, `nohup`): one per stage and one each time the
/// stage's work passes another tenth, with done/total, elapsed time and ETA.
struct Lines {
    t0: Instant,
    state: std::sync::Mutex<(String, Instant, usize)>,
}

impl Lines {
    fn new() -> Lines {
        Lines { t0: Instant::now(), state: std::sync::Mutex::new((String::new(), Instant::now(), usize::MAX)) }
    }

    fn stage(&self, s: &str) {
        if let Ok(mut st) = self.state.lock() {
            *st = (s.to_string(), Instant::now(), usize::MAX);
        }
        eprintln!("[{:>6.0} s] {s}", self.t0.elapsed().as_secs_f64());
    }

    fn work(&self, what: &str, done: usize, total: usize) {
        let Ok(mut st) = self.state.lock() else { return };
        let tenth = (done * 10).checked_div(total).unwrap_or(10);
        if tenth == st.2 {
            return;
        }
        st.2 = tenth;
        let el = st.1.elapsed().as_secs_f64();
        let eta = if done > 0 { el * (total.saturating_sub(done)) as f64 / done as f64 } else { f64::NAN };
        eprintln!(
            "[{:>6.0} s] {}: {what} {done}/{total} ({}%), {el:.0} s so far, eta {eta:.0} s",
            self.t0.elapsed().as_secs_f64(),
            st.0,
            100 * done / total.max(1)
        );
    }
}

/// Runs `f` with progress: bars on a terminal, plain lines ([`Lines`]) otherwise.
fn with_bars<R>(f: impl FnOnce(&Hooks) -> R) -> anyhow::Result<R> {
    use std::io::IsTerminal;
    // Every progress report beats the stall watchdog (`super::watchdog`).
    let dog = super::watchdog::Watchdog::start(super::watchdog::limit()?);
    if !std::io::stderr().is_terminal() {
        let lines = Lines::new();
        let hooks = Hooks {
            stage: &|s: &str| {
                dog.beat(Some(s));
                lines.stage(s)
            },
            episode: &|d, n| {
                dog.beat(None);
                lines.work("episodes", d, n)
            },
            collect: &|k, n| {
                dog.beat(None);
                lines.work("trajectories", k, n)
            },
            epoch: &|e, m, _, _| {
                dog.beat(None);
                lines.work("epochs", e, m)
            },
        };
        return Ok(f(&hooks));
    }
    let mp = MultiProgress::new();
    let stage = mp.add(ProgressBar::new_spinner());
    let work = mp.add(ProgressBar::new(0));
    work.set_style(style());
    let hooks = Hooks {
        stage: &|s: &str| {
            dog.beat(Some(s));
            stage.set_message(s.to_string());
            stage.tick();
            work.set_position(0);
        },
        episode: &|d, n| {
            dog.beat(None);
            work.set_length(n as u64);
            work.set_message("episodes");
            work.set_position(d as u64);
        },
        collect: &|k, n| {
            dog.beat(None);
            work.set_length(n as u64);
            work.set_message("trajectories");
            work.set_position(k as u64);
        },
        epoch: &|e, m, tl, vl| {
            dog.beat(None);
            work.set_length(m as u64);
            work.set_message(format!("epochs (loss {tl:.3}/{vl:.3})"));
            work.set_position(e as u64);
        },
    };
    let r = f(&hooks);
    stage.finish_and_clear();
    work.finish_and_clear();
    Ok(r)
}

/// The run's cache: building what it lacks, or (`merge`) requiring every unit. Checks, before
/// any work, that the cache (when it may be written) and `out` (when tables will be written) are
/// writable directories.
fn open_cache(dir: PathBuf, out: &std::path::Path, merge: bool, shard: Option<Shard>) -> anyhow::Result<Cache> {
    if merge && shard.is_some() {
        anyhow::bail!("`merge` writes the tables from every shard's units; drop --shard");
    }
    if shard.is_none() {
        crate::files::ensure_writable_dir(out, "--out")?;
    }
    if !merge {
        crate::cache::ensure_writable(&dir)?;
    }
    let policy = if merge { Policy::Require } else { Policy::Build };
    let cache = Cache::new(dir).with_policy(policy).with_notify(Box::new(|m| eprintln!("{m}")));
    if !merge {
        let (n, bytes) = cache.sweep_leftovers();
        if n > 0 {
            eprintln!(
                "cache: removed {n} leftover temporaries of killed runs ({:.1} MB) from {}",
                bytes as f64 / 1e6,
                cache.root().display()
            );
        }
    }
    Ok(cache)
}

/// The provenance of a finished run; `p` was taken when it started (the source's commit then: a
/// long run in a checkout that moves on still names the code it ran).
fn provenance(mut p: Provenance, stages: &[(String, f64)], t0: Instant, cache: &Cache) -> Provenance {
    p.stages = stages.to_vec();
    p.wall_time_s = t0.elapsed().as_secs_f64();
    (p.units_reused, p.units_built) = cache.counts();
    p.build_s = crate::bench::cold_seconds(cache, &cache.events());
    p
}

fn shard_done(shard: Shard, cache: &Cache, bench: &str) {
    let (reused, built) = cache.counts();
    println!(
        "shard {shard}: {built} units built, {reused} read from {}; when every shard is done, `c2f merge {bench}` with \
         the same options writes the tables",
        cache.root().display()
    );
}

/// Prints a finished run's findings, stage times and cache counts.
fn summary(p: &Provenance, findings: &[crate::report::Finding]) {
    for f in findings {
        println!("{}: {} — {}", p.verdict(f), f.claim, f.evidence);
    }
    let st: Vec<String> = p.stages.iter().map(|(s, t)| format!("{s} {t:.1} s")).collect();
    println!(
        "stages: {}; total {:.1} s; cache units: {} reused, {} built",
        st.join(", "),
        p.wall_time_s,
        p.units_reused,
        p.units_built
    );
}

/// `c2f bench ablation`'s options.
#[derive(Debug, clap::Args)]
pub struct AblationArgs {
    /// Comma-separated factors (default: all): d-size, schedule, budget, width, jitter, mc-k,
    /// e-size, input, d-start, realism.
    #[arg(long, value_delimiter = ',')]
    pub factors: Option<Vec<String>>,
    /// Comma-separated reaching objects (default: mug, kettle: the default run fits about an hour
    /// on 2 cores).
    #[arg(long, value_delimiter = ',')]
    pub objects: Option<Vec<String>>,
    /// Test poses per object (at most 10000).
    #[arg(long, default_value_t = 10, value_parser = super::poses_count)]
    pub poses: usize,
    /// Also the costly levels (200 and 400 D trajectories, twice the epochs, 200 E trajectories).
    #[arg(long)]
    pub full: bool,
    /// Comma-separated sizes of D for the d-size factor, in place of its default levels (the
    /// base's 50 is always among them), e.g. `--d-sizes 100,200`: a data curve's levels chosen
    /// one by one, each reused from the cache by later runs.
    #[arg(long, value_delimiter = ',', value_name = "N,N,...")]
    pub d_sizes: Option<Vec<usize>>,
    /// Which reading of the test poses: `inside` (the default) or `centre`.
    #[arg(long, default_value = "inside", value_name = "inside|centre")]
    pub pose_range: crate::tasks::poses::PoseRange,
    /// Output directory of ablations.{md,csv,json,png}.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Seeds, trajectories, --quick and cache.
    #[command(flatten)]
    pub common: LearnArgs,
}

/// `c2f bench ablation`.
pub fn ablation(mut cfg: Config, a: &AblationArgs) -> anyhow::Result<()> {
    use crate::bench::ablation::{self, AblationOptions, FACTORS};
    let t0 = Instant::now();
    let cache = open_cache(a.common.apply(&mut cfg)?, &a.out, false, None)?;
    let seeds = a.common.seeds()?;
    if a.poses == 0 {
        anyhow::bail!("--poses must be at least 1");
    }
    let mut started = Provenance::new(&cfg, a.common.seed, &seeds.0);
    started.smoke = a.common.quick;
    let objects = a.objects.clone().unwrap_or_else(|| vec!["mug".into(), "kettle".into()]);
    let factors: Vec<String> = a.factors.clone().unwrap_or_else(|| FACTORS.iter().map(|s| s.to_string()).collect());
    if let Some(d) = &a.d_sizes {
        if !factors.iter().any(|f| f == "d-size") {
            anyhow::bail!(
                "--d-sizes sets the d-size factor's levels, but --factors ({}) does not run d-size: add d-size to \
                 --factors or drop --d-sizes",
                factors.join(",")
            );
        }
        if let Some(n) = d.iter().find(|&&n| n == 0 || n > super::MAX_TRAJECTORIES) {
            anyhow::bail!(
                "--d-sizes: {n} trajectories is out of range; each size must be 1 to {}",
                super::MAX_TRAJECTORIES
            );
        }
    }
    let opts = AblationOptions {
        objects: objects.clone(),
        poses: if a.common.quick { a.poses.min(2) } else { a.poses },
        seed: a.common.seed,
        seeds: seeds.clone(),
        factors,
        full: a.full,
        d_sizes: a.d_sizes.clone(),
        pose_range: a.pose_range,
    };
    let runs = with_bars(|hooks| ablation::run(&cfg, &opts, &cache, hooks))??;
    let stages: Vec<(String, f64)> = vec![(
        "collect + train + evaluate".into(),
        runs.iter().flat_map(|f| &f.levels).flat_map(|l| l.run.stages.iter().map(|(_, t)| t)).sum(),
    )];
    let prov = provenance(started, &stages, t0, &cache);
    let r = crate::report::ablation::report(&runs, &objects, opts.poses, &seeds.0, prov);
    crate::report::ablation::write(&r, &a.out, "ablations")?;
    for f in &r.factors {
        println!("{}:", f.name);
        for l in &f.levels {
            let fp = &l.methods[1];
            println!("  {:48} Filtering (Prior) {:6.1} mm {:5.1}°", l.label, fp.pos_mm.mean, fp.ori_deg.mean);
        }
    }
    summary(&r.provenance, &r.findings);
    println!("wrote {}/ablations.{{md,csv,json,png}}", a.out.display());
    Ok(())
}

/// The options both table benches share: the thorough preset and the test poses' range.
#[derive(Debug, clap::Args)]
pub struct PoseArgs {
    /// The thorough preset: 5 training seeds (unless --seeds) and 100 poses per task / 25 per
    /// object (unless --poses), written as imitation-thorough.* / reaching-thorough.* beside the
    /// paper-protocol defaults.
    #[arg(long, conflicts_with = "quick")]
    pub thorough: bool,
    /// Which reading of the paper's test poses: `inside` (the whole object inside the task space,
    /// the default) or `centre` (the object's centre anywhere in it); a non-default reading
    /// writes `STEM-centre.*`.
    #[arg(long, default_value = "inside", value_name = "inside|centre")]
    pub pose_range: PoseRange,
}

/// The seeds, poses and output stem of a bench: the paper's protocol (`default_poses.0` poses,
/// `--seed` alone), or with `--thorough` 5 seeds and `default_poses.1` poses into
/// `STEM-thorough.*`; explicit `--seeds` / `--poses` win.
fn preset(
    common: &LearnArgs,
    thorough: bool,
    poses: Option<usize>,
    default_poses: (usize, usize),
    stem: &str,
) -> anyhow::Result<(crate::bench::plan::Seeds, usize, String)> {
    let seeds = match (&common.seeds, thorough) {
        (None, true) => crate::bench::plan::Seeds::parse("5", common.seed)?,
        _ => common.seeds()?,
    };
    let poses = poses.unwrap_or(if thorough { default_poses.1 } else { default_poses.0 });
    let stem = if thorough { format!("{stem}-thorough") } else { stem.to_string() };
    Ok((seeds, poses, stem))
}

/// `c2f bench reaching` (`merge`: from a cache the shards filled).
pub fn reaching(mut cfg: Config, a: &ReachingArgs, merge: bool) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let cache = open_cache(a.common.apply(&mut cfg)?, &a.out, merge, a.shard)?;
    let (seeds, poses, stem) = preset(&a.common, a.draw.thorough, a.poses, (5, 25), "reaching")?;
    let stem = format!("{stem}{}", a.draw.pose_range.stem_suffix());
    let mut started = Provenance::new(&cfg, a.common.seed, &seeds.0);
    started.smoke = a.common.quick;
    let poses = if a.common.quick { poses.min(2) } else { poses };
    let objects = match (&a.objects, a.object_files.is_empty()) {
        (Some(o), _) => o.clone(),
        (None, true) => crate::tasks::reach::OBJECTS.iter().map(|s| s.to_string()).collect(),
        (None, false) => vec![],
    };
    let methods = match &a.methods {
        Some(m) => m.iter().map(|n| Method::from_name(n)).collect::<Result<Vec<_>, _>>()?,
        None => Method::all(),
    };
    if let Some(dup) = methods.iter().enumerate().find(|(i, m)| methods[..*i].contains(m)).map(|(_, m)| m) {
        anyhow::bail!("--methods lists {} ({}) twice; give each method once", dup.name(), dup.slug());
    }
    let opts = ReachingOptions {
        objects,
        object_files: a.object_files.clone(),
        poses,
        seed: a.common.seed,
        seeds,
        methods,
        mc_samples: 50,
        shard: a.shard,
        pose_range: a.draw.pose_range,
    };
    let run = with_bars(|hooks| reaching::run(&cfg, &opts, &cache, hooks))??;
    let Some(run) = run else {
        shard_done(a.shard.unwrap_or(Shard { index: 1, count: 1 }), &cache, "reaching");
        return Ok(());
    };
    let prov = provenance(started, &run.stages, t0, &cache);
    let r = crate::report::reaching::report(&run, prov)?;
    crate::report::BenchReport::write(&r, &a.out, &stem)?;
    println!("{:24} {:>9} {:>9} {:>9} {:>9}", "method", "pos mm", "ori °", "paper mm", "paper °");
    for m in &r.methods {
        let p = r.paper.iter().find(|p| p.name == m.name);
        println!(
            "{:24} {:9.1} {:9.1} {:>9} {:>9}",
            m.name,
            m.pos_mm.mean,
            m.ori_deg.mean,
            p.map(|p| format!("{:.1}", p.pos_mm.mean)).unwrap_or_default(),
            p.map(|p| format!("{:.1}", p.ori_deg.mean)).unwrap_or_default()
        );
    }
    summary(&r.provenance, &r.findings);
    println!("wrote {}/{stem}.{{md,csv,tex,json,png}}", a.out.display());
    Ok(())
}

/// Options of `bench imitation`.
#[derive(Debug, clap::Args)]
pub struct ImitationArgs {
    /// Comma-separated tasks (default: all eight).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Option<Vec<String>>,
    /// Object poses per task (the paper: 20; --thorough: 100; at most 10000).
    #[arg(long, value_parser = super::poses_count)]
    pub poses: Option<usize>,
    /// The thorough preset and where test poses are drawn.
    #[command(flatten)]
    pub draw: PoseArgs,
    /// Output directory of imitation.{md,csv,tex,json,png}.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Write a video (animated GIF: third-person and wrist views, ~10 fps) and a PNG strip (the
    /// key moments) per episode here, as TASK/METHOD-sSEED-pPOSE.{gif,png}, with an index.md.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Comma-separated rows (default: the paper's five, then two per method of our own): vs,
    /// vs-corr, filtering, filtering-corr, oracle, or any method's slug, with `-corr` for its row
    /// with g's correction (e.g. `filtering-height-corr`).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Directory of the demo files (default: assets/demos).
    #[arg(long)]
    pub demos: Option<PathBuf>,
    /// Seeds, trajectories, --quick (here also at most 3 poses) and cache.
    #[command(flatten)]
    pub common: LearnArgs,
    /// Run only shard i of n (1-based) of the units into the cache and write no tables; `c2f
    /// merge imitation` with the same options writes them once every shard is done.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<Shard>,
}

/// `c2f bench imitation` (`merge`: from a cache the shards filled).
pub fn imitation(mut cfg: Config, a: &ImitationArgs, merge: bool) -> anyhow::Result<()> {
    use crate::bench::imitation::{self, ImitationOptions};
    let t0 = Instant::now();
    let cache = open_cache(a.common.apply(&mut cfg)?, &a.out, merge, a.shard)?;
    // --record is written after collection and training: probe it before any of that.
    if let Some(dir) = &a.record {
        crate::files::ensure_writable_dir(dir, "--record")?;
    }
    let (seeds, poses, stem) = preset(&a.common, a.draw.thorough, a.poses, (20, 100), "imitation")?;
    let stem = format!("{stem}{}", a.draw.pose_range.stem_suffix());
    let mut started = Provenance::new(&cfg, a.common.seed, &seeds.0);
    started.smoke = a.common.quick;
    let poses = if a.common.quick { poses.min(3) } else { poses };
    let opts = ImitationOptions {
        tasks: a.tasks.clone().unwrap_or_else(crate::tasks::names),
        poses,
        seed: a.common.seed,
        seeds,
        methods: match &a.methods {
            Some(m) => {
                let rows = m.iter().map(|n| imitation::ImMethod::from_name(n)).collect::<crate::Result<Vec<_>>>()?;
                if let Some(d) = rows.iter().enumerate().find(|(i, r)| rows[..*i].contains(r)).map(|(_, r)| r) {
                    anyhow::bail!("--methods lists {} ({}) twice; give each row once", d.name(), d.slug());
                }
                rows
            }
            None => vec![],
        },
        demos: a.demos.clone().unwrap_or_else(super::tasks::default_demo_dir),
        record: a.record.clone(),
        shard: a.shard,
        pose_range: a.draw.pose_range,
    };
    let run = with_bars(|hooks| imitation::run(&cfg, &opts, &cache, hooks))??;
    let Some(run) = run else {
        shard_done(a.shard.unwrap_or(Shard { index: 1, count: 1 }), &cache, "imitation");
        return Ok(());
    };
    let prov = provenance(started, &run.stages, t0, &cache);
    if let Some(dir) = &a.record {
        let index = dir.join("index.md");
        crate::files::write_atomic(&index, crate::report::imitation::record_index(&run, &prov).as_bytes())?;
        println!("wrote {} (a video and a strip per episode)", index.display());
    }
    let r = crate::report::imitation::report(&run, prov)?;
    crate::report::BenchReport::write(&r, &a.out, &stem)?;
    print!("{:30}", "method");
    for t in &r.tasks {
        print!(" {:>11}", t);
    }
    println!(" {:>6}", "avg");
    for m in &r.methods {
        print!("{:30}", m.name);
        for t in &r.tasks {
            print!(" {:>11.0}", m.success_pct[t]);
        }
        println!(" {:>6.1}", m.average);
    }
    summary(&r.provenance, &r.findings);
    println!("wrote {}/{stem}.{{md,csv,tex,json,png}}", a.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(seeds: Option<&str>) -> LearnArgs {
        LearnArgs { seed: 3, seeds: seeds.map(String::from), trajectories: None, quick: false, cache: None }
    }

    #[test]
    fn the_thorough_preset_gives_five_seeds_more_poses_and_its_own_files() {
        let (s, p, stem) = preset(&args(None), false, None, (20, 100), "imitation").unwrap();
        assert_eq!((s.0, p, stem.as_str()), (vec![3], 20, "imitation"));
        let (s, p, stem) = preset(&args(None), true, None, (20, 100), "imitation").unwrap();
        assert_eq!((s.0, p, stem.as_str()), (vec![3, 4, 5, 6, 7], 100, "imitation-thorough"));
        // Explicit --seeds and --poses win over the preset.
        let (s, p, _) = preset(&args(Some("0,1,2")), true, Some(40), (5, 25), "reaching").unwrap();
        assert_eq!((s.0, p), (vec![0, 1, 2], 40));
    }
}
