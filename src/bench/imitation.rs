//! `bench imitation`: the paper's imitation experiment (§IV-C, Table II) in simulation.
//!
//! Per task: the stored demo defines the bottleneck, R and U; D and E are collected around the
//! task's object at its training pose (the tool in the hand), f is trained on D and g on E (all
//! cached). Then, for 20 seeded object poses (the same for every method), each method runs
//! Algorithm 2: the approach from 50 cm above the task-space centre with f and its estimator
//! while above h; for "+ Correction" one prediction of g at h and a move to it; then rotate by R,
//! replay U open loop, settle, and judge with the task's success check. An Oracle row (approach
//! to the true bottleneck) gives the ceiling the simulation allows.
//!
//! Every finished episode is written to the cache at once, so an interrupted run resumes where it
//! stopped and produces the same table.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bench::approach::{approach, correct, ApproachOptions, Predictor};
use crate::bench::reaching::Finding;
use crate::bench::report::{csv_field, write_atomic, Provenance};
use crate::bench::Hooks;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::{wilson95, Estimator, Filtering, Oracle, Pose2, Sigma3, Uncertainty, VisualServoing};
use crate::learn::collect::{load_or_collect, Setup};
use crate::learn::dataset::{sha256_hex, Kind};
use crate::learn::task_setup::TaskSetup;
use crate::learn::train::{load_or_train, Trained};
use crate::sim::pose::{reach_error, vertical, xyz_yaw, yaw_of};
use crate::sim::{Camera, Image, World};
use crate::tasks::demo::Demo;
use crate::tasks::env::{ObjectPose, TaskEnv};
use crate::tasks::episode::{finish_episode, sample_object_poses, EpisodeOptions};

/// The methods of Table II, plus the Oracle row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ImMethod {
    /// f on the current image only.
    VisualServoing,
    /// Visual Servoing, then the last-inch correction with g.
    VisualServoingCorrection,
    /// Filtering (Prior).
    Filtering,
    /// Filtering (Prior), then the last-inch correction with g.
    FilteringCorrection,
    /// The true bottleneck (the ceiling the simulation allows).
    Oracle,
}

impl ImMethod {
    /// All five, in table order.
    pub const ALL: [ImMethod; 5] = [
        ImMethod::VisualServoing,
        ImMethod::VisualServoingCorrection,
        ImMethod::Filtering,
        ImMethod::FilteringCorrection,
        ImMethod::Oracle,
    ];

    /// Name as in Table II.
    pub fn name(self) -> &'static str {
        match self {
            ImMethod::VisualServoing => "Visual Servoing",
            ImMethod::VisualServoingCorrection => "Visual Servoing + Correction",
            ImMethod::Filtering => "Filtering",
            ImMethod::FilteringCorrection => "Filtering + Correction",
            ImMethod::Oracle => "Oracle",
        }
    }

    /// File-name form.
    pub fn slug(self) -> &'static str {
        match self {
            ImMethod::VisualServoing => "vs",
            ImMethod::VisualServoingCorrection => "vs-corr",
            ImMethod::Filtering => "filtering",
            ImMethod::FilteringCorrection => "filtering-corr",
            ImMethod::Oracle => "oracle",
        }
    }

    fn corrected(self) -> bool {
        matches!(self, ImMethod::VisualServoingCorrection | ImMethod::FilteringCorrection)
    }

    fn estimator(self, prior: Sigma3, truth: Pose2) -> Box<dyn Estimator + Send> {
        match self {
            ImMethod::VisualServoing | ImMethod::VisualServoingCorrection => Box::new(VisualServoing::new()),
            ImMethod::Filtering | ImMethod::FilteringCorrection => Box::new(Filtering::new(Uncertainty::Prior, prior)),
            ImMethod::Oracle => Box::new(Oracle::new(truth)),
        }
    }
}

/// The paper's Table II (% success over 20 poses): bottle, plate, screwdriver, lid, hammer,
/// scoop, knife, plug.
pub const PAPER: [(&str, [f64; 8]); 4] = [
    ("Visual Servoing", [65.0, 25.0, 20.0, 65.0, 35.0, 55.0, 15.0, 5.0]),
    ("Visual Servoing + Correction", [100.0, 95.0, 70.0, 100.0, 40.0, 95.0, 10.0, 10.0]),
    ("Filtering", [85.0, 25.0, 10.0, 85.0, 50.0, 90.0, 0.0, 10.0]),
    ("Filtering + Correction", [100.0, 80.0, 60.0, 100.0, 65.0, 100.0, 10.0, 45.0]),
];
/// The paper's task order (Table II columns).
pub const PAPER_TASKS: [&str; 8] = ["bottle", "plate", "screwdriver", "lid", "hammer", "scoop", "knife", "plug"];

/// Options of the imitation bench.
#[derive(Debug, Clone)]
pub struct ImitationOptions {
    /// Tasks to run (default: all eight).
    pub tasks: Vec<String>,
    /// Object poses per task (the paper: 20).
    pub poses: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Methods to run (default: all five rows).
    pub methods: Vec<ImMethod>,
    /// Output directory.
    pub out: PathBuf,
    /// Cache directory (datasets, networks, finished episodes).
    pub cache: PathBuf,
    /// Directory of the demo files (default: assets/demos).
    pub demos: PathBuf,
    /// If set, a PNG strip per episode (third-person + wrist views at the key moments) goes here.
    pub record: Option<PathBuf>,
}

/// One rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Task name.
    pub task: String,
    /// Method name.
    pub method: String,
    /// Object pose index.
    pub pose: usize,
    /// Object pose (x m, y m, yaw rad).
    pub object: [f64; 3],
    /// True bottleneck (x, y, z m, yaw rad).
    pub bottleneck: [f64; 4],
    /// The tcp where the interaction started (x, y, z, yaw).
    pub start: [f64; 4],
    /// Bottleneck error at the end of the approach (after the correction, if any): 3-D, mm.
    pub error_mm: f64,
    /// Its horizontal part, mm.
    pub error_h_mm: f64,
    /// Yaw error, degrees.
    pub error_deg: f64,
    /// The task's success check held.
    pub success: bool,
    /// Why it failed (or why the approach failed).
    pub reason: Option<String>,
    /// Success-check measurements on the final state.
    pub metrics: Vec<(String, f64)>,
    /// Control steps of the approach.
    pub approach_steps: usize,
}

/// One method's row of Table II.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodRow {
    /// Name.
    pub name: String,
    /// % success per task.
    pub success_pct: std::collections::BTreeMap<String, f64>,
    /// 95 % Wilson interval per task, in %.
    pub wilson95_pct: std::collections::BTreeMap<String, (f64, f64)>,
    /// Mean over tasks.
    pub average: f64,
}

/// The whole result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ImitationReport {
    /// Where it came from.
    pub provenance: Provenance,
    /// Tasks, in order.
    pub tasks: Vec<String>,
    /// Object poses per task.
    pub poses_per_task: usize,
    /// Simulated rows.
    pub methods: Vec<MethodRow>,
    /// The paper's rows.
    pub paper: Vec<MethodRow>,
    /// The paper's findings, checked.
    pub findings: Vec<Finding>,
    /// Validation errors of f and g per task: (task, f [x mm, y mm, yaw °], g [...]).
    pub networks: Vec<(String, [f64; 3], [f64; 3])>,
    /// Episodes resumed from the cache (not rerun).
    pub resumed: usize,
    /// Every rollout.
    pub episodes: Vec<Episode>,
}

struct Nets {
    f: Trained,
    g: Trained,
}

fn episode_key(setup: &TaskSetup, nets: &Nets, cfg: &Config, seed: u64) -> String {
    let v = serde_json::json!({
        "f": nets.f.info.key, "g": nets.g.info.key, "scene": setup.fingerprint(),
        "config": cfg, "seed": seed, "version": 1,
    });
    sha256_hex(v.to_string().as_bytes())[..16].to_string()
}

fn episode_path(cache: &Path, task: &str, key: &str, m: ImMethod, pose: usize) -> PathBuf {
    cache.join("episodes").join(task).join(key).join(format!("{}-{pose:03}.json", m.slug()))
}

/// Runs the bench and writes the result files.
pub fn run(cfg: &Config, opts: &ImitationOptions, hooks: &Hooks) -> Result<ImitationReport> {
    let t0 = Instant::now();
    if opts.poses == 0 {
        return Err(Error::Invalid("--poses must be at least 1".into()));
    }
    let tasks: Vec<&'static dyn crate::tasks::Task> =
        opts.tasks.iter().map(|n| crate::tasks::find(n)).collect::<Result<_>>()?;
    let methods = if opts.methods.is_empty() { ImMethod::ALL.to_vec() } else { opts.methods.clone() };
    let mut prov = Provenance::new(cfg, opts.seed);
    let (mut t_collect, mut t_train, mut t_eval) = (0.0, 0.0, 0.0);
    let mut episodes = Vec::new();
    let mut networks = Vec::new();
    let mut resumed = 0;
    for task in &tasks {
        let name = task.name();
        let demo_path = opts.demos.join(format!("{name}.yaml"));
        let demo = Demo::load(&demo_path, Some(name), cfg)?;
        let setup = TaskSetup::new(*task, demo.clone(), &demo_path);
        (hooks.stage)(&format!("{name}: datasets D and E"));
        let t = Instant::now();
        let (d, _) = load_or_collect(&setup, cfg, Kind::D, opts.seed, &opts.cache, hooks.collect)?;
        let (e, _) = load_or_collect(&setup, cfg, Kind::E, opts.seed, &opts.cache, hooks.collect)?;
        t_collect += t.elapsed().as_secs_f64();
        let t = Instant::now();
        (hooks.stage)(&format!("{name}: training f"));
        let (f, _) = load_or_train(&d, &cfg.train, opts.seed, name, "f", &opts.cache, hooks.epoch)?;
        (hooks.stage)(&format!("{name}: training g"));
        let (g, _) = load_or_train(&e, &cfg.train, opts.seed, name, "g", &opts.cache, hooks.epoch)?;
        t_train += t.elapsed().as_secs_f64();
        let vv = |t: &Trained| [t.info.val.rms_x * 1e3, t.info.val.rms_y * 1e3, t.info.val.rms_yaw.to_degrees()];
        networks.push((name.to_string(), vv(&f), vv(&g)));
        let nets = Nets { f, g };
        let key = episode_key(&setup, &nets, cfg, opts.seed);
        let objects = sample_object_poses(*task, &cfg.task_space, opts.poses, opts.seed)?;
        let jobs: Vec<(usize, ImMethod)> = (0..opts.poses).flat_map(|p| methods.iter().map(move |&m| (p, m))).collect();
        (hooks.stage)(&format!("{name}: {} episodes", jobs.len()));
        let t = Instant::now();
        let done = AtomicUsize::new(0);
        let total = jobs.len();
        let reused = AtomicUsize::new(0);
        let results: Vec<Result<Episode>> = jobs
            .par_iter()
            .map_init(
                || None::<(TaskEnv, Camera, Option<Camera>)>,
                |state, &(p, m)| {
                    let path = episode_path(&opts.cache, name, &key, m, p);
                    if let Some(ep) = std::fs::read(&path).ok().and_then(|b| serde_json::from_slice::<Episode>(&b).ok())
                    {
                        reused.fetch_add(1, Ordering::Relaxed);
                        (hooks.episode)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                        return Ok(ep);
                    }
                    if state.is_none() {
                        let env = setup.env(cfg)?;
                        let cam = Camera::wrist(env.world.model(), &env.world.arm, cfg.camera.wrist_size)?;
                        let third = match opts.record {
                            Some(_) => Some(Camera::scene(env.world.model(), &env.world.arm, 320, 240)?),
                            None => None,
                        };
                        *state = Some((env, cam, third));
                    }
                    let Some((env, cam, third)) = state.as_mut() else { unreachable!() };
                    let ep = run_one(cfg, &setup, &nets, &objects[p], p, m, opts, env, cam, third.as_mut())?;
                    let bytes = serde_json::to_vec(&ep).map_err(|e| Error::Invalid(e.to_string()))?;
                    write_atomic(&path, &bytes)?;
                    (hooks.episode)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    Ok(ep)
                },
            )
            .collect();
        t_eval += t.elapsed().as_secs_f64();
        resumed += reused.load(Ordering::Relaxed);
        for r in results {
            episodes.push(r?);
        }
    }
    prov.stages = vec![("collect".into(), t_collect), ("train".into(), t_train), ("evaluate".into(), t_eval)];
    prov.wall_time_s = t0.elapsed().as_secs_f64();
    let names: Vec<String> = tasks.iter().map(|t| t.name().to_string()).collect();
    let rows: Vec<MethodRow> = methods.iter().map(|m| row(m.name(), &episodes, &names)).collect();
    let paper = PAPER
        .iter()
        .map(|(n, v)| {
            let success_pct = PAPER_TASKS.iter().zip(v).map(|(t, x)| (t.to_string(), *x)).collect();
            MethodRow {
                name: n.to_string(),
                success_pct,
                wilson95_pct: Default::default(),
                average: v.iter().sum::<f64>() / 8.0,
            }
        })
        .collect();
    let findings = findings(&rows);
    let report = ImitationReport {
        provenance: prov,
        tasks: names,
        poses_per_task: opts.poses,
        methods: rows,
        paper,
        findings,
        networks,
        resumed,
        episodes,
    };
    write(&report, &opts.out)?;
    Ok(report)
}

#[allow(clippy::too_many_arguments)]
fn run_one(
    cfg: &Config,
    setup: &TaskSetup,
    nets: &Nets,
    object: &ObjectPose,
    p: usize,
    m: ImMethod,
    opts: &ImitationOptions,
    env: &mut TaskEnv,
    cam: &mut Camera,
    mut third: Option<&mut Camera>,
) -> Result<Episode> {
    let demo = &setup.demo;
    let truth = demo.bottleneck(object);
    let tp = xyz_yaw(&truth);
    let ts = &cfg.task_space;
    let start = vertical(ts.center_x, ts.center_y, ts.start_height, yaw_of(&demo.bottleneck_in_robot.rotation));
    env.reset(object, &start, demo.initial_gripper())?;
    env.world.settle();
    let mut frames = Vec::new();
    let mut snap = |w: &mut World, cam: &mut Camera, third: &mut Option<&mut Camera>, label: &str| -> Result<()> {
        if let Some(t) = third.as_deref_mut() {
            frames.push((label.to_string(), t.render(&mut w.data)?, cam.render(&mut w.data)?));
        }
        Ok(())
    };
    snap(&mut env.world, cam, &mut third, "start")?;
    let v = nets.f.info.val;
    let prior = Sigma3::new(v.rms_x.max(1e-4), v.rms_y.max(1e-4), v.rms_yaw.max(1e-4));
    let mut est = m.estimator(prior, Pose2::new(tp[0], tp[1], tp[3]));
    let mut rng =
        ChaCha8Rng::seed_from_u64(crate::cli_seed(opts.seed, &format!("{}/{p}/{}", setup.task.name(), m.slug())));
    let f = Predictor { trained: &nets.f, mc_samples: 50 };
    let aopt = ApproachOptions {
        start,
        height: truth.translation.z,
        max_steps: (60.0 * cfg.sim.control_hz) as usize,
        bounds: ApproachOptions::bounds_around(ts, 0.1),
    };
    let a = approach(&mut env.world, cam, &f, est.as_mut(), &aopt, &mut rng)?;
    snap(&mut env.world, cam, &mut third, "approach")?;
    if m.corrected() {
        let g = Predictor { trained: &nets.g, mc_samples: 50 };
        correct(&mut env.world, cam, &g, truth.translation.z)?;
        snap(&mut env.world, cam, &mut third, "correction")?;
    }
    let reached = env.world.tcp_pose();
    let r = xyz_yaw(&reached);
    let (error_mm, error_h_mm, error_deg) = reach_error(&r, &tp);
    let outcome = finish_episode(env, demo, &EpisodeOptions::default());
    snap(&mut env.world, cam, &mut third, if outcome.success { "success" } else { "failure" })?;
    let mut reason = outcome.reason.clone();
    if a.timed_out {
        reason = Some(format!("approach did not reach h within {} steps; {}", a.steps, reason.unwrap_or_default()));
    }
    if let Some(dir) = &opts.record {
        save_strip(&dir.join(setup.task.name()).join(format!("{}-{p:03}.png", m.slug())), &frames)?;
    }
    Ok(Episode {
        task: setup.task.name().to_string(),
        method: m.name().to_string(),
        pose: p,
        object: [object.x, object.y, object.yaw],
        bottleneck: tp,
        start: r,
        error_mm,
        error_h_mm,
        error_deg,
        success: outcome.success,
        reason,
        metrics: outcome.metrics,
        approach_steps: a.steps,
    })
}

/// A PNG strip: one column per key moment, the third-person view above the wrist view.
fn save_strip(path: &Path, frames: &[(String, Image, Image)]) -> Result<()> {
    let Some((_, first_third, first_wrist)) = frames.first() else { return Ok(()) };
    let (w, h) = (first_third.width, first_third.height);
    let scale = (h / first_wrist.height).max(1);
    let wh = first_wrist.height * scale;
    let width = w * frames.len();
    let mut strip = Image { width, height: h + wh, rgb: vec![0; width * (h + wh) * 3] };
    let mut put = |x: usize, y: usize, px: &[u8]| {
        let k = (y * width + x) * 3;
        strip.rgb[k..k + 3].copy_from_slice(&px[..3]);
    };
    for (i, (_, third, wrist)) in frames.iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                let k = (y * w + x) * 3;
                put(i * w + x, y, &third.rgb[k..]);
            }
        }
        let ww = wrist.width;
        let off = w.saturating_sub(ww * scale) / 2;
        for y in 0..wh {
            for x in 0..(ww * scale).min(w) {
                let k = ((y / scale) * ww + x / scale) * 3;
                put(i * w + off + x, h + y, &wrist.rgb[k..]);
            }
        }
    }
    strip.save_png(path)
}

fn row(name: &str, episodes: &[Episode], tasks: &[String]) -> MethodRow {
    let mut success_pct = std::collections::BTreeMap::new();
    let mut wilson95_pct = std::collections::BTreeMap::new();
    let mut sum = 0.0;
    for t in tasks {
        let eps: Vec<&Episode> = episodes.iter().filter(|e| &e.task == t && e.method == name).collect();
        let k = eps.iter().filter(|e| e.success).count();
        let n = eps.len();
        let pct = if n > 0 { 100.0 * k as f64 / n as f64 } else { f64::NAN };
        let (lo, hi) = wilson95(k, n);
        success_pct.insert(t.clone(), pct);
        wilson95_pct.insert(t.clone(), (100.0 * lo, 100.0 * hi));
        sum += pct;
    }
    MethodRow { name: name.to_string(), success_pct, wilson95_pct, average: sum / tasks.len().max(1) as f64 }
}

/// The paper's Table II findings, decided on the averages over the tasks run.
pub fn findings(rows: &[MethodRow]) -> Vec<Finding> {
    let avg = |n: &str| rows.iter().find(|r| r.name == n).map(|r| r.average);
    let mut out = Vec::new();
    if let (Some(vs), Some(vsc), Some(fi), Some(fic)) =
        (avg("Visual Servoing"), avg("Visual Servoing + Correction"), avg("Filtering"), avg("Filtering + Correction"))
    {
        out.push(Finding {
            claim: "The last-inch correction raises success (with Visual Servoing and with Filtering)".into(),
            holds: vsc > vs && fic > fi,
            evidence: format!(
                "average success: Visual Servoing {vs:.1} % → + Correction {vsc:.1} %; Filtering {fi:.1} % → + Correction {fic:.1} % (paper: 35.6 → 65.0; 44.4 → 70.0)"
            ),
        });
        out.push(Finding {
            claim: "Filtering beats Visual Servoing (without and with the correction)".into(),
            holds: fi > vs && fic > vsc,
            evidence: format!(
                "average success: Filtering {fi:.1} % vs Visual Servoing {vs:.1} %; with correction {fic:.1} % vs {vsc:.1} % (paper: 44.4 vs 35.6; 70.0 vs 65.0)"
            ),
        });
        out.push(Finding {
            claim: "Filtering + Correction is the best method on average".into(),
            holds: fic >= vs.max(vsc).max(fi),
            evidence: format!(
                "averages: Filtering + Correction {fic:.1} %, Visual Servoing + Correction {vsc:.1} %, Filtering {fi:.1} %, Visual Servoing {vs:.1} % (paper: 70.0, 65.0, 44.4, 35.6)"
            ),
        });
    }
    out
}

fn pct(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.0}")
    }
}

/// Writes imitation.{md,csv,tex,json} and imitation.png into `out`.
pub fn write(r: &ImitationReport, out: &Path) -> Result<()> {
    let mut md = String::from("# Table II in simulation: imitation learning from a single demonstration\n\n");
    md.push_str(&r.provenance.markdown());
    md.push_str(&format!(
        "\n% success over {} object poses per task (the same poses for every method); 95 % Wilson interval in \
         brackets; *paper* rows: Johns, ICRA 2021, Table II (real robot, 20 poses). Oracle: the approach goes to the \
         true bottleneck (the ceiling of this simulation).\n\n",
        r.poses_per_task
    ));
    md.push_str(&format!("| Method | {} | Avg |\n", r.tasks.join(" | ")));
    md.push_str(&format!("| --- |{} ---: |\n", " ---: |".repeat(r.tasks.len())));
    for m in &r.methods {
        let cells: Vec<String> = r
            .tasks
            .iter()
            .map(|t| {
                let (lo, hi) = m.wilson95_pct.get(t).copied().unwrap_or((f64::NAN, f64::NAN));
                format!("{} [{}–{}]", pct(m.success_pct[t]), pct(lo), pct(hi))
            })
            .collect();
        md.push_str(&format!("| {} | {} | {:.1} |\n", m.name, cells.join(" | "), m.average));
        if let Some(p) = r.paper.iter().find(|p| p.name == m.name) {
            let cells: Vec<String> =
                r.tasks.iter().map(|t| p.success_pct.get(t).map(|v| pct(*v)).unwrap_or_else(|| "–".into())).collect();
            md.push_str(&format!("| *{} (paper)* | *{}* | *{:.1}* |\n", m.name, cells.join("* | *"), p.average));
        }
    }
    md.push_str("\n![success per task and method](imitation.png)\n\n## The paper's findings\n\n");
    for f in &r.findings {
        md.push_str(&format!(
            "- **{}** — {}: {}\n",
            if f.holds { "holds" } else { "does not hold" },
            f.claim,
            f.evidence
        ));
    }
    md.push_str("\n## Bottleneck error at the end of the approach (mean over poses)\n\n| Method | ");
    md.push_str(&r.tasks.join(" | "));
    md.push_str(" |\n| --- |");
    md.push_str(&" ---: |".repeat(r.tasks.len()));
    md.push('\n');
    for m in &r.methods {
        let cells: Vec<String> = r
            .tasks
            .iter()
            .map(|t| {
                let e: Vec<&Episode> = r.episodes.iter().filter(|e| &e.task == t && e.method == m.name).collect();
                let n = e.len().max(1) as f64;
                format!(
                    "{:.1} mm / {:.1}°",
                    e.iter().map(|e| e.error_mm).sum::<f64>() / n,
                    e.iter().map(|e| e.error_deg).sum::<f64>() / n
                )
            })
            .collect();
        md.push_str(&format!("| {} | {} |\n", m.name, cells.join(" | ")));
    }
    md.push_str("\n## Failure reasons (most common per task and method)\n\n");
    for t in &r.tasks {
        for m in &r.methods {
            let fails: Vec<&Episode> =
                r.episodes.iter().filter(|e| &e.task == t && e.method == m.name && !e.success).collect();
            if let Some(first) = fails.first() {
                md.push_str(&format!(
                    "- {t}, {}: {} failures; e.g. pose {}: {}\n",
                    m.name,
                    fails.len(),
                    first.pose,
                    first.reason.clone().unwrap_or_else(|| "(no reason given)".into())
                ));
            }
        }
    }
    md.push_str("\n## f and g: validation RMS error (x mm, y mm, yaw °)\n\n| task | f | g |\n| --- | --- | --- |\n");
    for (t, f, g) in &r.networks {
        md.push_str(&format!(
            "| {t} | {:.1}, {:.1}, {:.1} | {:.1}, {:.1}, {:.1} |\n",
            f[0], f[1], f[2], g[0], g[1], g[2]
        ));
    }
    md.push_str("\n## Wall time by stage\n\n");
    for (s, t) in &r.provenance.stages {
        md.push_str(&format!("- {s}: {t:.0} s\n"));
    }
    md.push_str(&format!(
        "- total: {:.0} s ({} episodes resumed from the cache)\n",
        r.provenance.wall_time_s, r.resumed
    ));
    write_atomic(&out.join("imitation.md"), md.as_bytes())?;
    let mut csv = r.provenance.comment("#");
    csv.push_str("task,method,pose,object_x,object_y,object_yaw_deg,bottleneck_error_mm,bottleneck_error_h_mm,bottleneck_error_deg,success,failure_reason\n");
    for e in &r.episodes {
        csv.push_str(&format!(
            "{},{},{},{:.5},{:.5},{:.3},{:.3},{:.3},{:.3},{},{}\n",
            e.task,
            csv_field(&e.method),
            e.pose,
            e.object[0],
            e.object[1],
            e.object[2].to_degrees(),
            e.error_mm,
            e.error_h_mm,
            e.error_deg,
            e.success,
            csv_field(e.reason.as_deref().unwrap_or(""))
        ));
    }
    write_atomic(&out.join("imitation.csv"), csv.as_bytes())?;
    let mut tex = r.provenance.comment("%");
    tex.push_str(&format!("\\begin{{tabular}}{{l{}c}}\n\\toprule\n", "c".repeat(r.tasks.len())));
    let cap: Vec<String> = r
        .tasks
        .iter()
        .map(|t| {
            let mut c = t.chars();
            c.next().map(|f| f.to_uppercase().collect::<String>() + c.as_str()).unwrap_or_default()
        })
        .collect();
    tex.push_str(&format!("Method & {} & Avg \\\\\n\\midrule\n", cap.join(" & ")));
    for m in &r.methods {
        let cells: Vec<String> = r.tasks.iter().map(|t| pct(m.success_pct[t])).collect();
        tex.push_str(&format!("{} & {} & {:.1} \\\\\n", m.name, cells.join(" & "), m.average));
    }
    tex.push_str("\\bottomrule\n\\end{tabular}\n");
    write_atomic(&out.join("imitation.tex"), tex.as_bytes())?;
    let json = serde_json::to_vec_pretty(r).map_err(|e| Error::Invalid(e.to_string()))?;
    write_atomic(&out.join("imitation.json"), &json)?;
    crate::bench::figure::success_bars(r, &out.join("imitation.png"))
}
