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
//! Datasets, networks and every finished episode are units of the one cache
//! ([`crate::bench::units`]), so an interrupted run resumes where it stopped and produces the same
//! table; with several training seeds each seed has its own D, E, f, g and episodes (on the same
//! object poses); with `--shard i/n` this process runs only its share of the units.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bench::approach::{approach, correct, ApproachOptions, Predictor};
use crate::bench::plan::{balance, deal_episodes, mine, Seeds, Shard};
use crate::bench::units::{at_h, episode_unit, network, AtH, Code, Stored};
use crate::bench::video;
use crate::bench::Hooks;
use crate::cache::{Cache, Unit};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::{Estimator, Filtering, Oracle, Pose2, Sigma3, Uncertainty, VisualServoing};
use crate::learn::train::Trained;
use crate::sim::pose::{reach_error, vertical, xyz_yaw, yaw_of};
use crate::sim::{Camera, Image, World};
use crate::tasks::demo::Demo;
use crate::tasks::env::{ObjectPose, TaskEnv};
use crate::tasks::episode::{check_demo, finish_episode, sample_object_poses, EpisodeOptions, PoseChecks};
use crate::tasks::poses::{DrawnPoses, PoseRange};
use crate::tasks::setup::TaskSetup;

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

/// Options of the imitation bench.
#[derive(Debug, Clone)]
pub struct ImitationOptions {
    /// Tasks to run (default: all eight).
    pub tasks: Vec<String>,
    /// Object poses per task (the paper: 20).
    pub poses: usize,
    /// Seed of the object poses (and the default training seed).
    pub seed: u64,
    /// Training seeds: each collects its own D and E and trains its own f and g (default: `seed`).
    pub seeds: Seeds,
    /// Methods to run (default: all five rows).
    pub methods: Vec<ImMethod>,
    /// Directory of the demo files (default: assets/demos).
    pub demos: PathBuf,
    /// If set, a PNG strip per episode (third-person + wrist views at the key moments) goes here.
    pub record: Option<PathBuf>,
    /// Run only this share of the units (into the cache), write no tables.
    pub shard: Option<Shard>,
    /// Where the object poses are drawn from (the whole task space by default).
    pub pose_range: PoseRange,
}

/// One rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Task name.
    pub task: String,
    /// Method name.
    pub method: String,
    /// Training seed of the networks used.
    pub seed: u64,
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
    /// For the "+ Correction" methods: the horizontal (mm) and yaw (°) error at h before g's
    /// correction, i.e. where f's approach ended.
    #[serde(default)]
    pub before_correction: Option<[f64; 2]>,
}

/// Validation errors of one task's f and g for one training seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetErrors {
    /// Task.
    pub task: String,
    /// Training seed.
    pub seed: u64,
    /// f's validation RMS error: x mm, y mm, yaw °.
    pub f: [f64; 3],
    /// g's.
    pub g: [f64; 3],
    /// Both on the same held-out views at the bottleneck height.
    pub at_h: AtH,
}

/// Everything a finished run measured (the report layer turns it into tables).
#[derive(Debug, Clone)]
pub struct ImitationRun {
    /// Tasks, in order.
    pub tasks: Vec<String>,
    /// Object poses per task.
    pub poses: usize,
    /// Seed of the object poses.
    pub seed: u64,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// Methods, in table order.
    pub methods: Vec<ImMethod>,
    /// f and g per task and seed.
    pub networks: Vec<NetErrors>,
    /// Every rollout: task by task, seed by seed, pose by pose, method by method.
    pub episodes: Vec<Episode>,
    /// Where the poses were drawn from, and each task's redrawn (impossible) poses.
    pub pose_range: PoseRange,
    /// Per task (in order): the redrawn poses by reason.
    pub redrawn: Vec<Vec<(String, usize)>>,
    /// Wall time per stage (collect, train, evaluate), s.
    pub stages: Vec<(String, f64)>,
}

struct Nets {
    f: Trained,
    g: Trained,
    keys: [Unit; 2],
}

fn val_mm_deg(t: &Trained) -> [f64; 3] {
    [t.info.val.rms_x * 1e3, t.info.val.rms_y * 1e3, t.info.val.rms_yaw.to_degrees()]
}

/// Checks the selection and loads and checks every task's demo (against its scene, the arm's
/// speed limits) and draws its test poses before any work starts.
fn prepare(cfg: &Config, opts: &ImitationOptions) -> Result<Vec<(TaskSetup, DrawnPoses)>> {
    if opts.poses == 0 {
        return Err(Error::Invalid("--poses must be at least 1".into()));
    }
    if opts.seeds.0.is_empty() {
        return Err(Error::Invalid("at least one training seed is needed (--seeds)".into()));
    }
    // Every demo first (a bad file fails at once), then the test poses, task by task in parallel.
    let mut checked: Vec<(TaskSetup, TaskEnv)> = Vec::new();
    for name in &opts.tasks {
        let task = crate::tasks::find(name)?;
        if checked.iter().any(|(s, _)| s.task.name() == task.name()) {
            return Err(Error::Invalid(format!("--tasks lists '{name}' twice; list each task once")));
        }
        let demo_path = opts.demos.join(format!("{name}.yaml"));
        let demo = Demo::load(&demo_path, Some(name), &cfg.world())?;
        let mut env = TaskEnv::new(task, &cfg.world())?;
        check_demo(&mut env, &demo)?;
        checked.push((TaskSetup::new(task, demo, &demo_path), env));
    }
    checked
        .into_par_iter()
        .map(|(setup, mut env)| {
            let poses = sample_object_poses(
                &mut env,
                &setup.demo,
                &cfg.task_space,
                opts.poses,
                opts.seed,
                opts.pose_range,
                PoseChecks::Oracle,
            )?;
            Ok((setup, poses))
        })
        .collect()
}

/// Runs the bench: every unit this process is responsible for (all of them without a shard),
/// built or read from `cache`. Returns the measurements, or `None` for a shard (its units are in
/// the cache; a run without `--shard` or `c2f merge` writes the tables).
pub fn run(cfg: &Config, opts: &ImitationOptions, cache: &Cache, hooks: &Hooks) -> Result<Option<ImitationRun>> {
    let prepared = prepare(cfg, opts)?;
    let setups: Vec<&TaskSetup> = prepared.iter().map(|(s, _)| s).collect();
    let code = Code::built();
    let methods = if opts.methods.is_empty() { ImMethod::ALL.to_vec() } else { opts.methods.clone() };
    let seeds = &opts.seeds.0;
    let (mut t_collect, mut t_train, mut t_eval) = (0.0, 0.0, 0.0);
    // Training first: every (task, seed, network), dealt to the shards by cost.
    let mut training = Vec::new();
    for (ti, _) in setups.iter().enumerate() {
        for &s in seeds {
            for role in ["f", "g"] {
                training.push((ti, s, role));
            }
        }
    }
    let costs: Vec<f64> = training
        .iter()
        .map(|(_, _, r)| if *r == "f" { cfg.collect.trajectories_d } else { cfg.collect.trajectories_e } as f64)
        .collect();
    let owner = balance(&costs, opts.shard.map_or(1, |s| s.count));
    let mut ready = std::collections::HashMap::new();
    for (k, &(ti, s, role)) in training.iter().enumerate() {
        if mine(opts.shard, owner[k]) {
            let (t, u, (tc, tt)) = network(cache, code, setups[ti], cfg, role, s, hooks)?;
            t_collect += tc;
            t_train += tt;
            ready.insert((ti, s, role), (t, u));
        }
    }
    // Then the episodes, dealt round robin, (task, seed) by (task, seed).
    let mut episodes = Vec::new();
    let mut networks = Vec::new();
    let mut index = 0usize;
    for (ti, (setup, drawn)) in prepared.iter().enumerate() {
        let name = setup.task.name();
        let objects = &drawn.poses;
        for &s in seeds {
            let jobs = deal_episodes(opts.poses, &methods, &mut index, opts.shard);
            if jobs.is_empty() {
                continue;
            }
            // Networks this process trained above, or another shard's (waited for, read).
            let mut net = |role: &'static str| -> Result<(Trained, Unit)> {
                if let Some(v) = ready.remove(&(ti, s, role)) {
                    return Ok(v);
                }
                let t = Instant::now();
                let (tr, u, (tc, _)) = network(cache, code, setup, cfg, role, s, hooks)?;
                t_collect += tc;
                t_train += t.elapsed().as_secs_f64() - tc;
                Ok((tr, u))
            };
            let (f, fu) = net("f")?;
            let (g, gu) = net("g")?;
            let at_h = at_h(cache, code, setup, cfg, s, (&f, &fu), (&g, &gu))?;
            networks.push(NetErrors { task: name.into(), seed: s, f: val_mm_deg(&f), g: val_mm_deg(&g), at_h });
            let nets = Nets { f, g, keys: [fu, gu] };
            (hooks.stage)(&format!("{name}: {} episodes (seed {s})", jobs.len()));
            let t = Instant::now();
            let done = AtomicUsize::new(0);
            let total = jobs.len();
            let results: Vec<Result<Episode>> = crate::par::map_with_worker(
                jobs.len(),
                || None::<(TaskEnv, Camera, Option<Camera>)>,
                |state, i| {
                    let (p, m) = jobs[i];
                    let o = &objects[p];
                    let unit = episode_unit(
                        code,
                        "imitation",
                        setup,
                        cfg,
                        m.slug(),
                        s,
                        p,
                        &[&nets.keys[0], &nets.keys[1]],
                        serde_json::json!({ "object": [o.x, o.y, o.yaw], "mc_samples": MC_SAMPLES }),
                    );
                    let run = EpisodeRun { cfg, setup, nets: &nets, object: o, pose: p, method: m, seed: s };
                    let mut rollout = || -> Result<Episode> {
                        if state.is_none() {
                            let env = setup.env(&cfg.world())?;
                            let cam = Camera::wrist_for(
                                env.world.model(),
                                &env.world.arm,
                                cfg.camera.wrist_size,
                                cfg.train.net.input,
                            )?;
                            let third = match opts.record {
                                Some(_) => Some(Camera::scene(
                                    env.world.model(),
                                    &env.world.arm,
                                    video::THIRD.0,
                                    video::THIRD.1,
                                )?),
                                None => None,
                            };
                            *state = Some((env, cam, third));
                        }
                        let Some((env, cam, third)) = state.as_mut() else { unreachable!() };
                        run_one(&run, opts.record.as_deref(), env, cam, third.as_mut())
                    };
                    let mut ran = false;
                    let ep = cache.get_or_build(&unit, || {
                        ran = true;
                        rollout().map(Stored)
                    })?;
                    // --record draws resumed episodes too: replayed (deterministically) to draw them.
                    if opts.record.is_some() && !ran {
                        let again = rollout()?;
                        if again != ep.0 {
                            return Err(Error::Invalid(format!(
                                "{}: replaying the cached episode to draw it gave another result; the cache \
                                     ({}) was made by other code or inputs: remove it and rerun",
                                unit.id,
                                cache.dir(&unit).display()
                            )));
                        }
                    }
                    (hooks.episode)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    Ok(ep.0)
                },
            );
            t_eval += t.elapsed().as_secs_f64();
            for r in results {
                episodes.push(r?);
            }
        }
    }
    if opts.shard.is_some() {
        return Ok(None);
    }
    Ok(Some(ImitationRun {
        tasks: setups.iter().map(|s| s.task.name().to_string()).collect(),
        poses: opts.poses,
        pose_range: opts.pose_range,
        redrawn: prepared.iter().map(|(_, d)| d.redrawn.clone()).collect(),
        seed: opts.seed,
        seeds: seeds.clone(),
        methods,
        networks,
        episodes,
        stages: vec![("collect".into(), t_collect), ("train".into(), t_train), ("evaluate".into(), t_eval)],
    }))
}

/// MC-dropout samples per image (the paper: K = 50).
pub const MC_SAMPLES: usize = 50;

/// What one episode runs.
struct EpisodeRun<'a> {
    cfg: &'a Config,
    setup: &'a TaskSetup,
    nets: &'a Nets,
    object: &'a ObjectPose,
    pose: usize,
    method: ImMethod,
    seed: u64,
}

fn run_one(
    run: &EpisodeRun,
    record: Option<&Path>,
    env: &mut TaskEnv,
    cam: &mut Camera,
    mut third: Option<&mut Camera>,
) -> Result<Episode> {
    let EpisodeRun { cfg, setup, nets, object, pose: p, method: m, seed } = *run;
    let demo = &setup.demo;
    let truth = demo.bottleneck(object);
    let tp = xyz_yaw(&truth);
    let ts = &cfg.task_space;
    let start = vertical(ts.center_x, ts.center_y, ts.start_height, yaw_of(&demo.bottleneck_in_robot.rotation));
    env.reset(object, &start, demo.initial_gripper())?;
    env.world.settle();
    if record.is_some() {
        env.world.start_recording(video::every(&env.world));
    }
    let mut phases = vec![video::Phase { from: 0, colour: video::APPROACH }];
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
    let mut rng = crate::seeds::episode(seed, setup.task.name(), p, &m.slug());
    let f = Predictor { trained: &nets.f, mc_samples: MC_SAMPLES };
    let aopt = ApproachOptions {
        start,
        height: truth.translation.z,
        max_steps: (60.0 * cfg.sim.control_hz) as usize,
        bounds: ApproachOptions::bounds_around(ts, crate::tasks::poses::APPROACH_MARGIN),
    };
    let a = approach(&mut env.world, cam, &f, est.as_mut(), &aopt, &mut rng)?;
    snap(&mut env.world, cam, &mut third, "approach")?;
    let mut before_correction = None;
    if m.corrected() {
        let (_, h_mm, deg) = reach_error(&xyz_yaw(&env.world.tcp_pose()), &tp);
        before_correction = Some([h_mm, deg]);
        let g = Predictor { trained: &nets.g, mc_samples: MC_SAMPLES };
        phases.push(video::Phase { from: env.world.recorded(), colour: video::CORRECTION });
        correct(&mut env.world, cam, &g, truth.translation.z)?;
        snap(&mut env.world, cam, &mut third, "correction")?;
    }
    let reached = env.world.tcp_pose();
    let r = xyz_yaw(&reached);
    let (error_mm, error_h_mm, error_deg) = reach_error(&r, &tp);
    phases.push(video::Phase { from: env.world.recorded(), colour: video::REPLAY });
    let outcome = finish_episode(env, demo, &EpisodeOptions::default());
    let recording = env.world.stop_recording();
    snap(&mut env.world, cam, &mut third, if outcome.success { "success" } else { "failure" })?;
    let mut reason = outcome.reason.clone();
    if a.timed_out {
        reason = Some(format!("approach did not reach h within {} steps; {}", a.steps, reason.unwrap_or_default()));
    }
    if let Some(dir) = record {
        let stem = video::episode_stem(dir, setup.task.name(), m.slug(), seed, p);
        save_strip(&stem.with_extension("png"), &frames)?;
        if let Some(t) = third {
            video::write_gif(&stem.with_extension("gif"), env.world.model(), t, cam, &recording.states, &phases)?;
        }
    }
    Ok(Episode {
        task: setup.task.name().to_string(),
        method: m.name().to_string(),
        seed,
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
        before_correction,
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
