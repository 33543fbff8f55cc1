//! The one bench engine: what every bench does with its work units, written once. A bench
//! ([`Bench`]) says which scenes it has, which networks a (scene, training seed) cell needs,
//! which (pose, method) episodes it holds and how to run one; [`run`] does the rest:
//! - trains every (scene, seed, network) first, dealt to the shards by cost ([`balance`]);
//! - then runs the episodes cell by cell, dealt round robin over the whole run
//!   ([`deal_episodes`]), fetching each cell's networks (this process's, or another shard's from
//!   the cache) and running its episodes in parallel, one lazily built worker per thread, each
//!   episode read from the cache or built into it ([`Cache::get_or_build`]);
//! - times the stages (collect, train, evaluate).
//!
//! Table I ([`crate::bench::reaching`]) and Table II ([`crate::bench::imitation`]) are two
//! implementations; the ablation is Table I runs. A new bench is one more implementation.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::bench::plan::{balance, deal_episodes, mine, Shard};
use crate::bench::units::{network, trajectories, Code, Stored};
use crate::bench::Hooks;
use crate::cache::{Cache, Unit};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::learn::train::Trained;
use crate::tasks::setup::Setup;

/// One bench, as the engine sees it.
pub trait Bench: Sync {
    /// A method of its table.
    type Method: Copy + Send + Sync;
    /// What a (scene, training seed) cell's episodes share: its networks and what is derived
    /// from them.
    type Cell: Sync;
    /// What the run keeps of a cell for its report (validation errors, ...).
    type Info;
    /// One thread's state (a world and its cameras), built in the thread that uses it.
    type Worker;
    /// One episode's record, as the cache stores it.
    type Record: Serialize + DeserializeOwned + Clone + PartialEq + Send;

    /// "episodes", "approaches": what the stage line counts.
    const WHAT: &'static str;

    /// How many scenes (tasks, objects) it runs.
    fn scenes(&self) -> usize;
    /// Scene `scene`'s setup.
    fn setup(&self, scene: usize) -> &dyn Setup;
    /// The networks every cell needs (`f`, or `f` and `g`), in the order [`Bench::cell`] gets them.
    fn roles(&self) -> &'static [&'static str];
    /// The methods, in table order.
    fn methods(&self) -> &[Self::Method];
    /// Test poses per scene.
    fn poses(&self) -> usize;
    /// A cell from its networks (in [`Bench::roles`] order, with their units).
    fn cell(&self, scene: usize, seed: u64, nets: Vec<(Trained, Unit)>) -> Result<Self::Cell>;
    /// What the run keeps of a cell.
    fn info(&self, scene: usize, seed: u64, cell: &Self::Cell) -> Self::Info;
    /// The cache unit of one episode.
    fn unit(&self, scene: usize, cell: &Self::Cell, seed: u64, pose: usize, method: Self::Method) -> Unit;
    /// A fresh worker for scene `scene`.
    fn worker(&self, scene: usize) -> Result<Self::Worker>;
    /// Runs one episode.
    fn episode(
        &self,
        worker: &mut Self::Worker,
        scene: usize,
        cell: &Self::Cell,
        seed: u64,
        pose: usize,
        method: Self::Method,
    ) -> Result<Self::Record>;
    /// Whether an episode read back from the cache is run again (to draw it, for `--record`);
    /// the rerun must give the cached record.
    fn replays_cached(&self) -> bool {
        false
    }
}

/// What a run of the engine measured.
#[derive(Debug, Clone)]
pub struct Ran<I, R> {
    /// Per cell that ran episodes here, in run order: (scene, seed, what it kept).
    pub cells: Vec<(usize, u64, I)>,
    /// Every episode, cell by cell, pose by pose, method by method.
    pub records: Vec<R>,
    /// Wall time per stage (collect, train, evaluate), s.
    pub stages: Vec<(String, f64)>,
}

/// Runs `bench` over training seeds `seeds`: every unit this process is responsible for (all of
/// them without a shard), built or read from `cache`. Returns `None` for a shard (its units are
/// in the cache for the merge).
pub fn run<B: Bench>(
    bench: &B,
    cfg: &Config,
    cache: &Cache,
    seeds: &[u64],
    shard: Option<Shard>,
    hooks: &Hooks,
) -> Result<Option<Ran<B::Info, B::Record>>> {
    let code = Code::built();
    let work = crate::bench::plan::Workload::estimate(
        cfg,
        bench.scenes(),
        seeds.len(),
        bench.roles().len(),
        bench.poses(),
        bench.methods().len(),
    );
    if let Some(line) = work.check(crate::bench::plan::available_memory())? {
        (hooks.stage)(&line);
    }
    let (mut t_collect, mut t_train, mut t_eval) = (0.0, 0.0, 0.0);
    // Training first: every (scene, seed, network), dealt to the shards by its dataset's size.
    let mut training = Vec::new();
    for scene in 0..bench.scenes() {
        for &s in seeds {
            for &role in bench.roles() {
                training.push((scene, s, role));
            }
        }
    }
    let cost = |role: &str| crate::bench::units::kind_of(role).map(|k| trajectories(cfg, k) as f64);
    let costs: Vec<f64> = training.iter().map(|(_, _, r)| cost(r)).collect::<Result<_>>()?;
    let owner = balance(&costs, shard.map_or(1, |s| s.count));
    let mut ready = std::collections::HashMap::new();
    for (k, &(scene, s, role)) in training.iter().enumerate() {
        if mine(shard, owner[k]) {
            let (t, u, (tc, tt)) = network(cache, code, bench.setup(scene), cfg, role, s, hooks)?;
            t_collect += tc;
            t_train += tt;
            ready.insert((scene, s, role), (t, u));
        }
    }
    // Then the episodes, dealt round robin, cell by cell.
    let mut out = Ran { cells: Vec::new(), records: Vec::new(), stages: Vec::new() };
    let mut index = 0usize;
    for scene in 0..bench.scenes() {
        let name = bench.setup(scene).name();
        for &s in seeds {
            let jobs = deal_episodes(bench.poses(), bench.methods(), &mut index, shard);
            if jobs.is_empty() {
                continue;
            }
            // The networks this process trained above, or another shard's (waited for, read).
            let mut nets = Vec::new();
            for &role in bench.roles() {
                nets.push(match ready.remove(&(scene, s, role)) {
                    Some(v) => v,
                    None => {
                        let t = Instant::now();
                        let (tr, u, (tc, _)) = network(cache, code, bench.setup(scene), cfg, role, s, hooks)?;
                        t_collect += tc;
                        t_train += t.elapsed().as_secs_f64() - tc;
                        (tr, u)
                    }
                });
            }
            let cell = bench.cell(scene, s, nets)?;
            out.cells.push((scene, s, bench.info(scene, s, &cell)));
            (hooks.stage)(&format!("{name}: {} {} (seed {s})", jobs.len(), B::WHAT));
            let t = Instant::now();
            let done = AtomicUsize::new(0);
            let total = jobs.len();
            let results: Vec<Result<B::Record>> = crate::par::map_with_worker(
                jobs.len(),
                || None::<B::Worker>,
                |state, i| {
                    let (p, m) = jobs[i];
                    let unit = bench.unit(scene, &cell, s, p, m);
                    let mut rollout = || -> Result<B::Record> {
                        if state.is_none() {
                            *state = Some(bench.worker(scene)?);
                        }
                        let Some(w) = state.as_mut() else { unreachable!() };
                        bench.episode(w, scene, &cell, s, p, m)
                    };
                    let mut ran = false;
                    let ep = cache.get_or_build(&unit, || {
                        ran = true;
                        rollout().map(Stored)
                    })?;
                    if bench.replays_cached() && !ran && rollout()? != ep.0 {
                        return Err(Error::Invalid(format!(
                            "{}: replaying the cached episode to draw it gave another result; the cache ({}) was \
                             made by other code or inputs: remove it and rerun",
                            unit.id,
                            cache.dir(&unit).display()
                        )));
                    }
                    (hooks.episode)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    Ok(ep.0)
                },
            );
            t_eval += t.elapsed().as_secs_f64();
            for r in results {
                out.records.push(r?);
            }
        }
    }
    if shard.is_some() {
        return Ok(None);
    }
    out.stages = vec![("collect".into(), t_collect), ("train".into(), t_train), ("evaluate".into(), t_eval)];
    Ok(Some(out))
}

/// How a run's test poses came to be, the same for every bench: the reading they were drawn
/// under, what each scene's draw replaced, D's coverage of their first views, and the task space
/// (its centre defines the report's rings). Built once per run by [`TestSet::of`].
#[derive(Debug, Clone)]
pub struct TestSet {
    /// Where the poses were drawn from.
    pub pose_range: crate::tasks::poses::PoseRange,
    /// Per scene (in order): the redrawn (impossible) poses by reason.
    pub redrawn: Vec<Vec<(String, usize)>>,
    /// Per scene: draws replaced because the object stuck out of the task space.
    pub outside: Vec<usize>,
    /// Per scene: test first views outside D's support ([`crate::bench::approach::uncovered`]).
    pub uncovered: Vec<usize>,
    /// The task space the poses were drawn over.
    pub task_space: crate::sim::settings::TaskSpace,
    /// D's start sampling.
    pub d_start: crate::learn::collect::DStart,
}

impl TestSet {
    /// The test set of scenes `drawn` (each setup with its drawn poses), under `cfg`.
    pub fn of<'a>(
        cfg: &Config,
        pose_range: crate::tasks::poses::PoseRange,
        drawn: impl Iterator<Item = (&'a dyn Setup, &'a crate::tasks::poses::DrawnPoses)>,
    ) -> TestSet {
        let mut t = TestSet {
            pose_range,
            redrawn: Vec::new(),
            outside: Vec::new(),
            uncovered: Vec::new(),
            task_space: cfg.task_space.clone(),
            d_start: cfg.collect.d_start,
        };
        for (setup, d) in drawn {
            t.redrawn.push(d.redrawn.clone());
            t.outside.push(d.outside);
            t.uncovered.push(crate::bench::approach::uncovered(&cfg.collect, &cfg.task_space, setup, &d.poses));
        }
        t
    }

    /// What a report says of them, for `scenes` (in order) with `poses` each.
    pub fn report(&self, scenes: &[String], poses: usize) -> crate::report::TestPoses {
        crate::report::TestPoses::new(self.pose_range, scenes, &self.redrawn, &self.outside).with_coverage(
            self.d_start.name(),
            &self.uncovered,
            poses,
        )
    }
}
