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

use std::path::PathBuf;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bench::approach::{approach, correct, method_context, ApproachOptions, Predictor};
use crate::bench::engine::{self, Bench};
use crate::bench::observe::{EpisodeObserver, EpisodePhase, Unobserved};
use crate::bench::plan::{Seeds, Shard};
use crate::bench::units::{at_h, episode_unit, AtH, Code};
use crate::bench::video;
use crate::bench::Hooks;
use crate::cache::{Cache, Unit};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::registry::Context;
use crate::estimate::{Estimator, Method, Pose2};
use crate::learn::train::Trained;
use crate::sim::pose::{reach_error, xyz_yaw};
use crate::sim::Camera;
use crate::tasks::demo::Demo;
use crate::tasks::env::{ObjectPose, TaskEnv};
use crate::tasks::episode::{check_demo, finish_episode, sample_object_poses_with, EpisodeOptions, PoseChecks};
use crate::tasks::poses::{DrawnPoses, PoseRange};
use crate::tasks::setup::{Setup, TaskSetup};

/// A row of Table II: a registered estimator ([`Method`]), with or without g's last-inch
/// correction. The paper's rows are Visual Servoing and Filtering (Prior), each with and without
/// the correction, plus the Oracle; every method of the registry that is not the paper's adds
/// two rows of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ImMethod {
    /// The estimator of the approach.
    pub base: Method,
    /// Whether g corrects at h.
    pub corrected: bool,
}

#[allow(non_upper_case_globals)]
impl ImMethod {
    /// f on the current image only.
    pub const VisualServoing: ImMethod = ImMethod { base: Method::VisualServoing, corrected: false };
    /// Visual Servoing, then the last-inch correction with g.
    pub const VisualServoingCorrection: ImMethod = ImMethod { base: Method::VisualServoing, corrected: true };
    /// Filtering (Prior).
    pub const Filtering: ImMethod = ImMethod { base: Method::FilteringPrior, corrected: false };
    /// Filtering (Prior), then the last-inch correction with g.
    pub const FilteringCorrection: ImMethod = ImMethod { base: Method::FilteringPrior, corrected: true };
    /// The true bottleneck (the ceiling the simulation allows).
    pub const Oracle: ImMethod = ImMethod { base: Method::Oracle, corrected: false };

    /// Every row, in table order: the paper's five, then two per registered method of our own.
    pub fn all() -> Vec<ImMethod> {
        let mut v = vec![
            ImMethod::VisualServoing,
            ImMethod::VisualServoingCorrection,
            ImMethod::Filtering,
            ImMethod::FilteringCorrection,
            ImMethod::Oracle,
        ];
        for base in Method::all().into_iter().filter(|m| !m.spec().paper) {
            v.extend([ImMethod { base, corrected: false }, ImMethod { base, corrected: true }]);
        }
        v
    }

    /// Name as in Table II (its "Filtering" is Filtering (Prior)).
    pub fn name(self) -> String {
        let base = if self.base == Method::FilteringPrior { "Filtering" } else { self.base.name() };
        if self.corrected {
            format!("{base} + Correction")
        } else {
            base.to_string()
        }
    }

    /// File-name and cache form ("vs", "filtering-corr", …; the paper's rows keep their short
    /// forms so that cache units and `--record` files keep their names).
    pub fn slug(self) -> String {
        let base = match self.base {
            b if b == Method::VisualServoing => "vs".to_string(),
            b if b == Method::FilteringPrior => "filtering".to_string(),
            b => b.slug(),
        };
        if self.corrected {
            format!("{base}-corr")
        } else {
            base
        }
    }

    /// The row named `s`: a slug of [`ImMethod::slug`] ("vs", "filtering-corr", "oracle", any
    /// method's slug with or without "-corr") or a display name ("Visual Servoing + Correction").
    pub fn from_name(s: &str) -> Result<ImMethod> {
        let t = s.trim();
        let (base, corrected) = match t.strip_suffix("-corr").or_else(|| t.strip_suffix(" + Correction")) {
            Some(b) => (b, true),
            None => (t, false),
        };
        let base = match base {
            "vs" => Ok(Method::VisualServoing),
            "filtering" | "Filtering" => Ok(Method::FilteringPrior),
            b => Method::from_name(b),
        };
        match base {
            Ok(base) => Ok(ImMethod { base, corrected }),
            Err(e) => Err(Error::Invalid(format!(
                "--methods: {s:?} is not a row of Table II ({e}); rows are vs, vs-corr, filtering, filtering-corr, \
                 oracle, or any method's slug with or without -corr"
            ))),
        }
    }

    fn estimator(self, ctx: &Context, truth: Pose2) -> Box<dyn Estimator + Send> {
        let mut e = self.base.build_with(ctx);
        e.set_truth(truth);
        e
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
    /// How the test poses were drawn, per task.
    pub test: crate::bench::engine::TestSet,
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
fn prepare(cfg: &Config, opts: &ImitationOptions, hooks: &Hooks) -> Result<Vec<(TaskSetup, DrawnPoses)>> {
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
        let yaw = crate::sim::pose::yaw_of(&demo.bottleneck_in_robot.rotation);
        crate::sim::check::start_poses_reachable(&mut env.world, yaw, cfg.collect.d_start_yaw_deg.to_radians())?;
        check_demo(&mut env, &demo)?;
        checked.push((TaskSetup::new(task, demo, &demo_path), env));
    }
    // Each kept pose cost an Oracle episode: reported as progress (10000 poses take minutes).
    (hooks.stage)(&format!("test poses ({} per task, each checked by an Oracle episode)", opts.poses));
    let (kept, total) = (std::sync::atomic::AtomicUsize::new(0), opts.poses * checked.len());
    let tick = || (hooks.episode)(kept.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
    checked
        .into_par_iter()
        .map(|(setup, mut env)| {
            let poses = sample_object_poses_with(
                &mut env,
                &setup.demo,
                &cfg.task_space,
                opts.poses,
                opts.seed,
                opts.pose_range,
                PoseChecks::Oracle,
                &tick,
            )?;
            Ok((setup, poses))
        })
        .collect()
}

/// Table II as the engine runs it.
struct Imitation<'a> {
    cfg: &'a Config,
    opts: &'a ImitationOptions,
    cache: &'a Cache,
    code: Code<'static>,
    prepared: Vec<(TaskSetup, DrawnPoses)>,
    methods: Vec<ImMethod>,
}

impl Bench for Imitation<'_> {
    type Method = ImMethod;
    /// f, g and their errors (the at-h check included).
    type Cell = (Nets, NetErrors);
    type Info = NetErrors;
    /// The task's world, its wrist camera and, with `--record`, the third-person camera.
    type Worker = (TaskEnv, Camera, Option<Camera>);
    type Record = Episode;
    const WHAT: &'static str = "episodes";

    fn scenes(&self) -> usize {
        self.prepared.len()
    }
    fn setup(&self, scene: usize) -> &dyn Setup {
        &self.prepared[scene].0
    }
    fn roles(&self) -> &'static [&'static str] {
        &["f", "g"]
    }
    fn methods(&self) -> &[ImMethod] {
        &self.methods
    }
    fn poses(&self) -> usize {
        self.opts.poses
    }
    fn cell(&self, scene: usize, seed: u64, nets: Vec<(Trained, Unit)>) -> Result<(Nets, NetErrors)> {
        let mut nets = nets.into_iter();
        let (Some((f, fu)), Some((g, gu))) = (nets.next(), nets.next()) else {
            return Err(Error::Invalid("bench imitation: f and g are both needed".into()));
        };
        let setup = &self.prepared[scene].0;
        let at_h = at_h(self.cache, self.code, setup, self.cfg, seed, (&f, &fu), (&g, &gu))?;
        let errors = NetErrors { task: setup.task.name().into(), seed, f: val_mm_deg(&f), g: val_mm_deg(&g), at_h };
        Ok((Nets { f, g, keys: [fu, gu] }, errors))
    }
    fn info(&self, _: usize, _: u64, cell: &(Nets, NetErrors)) -> NetErrors {
        cell.1.clone()
    }
    fn unit(&self, scene: usize, (nets, _): &(Nets, NetErrors), seed: u64, pose: usize, m: ImMethod) -> Unit {
        let o = &self.prepared[scene].1.poses[pose];
        episode_unit(
            self.code,
            "imitation",
            &self.prepared[scene].0,
            self.cfg,
            &m.slug(),
            m.base.spec(),
            seed,
            pose,
            &[&nets.keys[0], &nets.keys[1]],
            serde_json::json!({ "object": [o.x, o.y, o.yaw], "mc_samples": MC_SAMPLES }),
        )
    }
    fn worker(&self, scene: usize) -> Result<(TaskEnv, Camera, Option<Camera>)> {
        let env = self.prepared[scene].0.env(&self.cfg.world())?;
        let cam =
            Camera::wrist_for(env.world.model(), &env.world.arm, self.cfg.camera.wrist_size, self.cfg.train.net.input)?;
        let third = match self.opts.record {
            Some(_) => Some(video::Recorder::camera(&env.world)?),
            None => None,
        };
        Ok((env, cam, third))
    }
    fn episode(
        &self,
        (env, cam, third): &mut (TaskEnv, Camera, Option<Camera>),
        scene: usize,
        (nets, _): &(Nets, NetErrors),
        seed: u64,
        pose: usize,
        method: ImMethod,
    ) -> Result<Episode> {
        let (setup, drawn) = &self.prepared[scene];
        let run = EpisodeRun { cfg: self.cfg, setup, nets, object: &drawn.poses[pose], pose, method, seed };
        match (self.opts.record.as_deref(), third.as_mut()) {
            (Some(dir), Some(t)) => {
                let stem = video::episode_stem(dir, setup.task.name(), &method.slug(), seed, pose);
                run_one(&run, &mut video::Recorder::new(stem, t), env, cam)
            }
            _ => run_one(&run, &mut Unobserved, env, cam),
        }
    }
    /// `--record` draws resumed episodes too: replayed (deterministically) to draw them.
    fn replays_cached(&self) -> bool {
        self.opts.record.is_some()
    }
}

/// Runs the bench: every unit this process is responsible for (all of them without a shard),
/// built or read from `cache`. Returns the measurements, or `None` for a shard (its units are in
/// the cache; a run without `--shard` or `c2f merge` writes the tables).
pub fn run(cfg: &Config, opts: &ImitationOptions, cache: &Cache, hooks: &Hooks) -> Result<Option<ImitationRun>> {
    let prepared = prepare(cfg, opts, hooks)?;
    let methods = if opts.methods.is_empty() { ImMethod::all() } else { opts.methods.clone() };
    let bench = Imitation { cfg, opts, cache, code: Code::built(), prepared, methods };
    let Some(ran) = engine::run(&bench, cfg, cache, &opts.seeds.0, opts.shard, hooks)? else { return Ok(None) };
    let Imitation { prepared, methods, .. } = bench;
    Ok(Some(ImitationRun {
        tasks: prepared.iter().map(|(s, _)| s.task.name().to_string()).collect(),
        poses: opts.poses,
        test: crate::bench::engine::TestSet::of(
            cfg,
            opts.pose_range,
            prepared.iter().map(|(s, d)| (s as &dyn crate::tasks::setup::Setup, d)),
        ),
        seed: opts.seed,
        seeds: opts.seeds.0.clone(),
        methods,
        networks: ran.cells.into_iter().map(|(_, _, i)| i).collect(),
        episodes: ran.records,
        stages: ran.stages,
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

/// One episode of `run`, told to `obs` as it goes (the runner knows nothing of what `obs` does).
fn run_one(run: &EpisodeRun, obs: &mut dyn EpisodeObserver, env: &mut TaskEnv, cam: &mut Camera) -> Result<Episode> {
    let EpisodeRun { cfg, setup, nets, object, pose: p, method: m, seed } = *run;
    let demo = &setup.demo;
    let truth = demo.bottleneck(object);
    let tp = xyz_yaw(&truth);
    let ts = &cfg.task_space;
    let start = crate::bench::approach::test_start(ts, &demo.bottleneck_in_robot);
    cfg.realism.begin_episode(&mut env.world, cam, seed, setup.task.name(), p);
    env.reset(object, &start, demo.initial_gripper())?;
    env.world.settle();
    obs.begin(&mut env.world)?;
    obs.phase(&env.world, EpisodePhase::Approach);
    obs.moment(&mut env.world, cam, "start")?;
    let mut est = m.estimator(&method_context(&nets.f.info.val), Pose2::new(tp[0], tp[1], tp[3]));
    let mut rng = crate::seeds::episode(seed, setup.task.name(), p, &m.slug());
    let f = Predictor { trained: &nets.f, mc_samples: MC_SAMPLES };
    let aopt = ApproachOptions {
        start,
        height: truth.translation.z,
        max_steps: (60.0 * cfg.sim.control_hz) as usize,
        bounds: ApproachOptions::bounds_around(ts, crate::tasks::poses::APPROACH_MARGIN),
    };
    let a = approach(&mut env.world, cam, &f, est.as_mut(), &aopt, &mut rng)?;
    obs.moment(&mut env.world, cam, "approach")?;
    let mut before_correction = None;
    if m.corrected {
        let (_, h_mm, deg) = reach_error(&xyz_yaw(&env.world.true_tcp_pose()), &tp);
        before_correction = Some([h_mm, deg]);
        let g = Predictor { trained: &nets.g, mc_samples: MC_SAMPLES };
        obs.phase(&env.world, EpisodePhase::Correction);
        correct(&mut env.world, cam, &g, truth.translation.z)?;
        obs.moment(&mut env.world, cam, "correction")?;
    }
    let reached = env.world.true_tcp_pose();
    let r = xyz_yaw(&reached);
    let (error_mm, error_h_mm, error_deg) = reach_error(&r, &tp);
    obs.phase(&env.world, EpisodePhase::Replay);
    let outcome = finish_episode(env, demo, &EpisodeOptions::default());
    obs.end(&mut env.world, cam, outcome.success)?;
    let mut reason = outcome.reason.clone();
    if a.timed_out {
        reason = Some(format!("approach did not reach h within {} steps; {}", a.steps, reason.unwrap_or_default()));
    }
    Ok(Episode {
        task: setup.task.name().to_string(),
        method: m.name(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drawing_the_test_poses_reports_progress_per_kept_pose() {
        // Each kept pose costs an Oracle episode, so 10000 of them take minutes: without a beat
        // the stall watchdog would stop a healthy run, and the user would see nothing move.
        let opts = ImitationOptions {
            tasks: vec!["lid".into()],
            poses: 3,
            seed: 0,
            seeds: Seeds(vec![0]),
            methods: vec![],
            demos: crate::paths::data("assets/demos"),
            record: None,
            shard: None,
            pose_range: PoseRange::Inside,
        };
        let (stages, ticks) = (std::sync::Mutex::new(Vec::new()), std::sync::Mutex::new(Vec::new()));
        let hooks = Hooks {
            stage: &|s| stages.lock().unwrap().push(s.to_string()),
            episode: &|d, n| ticks.lock().unwrap().push((d, n)),
            collect: &|_, _| {},
            epoch: &|_, _, _, _| {},
        };
        let prepared = prepare(&Config::default(), &opts, &hooks).unwrap();
        assert_eq!(prepared[0].1.poses.len(), 3);
        assert!(stages.lock().unwrap().iter().any(|s| s.starts_with("test poses")), "{:?}", stages.lock().unwrap());
        assert_eq!(*ticks.lock().unwrap(), vec![(1, 3), (2, 3), (3, 3)]);
    }
}
