//! `bench reaching`: the paper's target-reaching experiment (§IV-B, Table I) in simulation.
//!
//! Per object: f is trained on D (cached), 5 test poses are drawn (seeded; object position
//! uniform over the whole task space, yaw uniform within ±45° of the training pose, impossible
//! poses redrawn: [`crate::tasks::poses`]; the same poses for every method), and each of the eleven estimators runs its own approach from 50 cm above the
//! task-space centre (start yaw = the bottleneck's training yaw) down to the bottleneck height.
//! The error is measured between the final (settled) tcp pose and the true bottleneck:
//! position = 3-D distance in mm (its horizontal part is reported too), orientation = yaw
//! difference in degrees. Mean / min / max are taken per object over its poses, then averaged
//! over objects, as in the paper.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::bench::approach::{approach, method_context, ApproachOptions, Predictor};
use crate::bench::engine::{self, Bench};
use crate::bench::plan::{Seeds, Shard};
use crate::bench::units::{episode_unit, Code};
use crate::bench::Hooks;
use crate::cache::{Cache, Unit};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::{Method, Pose2};
use crate::learn::train::Trained;
use crate::sim::pose::{reach_error, xyz_yaw, Pose};
use crate::sim::settings::TaskSpace;
use crate::sim::{Camera, World};
use crate::tasks::poses::{self, DrawnPoses, PoseRange};
use crate::tasks::reach::{self, ReachObject};
use crate::tasks::setup::{ReachSetup, Setup};

/// Options of the reaching bench.
#[derive(Debug, Clone)]
pub struct ReachingOptions {
    /// Registered objects to run (default: all seven).
    pub objects: Vec<String>,
    /// Users' own object files (MJCF, see `ReachObject::from_object_file`).
    pub object_files: Vec<PathBuf>,
    /// Test poses per object (the paper: 5).
    pub poses: usize,
    /// Seed of the artificial bottlenecks and test poses (and the default training seed).
    pub seed: u64,
    /// Training seeds: each collects its own D and trains its own f (default: `seed`).
    pub seeds: Seeds,
    /// Methods to run (default: all eleven).
    pub methods: Vec<Method>,
    /// MC-dropout samples K (default 50).
    pub mc_samples: usize,
    /// Run only this share of the units (into the cache), write no tables.
    pub shard: Option<Shard>,
    /// Where the object poses are drawn from (the whole task space by default).
    pub pose_range: PoseRange,
}

/// One approach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Object name.
    pub object: String,
    /// Method name (Table I).
    pub method: String,
    /// Training seed of the network used.
    pub seed: u64,
    /// Test pose index.
    pub pose: usize,
    /// Object pose (x, y m, yaw rad).
    pub object_pose: [f64; 3],
    /// True bottleneck (x, y, z m, yaw rad).
    pub bottleneck: [f64; 4],
    /// Final tcp pose (x, y, z m, yaw rad).
    pub final_tcp: [f64; 4],
    /// 3-D position error, mm.
    pub pos_mm: f64,
    /// Horizontal position error, mm.
    pub hpos_mm: f64,
    /// Yaw error, degrees.
    pub ori_deg: f64,
    /// Control steps of the approach.
    pub steps: usize,
    /// Images fed to f.
    pub predictions: usize,
}

/// f's validation errors for one object and training seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// Name.
    pub name: String,
    /// Training seed.
    pub seed: u64,
    /// Samples in D.
    pub dataset_samples: usize,
    /// f's validation RMS error x, y (mm), yaw (deg).
    pub val_rms: [f64; 3],
    /// Bottleneck in the object frame (x, y, z m, yaw rad).
    pub bottleneck_object_frame: [f64; 4],
}

/// Everything a finished run measured (the report layer turns it into tables).
#[derive(Debug, Clone)]
pub struct ReachingRun {
    /// Objects, in order.
    pub objects: Vec<String>,
    /// Test poses per object.
    pub poses: usize,
    /// Seed of the bottlenecks and test poses.
    pub seed: u64,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// Methods, in table order.
    pub methods: Vec<Method>,
    /// f per object and seed.
    pub object_info: Vec<ObjectInfo>,
    /// Every approach: object by object, seed by seed, pose by pose, method by method.
    pub episodes: Vec<Episode>,
    /// How the test poses were drawn, per object.
    pub test: crate::bench::engine::TestSet,
    /// Wall time per stage (collect, train, evaluate), s.
    pub stages: Vec<(String, f64)>,
}

/// Seeded test poses of one object (the same for every method and training seed), drawn over
/// `range` of the task space with yaw ±45° of training; impossible poses redrawn and counted
/// ([`poses`]). `world` holds the object; `b_obj` is its bottleneck in the object frame.
#[allow(clippy::too_many_arguments)]
pub fn test_poses(
    world: &mut World,
    ts: &TaskSpace,
    name: &str,
    n: usize,
    seed: u64,
    range: PoseRange,
    footprint: f64,
    b_obj: &Pose,
) -> Result<DrawnPoses> {
    let mut rng = poses::rng_for(seed, name);
    let outline = reach::outline(world)?;
    poses::draw(&mut rng, ts, range, &outline, n, &format!("object '{name}'"), |p| {
        reach::set_object_pose(world, p.x, p.y, p.yaw)?;
        let b = reach::object_pose(world)? * b_obj;
        Ok(poses::impossible(world, ts, p, footprint, &b, &[]))
    })
}

/// What one object needs: its setup, its bottleneck in the object frame, its test poses.
struct Prepared {
    setup: ReachSetup,
    b_obj: Pose,
    drawn: DrawnPoses,
}

/// Checks the selection, loads every object and draws its test poses before any work starts.
fn prepare(cfg: &Config, opts: &ReachingOptions, cache: &Cache) -> Result<Vec<Prepared>> {
    if opts.poses == 0 {
        return Err(Error::Invalid("--poses must be at least 1".into()));
    }
    if opts.seeds.0.is_empty() {
        return Err(Error::Invalid("at least one training seed is needed (--seeds)".into()));
    }
    let mut objects: Vec<ReachObject> = opts.objects.iter().map(|n| ReachObject::named(n)).collect::<Result<_>>()?;
    for f in &opts.object_files {
        objects.push(ReachObject::from_object_file(f, &cache.root().join("objects"))?);
    }
    if objects.is_empty() {
        return Err(Error::Invalid("no objects to run; pass --objects or --object".into()));
    }
    let mut out: Vec<Prepared> = Vec::new();
    for obj in objects {
        let name = obj.name().to_string();
        if out.iter().any(|p| p.setup.name() == name) {
            return Err(Error::Invalid(format!("object '{name}' is selected twice; list each object once")));
        }
        let mut w = obj.load(&cfg.world())?;
        reach::check_size(&name, &reach::extent(&w)?, &cfg.task_space)?;
        let setup = ReachSetup::new(obj, &cfg.world(), crate::seeds::bottleneck(opts.seed, &name))?;
        let yaw = crate::sim::pose::yaw_of(&setup.bottleneck().rotation);
        crate::sim::check::start_poses_reachable(&mut w, yaw, cfg.collect.d_start_yaw_deg.to_radians())?;
        let b_obj = reach::object_pose(&w)?.inverse() * setup.bottleneck();
        let margin = reach::footprint(&w).map(|f| f.radius()).unwrap_or(0.0);
        let drawn = test_poses(&mut w, &cfg.task_space, &name, opts.poses, opts.seed, opts.pose_range, margin, &b_obj)?;
        out.push(Prepared { setup, b_obj, drawn });
    }
    Ok(out)
}

/// Table I as the engine runs it.
struct Reaching<'a> {
    cfg: &'a Config,
    opts: &'a ReachingOptions,
    code: Code<'static>,
    setups: Vec<Prepared>,
    poses: Vec<Vec<[f64; 3]>>,
    methods: Vec<Method>,
}

impl Bench for Reaching<'_> {
    type Method = Method;
    /// f and its unit.
    type Cell = (Trained, Unit);
    type Info = ObjectInfo;
    type Worker = (World, Camera);
    type Record = Episode;
    const WHAT: &'static str = "approaches";

    fn scenes(&self) -> usize {
        self.setups.len()
    }
    fn setup(&self, scene: usize) -> &dyn Setup {
        &self.setups[scene].setup
    }
    fn roles(&self) -> &'static [&'static str] {
        &["f"]
    }
    fn methods(&self) -> &[Method] {
        &self.methods
    }
    fn poses(&self) -> usize {
        self.opts.poses
    }
    fn cell(&self, _: usize, _: u64, mut nets: Vec<(Trained, Unit)>) -> Result<(Trained, Unit)> {
        nets.pop().ok_or_else(|| Error::Invalid("bench reaching: no network f".into()))
    }
    fn info(&self, scene: usize, seed: u64, (tr, _): &(Trained, Unit)) -> ObjectInfo {
        let v = tr.info.val;
        ObjectInfo {
            name: self.setups[scene].setup.name(),
            seed,
            dataset_samples: tr.info.split.0 + tr.info.split.1,
            val_rms: [v.rms_x * 1e3, v.rms_y * 1e3, v.rms_yaw.to_degrees()],
            bottleneck_object_frame: xyz_yaw(&self.setups[scene].b_obj),
        }
    }
    fn unit(&self, scene: usize, (_, fu): &(Trained, Unit), seed: u64, pose: usize, m: Method) -> Unit {
        episode_unit(
            self.code,
            "reaching",
            &self.setups[scene].setup,
            self.cfg,
            &m.slug(),
            m.spec(),
            seed,
            pose,
            &[fu],
            serde_json::json!({ "object": self.poses[scene][pose], "mc_samples": self.opts.mc_samples }),
        )
    }
    fn worker(&self, scene: usize) -> Result<(World, Camera)> {
        let w = self.setups[scene].setup.new_world(&self.cfg.world())?;
        let c = Camera::wrist_for(w.model(), &w.arm, self.cfg.camera.wrist_size, self.cfg.train.net.input)?;
        Ok((w, c))
    }
    fn episode(
        &self,
        (world, cam): &mut (World, Camera),
        scene: usize,
        (tr, _): &(Trained, Unit),
        seed: u64,
        pose: usize,
        method: Method,
    ) -> Result<Episode> {
        let Prepared { setup, b_obj, .. } = &self.setups[scene];
        let job = Job { setup, b_obj, trained: tr, pose: &self.poses[scene][pose], index: pose, method, seed };
        run_episode(self.cfg, &job, self.opts.mc_samples, world, cam)
    }
}

/// Runs the bench: every unit this process is responsible for (all of them without a shard),
/// built or read from `cache`. Returns the measurements, or `None` for a shard.
pub fn run(cfg: &Config, opts: &ReachingOptions, cache: &Cache, hooks: &Hooks) -> Result<Option<ReachingRun>> {
    let setups = prepare(cfg, opts, cache)?;
    let poses = setups.iter().map(|p| p.drawn.poses.iter().map(|p| [p.x, p.y, p.yaw]).collect()).collect();
    let methods = if opts.methods.is_empty() { Method::all().to_vec() } else { opts.methods.clone() };
    let bench = Reaching { cfg, opts, code: Code::built(), setups, poses, methods };
    let Some(ran) = engine::run(&bench, cfg, cache, &opts.seeds.0, opts.shard, hooks)? else { return Ok(None) };
    let Reaching { setups, methods, .. } = bench;
    oracle_healthy(cfg, &ran.records)?;
    Ok(Some(ReachingRun {
        objects: setups.iter().map(|p| p.setup.name()).collect(),
        poses: opts.poses,
        test: crate::bench::engine::TestSet::of(
            cfg,
            opts.pose_range,
            setups.iter().map(|p| (&p.setup as &dyn crate::tasks::setup::Setup, &p.drawn)),
        ),
        seed: opts.seed,
        seeds: opts.seeds.0.clone(),
        methods,
        object_info: ran.cells.into_iter().map(|(_, _, i)| i).collect(),
        episodes: ran.records,
        stages: ran.stages,
    }))
}

/// The Oracle's largest error before the run calls the simulation broken, mm: 5 mm plus six
/// actuation σ per axis (√3 · 6 σ for the 3-D norm), so a `realism` actuation error is allowed
/// for.
pub fn oracle_bound_mm(cfg: &Config) -> f64 {
    5.0 + 6.0 * 3f64.sqrt() * cfg.realism.actuation_mm
}

/// The health check of a run: the Oracle moves to the true bottleneck, so an Oracle error above
/// [`oracle_bound_mm`] means the arm does not reach commanded poses; the run stops (no table),
/// naming the settings most likely at fault.
fn oracle_healthy(cfg: &Config, episodes: &[Episode]) -> Result<()> {
    let oracle = Method::Oracle.name();
    let bound = oracle_bound_mm(cfg);
    let worst = episodes.iter().filter(|e| e.method == oracle).max_by(|a, b| a.pos_mm.total_cmp(&b.pos_mm));
    match worst {
        Some(e) if !(e.pos_mm <= bound) => Err(Error::Invalid(format!(
            "the Oracle, which moves straight to the true bottleneck, ends {:.1} mm from it ({} pose {}, seed {}; \
             the bound is {bound:.1} mm): the arm does not reach commanded poses, so no table is written. Check \
             motion.* (speeds: joint_speed_scale {}, linear_speed {}), ik.* and sim.*",
            e.pos_mm, e.object, e.pose, e.seed, cfg.motion.joint_speed_scale, cfg.motion.linear_speed
        ))),
        _ => Ok(()),
    }
}

/// One approach to run.
struct Job<'a> {
    setup: &'a ReachSetup,
    b_obj: &'a Pose,
    trained: &'a Trained,
    pose: &'a [f64; 3],
    index: usize,
    method: Method,
    seed: u64,
}

fn run_episode(cfg: &Config, job: &Job, mc_samples: usize, world: &mut World, cam: &mut Camera) -> Result<Episode> {
    let Job { setup, b_obj, trained, pose, .. } = *job;
    cfg.realism.begin_episode(world, cam, job.seed, &setup.name(), job.index);
    world.reset();
    reach::set_object_pose(world, pose[0], pose[1], pose[2])?;
    let truth = reach::object_pose(world)? * b_obj;
    let ts = &cfg.task_space;
    let start = crate::bench::approach::test_start(ts, &setup.bottleneck());
    world.teleport(&start)?;
    world.settle();
    let mut est = job.method.build_with(&method_context(&trained.info.val));
    est.reset();
    let tp = xyz_yaw(&truth);
    est.set_truth(Pose2::new(tp[0], tp[1], tp[3]));
    let mut rng = crate::seeds::episode(job.seed, &setup.name(), job.index, &job.method.slug());
    let predictor = Predictor { trained, mc_samples };
    let opt = ApproachOptions {
        start,
        height: truth.translation.z,
        max_steps: (60.0 * cfg.sim.control_hz) as usize,
        bounds: ApproachOptions::bounds_around(ts, crate::tasks::poses::APPROACH_MARGIN),
    };
    let r = approach(world, cam, &predictor, est.as_mut(), &opt, &mut rng)?;
    let f = xyz_yaw(&r.tcp);
    let (pos_mm, hpos_mm, ori_deg) = reach_error(&f, &tp);
    Ok(Episode {
        object: setup.name(),
        method: job.method.name().to_string(),
        seed: job.seed,
        pose: job.index,
        object_pose: *pose,
        bottleneck: tp,
        final_tcp: f,
        pos_mm,
        hpos_mm,
        ori_deg,
        steps: r.steps,
        predictions: r.predictions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oracle(pos_mm: f64) -> Episode {
        Episode {
            object: "mug".into(),
            method: Method::Oracle.name().into(),
            seed: 0,
            pose: 3,
            object_pose: [0.6, 0.0, 0.0],
            bottleneck: [0.0; 4],
            final_tcp: [0.0; 4],
            pos_mm,
            hpos_mm: pos_mm,
            ori_deg: 0.0,
            steps: 1,
            predictions: 0,
        }
    }

    #[test]
    fn an_oracle_far_from_the_bottleneck_stops_the_run() {
        let mut cfg = Config::default();
        assert!(oracle_healthy(&cfg, &[oracle(0.1), oracle(4.9)]).is_ok());
        let e = oracle_healthy(&cfg, &[oracle(0.1), oracle(420.0)]).unwrap_err().to_string();
        assert!(e.contains("420.0 mm") && e.contains("mug pose 3") && e.contains("joint_speed_scale"), "{e}");
        assert!(oracle_healthy(&cfg, &[oracle(f64::NAN)]).is_err(), "a NaN error is not healthy");
        // An actuation error widens the bound.
        cfg.realism.actuation_mm = 1.0;
        assert!(oracle_healthy(&cfg, &[oracle(12.0)]).is_ok());
    }
}
