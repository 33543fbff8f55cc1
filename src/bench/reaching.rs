//! `bench reaching`: the paper's target-reaching experiment (§IV-B, Table I) in simulation.
//!
//! Per object: f is trained on D (cached), 5 test poses are drawn (seeded; object position
//! uniform over the task space, yaw uniform within ±45° of the training pose; the same poses for
//! every method), and each of the eleven estimators runs its own approach from 50 cm above the
//! task-space centre (start yaw = the bottleneck's training yaw) down to the bottleneck height.
//! The error is measured between the final (settled) tcp pose and the true bottleneck:
//! position = 3-D distance in mm (its horizontal part is reported too), orientation = yaw
//! difference in degrees. Mean / min / max are taken per object over its poses, then averaged
//! over objects, as in the paper.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bench::approach::{approach, ApproachOptions, Predictor};
use crate::bench::report::{csv_field, write_atomic, Provenance};
use crate::bench::Hooks;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::{Method, Pose2, Sigma3, Summary};
use crate::learn::collect::{load_or_collect, Setup};
use crate::learn::dataset::Kind;
use crate::learn::setups::ReachSetup;
use crate::learn::train::{load_or_train, Trained};
use crate::sim::pose::{reach_error, vertical, xyz_yaw, yaw_of, Pose};
use crate::sim::{Camera, World};
use crate::tasks::reach::{self, ReachObject};

/// The paper's Table I: (method, pos mean/min/max mm, ori mean/min/max deg).
pub const PAPER: [(&str, [f64; 3], [f64; 3]); 11] = [
    ("Oracle", [0.3, 0.1, 0.7], [0.0, 0.0, 0.1]),
    ("First Image", [13.9, 3.7, 25.7], [9.0, 1.3, 17.7]),
    ("Best Image (Dropout)", [4.9, 2.3, 8.2], [6.4, 2.5, 10.7]),
    ("Best Image (Predicted)", [13.6, 5.5, 24.9], [12.0, 4.6, 24.2]),
    ("Visual Servoing", [5.7, 3.4, 8.9], [6.6, 3.1, 11.3]),
    ("Batch (Prior)", [5.2, 1.9, 9.8], [5.8, 2.0, 10.4]),
    ("Batch (Dropout)", [7.5, 2.9, 12.7], [5.9, 1.2, 12.1]),
    ("Batch (Predicted)", [5.8, 2.3, 10.2], [6.4, 2.2, 11.3]),
    ("Filtering (Prior)", [5.2, 1.9, 9.5], [5.7, 1.8, 10.6]),
    ("Filtering (Dropout)", [7.6, 3.1, 12.5], [6.2, 1.7, 12.7]),
    ("Filtering (Predicted)", [5.8, 2.5, 11.0], [6.9, 2.3, 12.8]),
];

/// Options of the reaching bench.
#[derive(Debug, Clone)]
pub struct ReachingOptions {
    /// Registered objects to run (default: all seven).
    pub objects: Vec<String>,
    /// Users' own object files (MJCF, see `ReachObject::from_object_file`).
    pub object_files: Vec<PathBuf>,
    /// Test poses per object (the paper: 5).
    pub poses: usize,
    /// Seed of bottlenecks, datasets, training, test poses and dropout masks.
    pub seed: u64,
    /// Methods to run (default: all eleven).
    pub methods: Vec<Method>,
    /// MC-dropout samples K (default 50).
    pub mc_samples: usize,
    /// Output directory of the four result files.
    pub out: PathBuf,
    /// Cache directory.
    pub cache: PathBuf,
}

/// One approach.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Episode {
    /// Object name.
    pub object: String,
    /// Method name (Table I).
    pub method: String,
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

/// Mean / min / max.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Mmm {
    /// Mean.
    pub mean: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl From<Summary> for Mmm {
    fn from(s: Summary) -> Mmm {
        Mmm { mean: s.mean, min: s.min, max: s.max }
    }
}

/// One row of Table I.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodRow {
    /// Method name.
    pub name: String,
    /// Position error, mm (3-D).
    pub pos_mm: Mmm,
    /// Orientation error, degrees.
    pub ori_deg: Mmm,
    /// Horizontal position error, mm.
    pub hpos_mm: Mmm,
}

/// A paper finding and whether the simulation reproduces it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Finding {
    /// The claim.
    pub claim: String,
    /// Whether it holds here.
    pub holds: bool,
    /// The numbers that decide it.
    pub evidence: String,
}

/// Per-object validation errors of f.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// Name.
    pub name: String,
    /// Samples in D.
    pub dataset_samples: usize,
    /// f's validation RMS error x, y (mm), yaw (deg).
    pub val_rms: [f64; 3],
    /// Bottleneck in the object frame (x, y, z m, yaw rad).
    pub bottleneck_object_frame: [f64; 4],
}

/// The whole result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReachingReport {
    /// Where it came from.
    pub provenance: Provenance,
    /// Objects, in order.
    pub objects: Vec<String>,
    /// Test poses per object.
    pub poses_per_object: usize,
    /// Table I rows, simulated.
    pub methods: Vec<MethodRow>,
    /// Table I rows, the paper's.
    pub paper: Vec<MethodRow>,
    /// The paper's findings, checked.
    pub findings: Vec<Finding>,
    /// f's validation errors per object.
    pub object_info: Vec<ObjectInfo>,
    /// Every approach.
    pub episodes: Vec<Episode>,
}

/// Seeded test poses of one object: (x, y, yaw) over the task space, yaw ±45° of training.
pub fn test_poses(cfg: &Config, name: &str, n: usize, seed: u64, margin: f64) -> Vec<[f64; 3]> {
    let ts = &cfg.task_space;
    let mut rng = ChaCha8Rng::seed_from_u64(crate::cli_seed(seed, name) ^ 0x7E57);
    let h = (ts.size / 2.0 - margin).max(0.0);
    (0..n)
        .map(|_| {
            [
                ts.center_x + if h > 0.0 { rng.gen_range(-h..=h) } else { 0.0 },
                ts.center_y + if h > 0.0 { rng.gen_range(-h..=h) } else { 0.0 },
                rng.gen_range(-45f64.to_radians()..=45f64.to_radians()),
            ]
        })
        .collect()
}

struct Job {
    obj: usize,
    pose: usize,
    method: Method,
}

/// Runs the bench and writes the four files into `opts.out`.
pub fn run(cfg: &Config, opts: &ReachingOptions, hooks: &Hooks) -> Result<ReachingReport> {
    let t0 = Instant::now();
    if opts.poses == 0 {
        return Err(Error::Invalid("--poses must be at least 1".into()));
    }
    let mut objects: Vec<ReachObject> = opts.objects.iter().map(|n| ReachObject::named(n)).collect::<Result<_>>()?;
    for f in &opts.object_files {
        objects.push(ReachObject::from_object_file(f)?);
    }
    if objects.is_empty() {
        return Err(Error::Invalid("no objects to run; pass --objects or --object".into()));
    }
    let mut prov = Provenance::new(cfg, opts.seed);
    // Stage 1 + 2: datasets and networks, object by object.
    let (mut t_collect, mut t_train) = (0.0, 0.0);
    let mut setups = Vec::new();
    let mut nets: Vec<Trained> = Vec::new();
    let mut infos = Vec::new();
    for obj in objects {
        let name = obj.name().to_string();
        let setup = ReachSetup::new(obj, cfg, crate::cli_seed(opts.seed, &name))?;
        (hooks.stage)(&format!("{name}: dataset D"));
        let t = Instant::now();
        let (ds, _) = load_or_collect(&setup, cfg, Kind::D, opts.seed, &opts.cache, hooks.collect)?;
        t_collect += t.elapsed().as_secs_f64();
        (hooks.stage)(&format!("{name}: training f"));
        let t = Instant::now();
        let (tr, _) = load_or_train(&ds, &cfg.train, opts.seed, &name, "f", &opts.cache, hooks.epoch)?;
        t_train += t.elapsed().as_secs_f64();
        let w = setup.new_world(cfg)?;
        let b_obj = reach::object_pose(&w)?.inverse() * setup.bottleneck();
        let v = tr.info.val;
        infos.push(ObjectInfo {
            name: name.clone(),
            dataset_samples: ds.len(),
            val_rms: [v.rms_x * 1e3, v.rms_y * 1e3, v.rms_yaw.to_degrees()],
            bottleneck_object_frame: xyz_yaw(&b_obj),
        });
        setups.push((setup, b_obj));
        nets.push(tr);
    }
    // Stage 3: evaluation, parallel over (object, pose, method).
    (hooks.stage)("evaluating");
    let t = Instant::now();
    let methods = if opts.methods.is_empty() { Method::all().to_vec() } else { opts.methods.clone() };
    let margins: Vec<f64> = setups
        .iter()
        .map(|(s, _)| s.new_world(cfg).and_then(|w| reach::footprint(&w)).map(|f| f.radius()).unwrap_or(0.0))
        .collect();
    let poses: Vec<Vec<[f64; 3]>> =
        setups.iter().zip(&margins).map(|((s, _), m)| test_poses(cfg, &s.name(), opts.poses, opts.seed, *m)).collect();
    let mut jobs = Vec::new();
    for o in 0..setups.len() {
        for p in 0..opts.poses {
            for &m in &methods {
                jobs.push(Job { obj: o, pose: p, method: m });
            }
        }
    }
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let results: Vec<Result<Episode>> = jobs
        .par_iter()
        .map_init(
            || None::<(usize, World, Camera)>,
            |state, job| {
                let (setup, b_obj) = &setups[job.obj];
                if state.as_ref().map(|s| s.0) != Some(job.obj) {
                    let w = setup.new_world(cfg)?;
                    let c = Camera::wrist(w.model(), &w.arm, cfg.camera.wrist_size)?;
                    *state = Some((job.obj, w, c));
                }
                let Some((_, world, cam)) = state.as_mut() else { unreachable!() };
                let r =
                    run_episode(cfg, setup, b_obj, &nets[job.obj], &poses[job.obj][job.pose], job, opts, world, cam);
                (hooks.episode)(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                r
            },
        )
        .collect();
    let episodes: Vec<Episode> = results.into_iter().collect::<Result<_>>()?;
    let t_eval = t.elapsed().as_secs_f64();
    prov.stages = vec![("collect".into(), t_collect), ("train".into(), t_train), ("evaluate".into(), t_eval)];
    prov.wall_time_s = t0.elapsed().as_secs_f64();
    let names: Vec<String> = setups.iter().map(|(s, _)| s.name()).collect();
    let rows = table(&episodes, &names, &methods);
    let paper = PAPER
        .iter()
        .map(|(n, p, o)| MethodRow {
            name: n.to_string(),
            pos_mm: Mmm { mean: p[0], min: p[1], max: p[2] },
            ori_deg: Mmm { mean: o[0], min: o[1], max: o[2] },
            hpos_mm: Mmm { mean: f64::NAN, min: f64::NAN, max: f64::NAN },
        })
        .collect();
    let findings = findings(&rows);
    let report = ReachingReport {
        provenance: prov,
        objects: names,
        poses_per_object: opts.poses,
        methods: rows,
        paper,
        findings,
        object_info: infos,
        episodes,
    };
    write(&report, &opts.out)?;
    Ok(report)
}

#[allow(clippy::too_many_arguments)]
fn run_episode(
    cfg: &Config,
    setup: &ReachSetup,
    b_obj: &Pose,
    trained: &Trained,
    pose: &[f64; 3],
    job: &Job,
    opts: &ReachingOptions,
    world: &mut World,
    cam: &mut Camera,
) -> Result<Episode> {
    world.reset();
    reach::set_object_pose(world, pose[0], pose[1], pose[2])?;
    let truth = reach::object_pose(world)? * b_obj;
    let ts = &cfg.task_space;
    let start_yaw = yaw_of(&setup.bottleneck().rotation);
    let start = vertical(ts.center_x, ts.center_y, ts.start_height, start_yaw);
    world.teleport(&start)?;
    world.settle();
    let v = trained.info.val;
    let prior = Sigma3::new(v.rms_x.max(1e-4), v.rms_y.max(1e-4), v.rms_yaw.max(1e-4));
    let mut est = job.method.build(prior);
    est.reset();
    let tp = xyz_yaw(&truth);
    est.set_truth(Pose2::new(tp[0], tp[1], tp[3]));
    let mut rng = ChaCha8Rng::seed_from_u64(crate::cli_seed(
        opts.seed,
        &format!("{}/{}/{}", setup.name(), job.pose, job.method.name()),
    ));
    let predictor = Predictor { trained, mc_samples: opts.mc_samples };
    let opt = ApproachOptions {
        start,
        height: truth.translation.z,
        max_steps: (60.0 * cfg.sim.control_hz) as usize,
        bounds: ApproachOptions::bounds_around(ts, 0.1),
    };
    let r = approach(world, cam, &predictor, est.as_mut(), &opt, &mut rng)?;
    let f = xyz_yaw(&r.tcp);
    let (pos_mm, hpos_mm, ori_deg) = reach_error(&f, &tp);
    Ok(Episode {
        object: setup.name(),
        method: job.method.name().to_string(),
        pose: job.pose,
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

/// Table I: per object mean/min/max over its poses, then averaged over objects.
pub fn table(episodes: &[Episode], objects: &[String], methods: &[Method]) -> Vec<MethodRow> {
    methods
        .iter()
        .map(|m| {
            let per = |f: &dyn Fn(&Episode) -> f64| -> Mmm {
                let sums: Vec<Summary> = objects
                    .iter()
                    .filter_map(|o| {
                        let v: Vec<f64> =
                            episodes.iter().filter(|e| &e.object == o && e.method == m.name()).map(f).collect();
                        Summary::of(&v)
                    })
                    .collect();
                Summary::average(&sums).map(Mmm::from).unwrap_or(Mmm { mean: f64::NAN, min: f64::NAN, max: f64::NAN })
            };
            MethodRow {
                name: m.name().to_string(),
                pos_mm: per(&|e| e.pos_mm),
                ori_deg: per(&|e| e.ori_deg),
                hpos_mm: per(&|e| e.hpos_mm),
            }
        })
        .collect()
}

fn row<'a>(rows: &'a [MethodRow], name: &str) -> Option<&'a MethodRow> {
    rows.iter().find(|r| r.name == name)
}

/// The paper's three Table I findings, decided on the mean errors.
pub fn findings(rows: &[MethodRow]) -> Vec<Finding> {
    let mut out = Vec::new();
    let get = |n: &str| row(rows, n).map(|r| (r.pos_mm.mean, r.ori_deg.mean));
    if let (Some(vs), Some(bp), Some(fp)) = (get("Visual Servoing"), get("Batch (Prior)"), get("Filtering (Prior)")) {
        let holds = bp.0 < vs.0 && fp.0 < vs.0 && bp.1 < vs.1 && fp.1 < vs.1;
        out.push(Finding {
            claim: "Fusing predictions (Batch / Filtering with Prior) beats Visual Servoing".into(),
            holds,
            evidence: format!(
                "mean position / orientation error: Visual Servoing {:.1} mm / {:.1}°, Batch (Prior) {:.1} mm / {:.1}°, Filtering (Prior) {:.1} mm / {:.1}° (paper: 5.7/6.6, 5.2/5.8, 5.2/5.7)",
                vs.0, vs.1, bp.0, bp.1, fp.0, fp.1
            ),
        });
    }
    let fam = |f: &str| -> Option<[(f64, f64); 3]> {
        Some([get(&format!("{f} (Prior)"))?, get(&format!("{f} (Dropout)"))?, get(&format!("{f} (Predicted)"))?])
    };
    if let (Some(b), Some(f)) = (fam("Batch"), fam("Filtering")) {
        let holds = b[0].0 < b[1].0 && b[0].0 < b[2].0 && f[0].0 < f[1].0 && f[0].0 < f[2].0;
        out.push(Finding {
            claim: "A constant Prior uncertainty beats Dropout and Predicted (mean position error, Batch and Filtering)".into(),
            holds,
            evidence: format!(
                "Batch: Prior {:.1}, Dropout {:.1}, Predicted {:.1} mm; Filtering: Prior {:.1}, Dropout {:.1}, Predicted {:.1} mm (paper: 5.2, 7.5, 5.8; 5.2, 7.6, 5.8)",
                b[0].0, b[1].0, b[2].0, f[0].0, f[1].0, f[2].0
            ),
        });
        let diff = (0..3).map(|i| f[i].0 - b[i].0).sum::<f64>() / 3.0;
        out.push(Finding {
            claim: "Filtering is at least as good as Batch (mean position error averaged over the three uncertainties, within 0.1 mm)".into(),
            holds: diff <= 0.1,
            evidence: format!(
                "Filtering − Batch: Prior {:+.2}, Dropout {:+.2}, Predicted {:+.2} mm, average {:+.2} mm (paper: +0.0, +0.1, +0.0)",
                f[0].0 - b[0].0,
                f[1].0 - b[1].0,
                f[2].0 - b[2].0,
                diff
            ),
        });
    }
    out
}

fn fmt(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.1}")
    }
}

/// Writes reaching.md, .csv, .tex and .json into `out`.
pub fn write(r: &ReachingReport, out: &std::path::Path) -> Result<()> {
    // Markdown.
    let mut md = String::new();
    md.push_str("# Table I in simulation: target reaching\n\n");
    md.push_str(&r.provenance.markdown());
    md.push_str(&format!(
        "\n{} objects ({}) × {} poses × {} methods. Error between the final tcp pose and the true (artificial) \
         bottleneck: position = 3-D distance in mm, orientation = yaw difference in degrees. Mean, min and max are \
         computed per object over its poses, then averaged over objects (as in the paper). *paper* columns: Johns, \
         ICRA 2021, Table I (real robot, 7 other objects).\n\n",
        r.objects.len(),
        r.objects.join(", "),
        r.poses_per_object,
        r.methods.len()
    ));
    md.push_str("| Method | Pos mean | *paper* | Ori mean | *paper* | Pos min | *paper* | Ori min | *paper* | Pos max | *paper* | Ori max | *paper* | Horiz. pos mean |\n");
    md.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    for m in &r.methods {
        let p = r.paper.iter().find(|p| p.name == m.name);
        let pv = |f: &dyn Fn(&MethodRow) -> f64| p.map(|p| fmt(f(p))).unwrap_or_else(|| "–".into());
        md.push_str(&format!(
            "| {} | {} | *{}* | {} | *{}* | {} | *{}* | {} | *{}* | {} | *{}* | {} | *{}* | {} |\n",
            m.name,
            fmt(m.pos_mm.mean),
            pv(&|p| p.pos_mm.mean),
            fmt(m.ori_deg.mean),
            pv(&|p| p.ori_deg.mean),
            fmt(m.pos_mm.min),
            pv(&|p| p.pos_mm.min),
            fmt(m.ori_deg.min),
            pv(&|p| p.ori_deg.min),
            fmt(m.pos_mm.max),
            pv(&|p| p.pos_mm.max),
            fmt(m.ori_deg.max),
            pv(&|p| p.ori_deg.max),
            fmt(m.hpos_mm.mean),
        ));
    }
    md.push_str("\n## The paper's findings\n\n");
    for f in &r.findings {
        md.push_str(&format!(
            "- **{}** — {}: {}\n",
            if f.holds { "holds" } else { "does not hold" },
            f.claim,
            f.evidence
        ));
    }
    md.push_str("\n## f per object\n\n| object | D samples | validation RMS x (mm) | y (mm) | yaw (°) |\n| --- | ---: | ---: | ---: | ---: |\n");
    for o in &r.object_info {
        md.push_str(&format!(
            "| {} | {} | {:.1} | {:.1} | {:.1} |\n",
            o.name, o.dataset_samples, o.val_rms[0], o.val_rms[1], o.val_rms[2]
        ));
    }
    md.push_str("\n## Wall time by stage\n\n");
    for (s, t) in &r.provenance.stages {
        md.push_str(&format!("- {s}: {t:.0} s\n"));
    }
    md.push_str(&format!("- total: {:.0} s\n", r.provenance.wall_time_s));
    write_atomic(&out.join("reaching.md"), md.as_bytes())?;
    // CSV.
    let mut csv = r.provenance.comment("#");
    csv.push_str("object,method,pose,object_x,object_y,object_yaw_deg,bottleneck_x,bottleneck_y,bottleneck_z,bottleneck_yaw_deg,final_x,final_y,final_z,final_yaw_deg,pos_err_mm,hpos_err_mm,ori_err_deg,steps,predictions\n");
    for e in &r.episodes {
        csv.push_str(&format!(
            "{},{},{},{:.5},{:.5},{:.3},{:.5},{:.5},{:.5},{:.3},{:.5},{:.5},{:.5},{:.3},{:.3},{:.3},{:.3},{},{}\n",
            csv_field(&e.object),
            csv_field(&e.method),
            e.pose,
            e.object_pose[0],
            e.object_pose[1],
            e.object_pose[2].to_degrees(),
            e.bottleneck[0],
            e.bottleneck[1],
            e.bottleneck[2],
            e.bottleneck[3].to_degrees(),
            e.final_tcp[0],
            e.final_tcp[1],
            e.final_tcp[2],
            e.final_tcp[3].to_degrees(),
            e.pos_mm,
            e.hpos_mm,
            e.ori_deg,
            e.steps,
            e.predictions
        ));
    }
    write_atomic(&out.join("reaching.csv"), csv.as_bytes())?;
    // TeX (booktabs, the paper's layout).
    let mut tex = r.provenance.comment("%");
    tex.push_str("\\begin{tabular}{lcccccc}\n\\toprule\n & \\multicolumn{2}{c}{Mean Error} & \\multicolumn{2}{c}{Min Error} & \\multicolumn{2}{c}{Max Error}\\\\\n\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\nEstimation Method & Pos & Ori & Pos & Ori & Pos & Ori \\\\\n\\midrule\n");
    for m in &r.methods {
        tex.push_str(&format!(
            "{} & {} & {} & {} & {} & {} & {} \\\\\n",
            m.name,
            fmt(m.pos_mm.mean),
            fmt(m.ori_deg.mean),
            fmt(m.pos_mm.min),
            fmt(m.ori_deg.min),
            fmt(m.pos_mm.max),
            fmt(m.ori_deg.max)
        ));
    }
    tex.push_str("\\bottomrule\n\\end{tabular}\n");
    write_atomic(&out.join("reaching.tex"), tex.as_bytes())?;
    let json = serde_json::to_vec_pretty(r).map_err(|e| Error::Invalid(e.to_string()))?;
    write_atomic(&out.join("reaching.json"), &json)
}
