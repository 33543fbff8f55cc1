//! The work units of a benchmark run and their keys: a dataset (scene, kind, seed), a network
//! (scene, role, seed, dataset) and an episode (scene, seed, pose, method), each stored in the
//! one [`Cache`].
//!
//! A unit's key hashes its configuration section, the keys of the units it is built from, the
//! fingerprint of the scene's files ([`Setup::fingerprint`]: scene XML, shared scene parts,
//! textures, meshes, the demo or the user's object file) and the sha256 of the source files
//! whose code shapes it ([`Code`], from `build.rs`):
//! - every unit: the simulation and task machinery ([`SIM_CODE`]) and the scene's own file
//!   (`src/tasks/plug.rs` for plug; `src/tasks/reach.rs` for the reaching objects);
//! - datasets also [`COLLECT_CODE`]; networks [`LEARN_CODE`] (and their dataset's key);
//! - episodes [`LEARN_CODE`], [`EVAL_CODE`] and their bench's runner (`src/bench/imitation.rs` or
//!   `src/bench/reaching.rs`), plus the keys of the networks they use.
//!
//! So editing plug's scene, demo or task file rebuilds plug's units and no other task's, and the
//! report writers (`src/report/`), the command line and the configuration code invalidate none.

use crate::bench::Hooks;
use crate::cache::{Artefact, Cache, Unit};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimate::registry::MethodSpec;
use crate::hash::sha256_hex;
use crate::learn::dataset::{Dataset, Kind};
use crate::learn::train::{train, Trained};
use crate::sim::pose::yaw_of;
use crate::tasks::setup::Setup;

mod generated {
    include!(concat!(env!("OUT_DIR"), "/code_fingerprints.rs"));
}

/// Code that shapes every unit: the simulation, the shared task machinery, the sub-seeds.
pub const SIM_CODE: &[&str] = &[
    "src/sim/",
    "src/hash.rs",
    "src/seeds.rs",
    "src/tasks/conditions.rs",
    "src/tasks/demo.rs",
    "src/tasks/env.rs",
    "src/tasks/episode.rs",
    "src/tasks/poses.rs",
    "src/tasks/script.rs",
    "src/tasks/setup.rs",
];
/// Code that shapes datasets: self-supervised collection and the dataset format.
pub const COLLECT_CODE: &[&str] = &["src/learn/collect.rs", "src/learn/dataset.rs"];
/// Code that shapes networks (training) and what they predict (inference).
pub const LEARN_CODE: &[&str] = &[
    "src/learn/net.rs",
    "src/learn/adam.rs",
    "src/learn/conv/",
    "src/learn/kernels/",
    "src/learn/train.rs",
    "src/learn/uncertainty.rs",
];
/// Code that shapes every episode: the estimator trait and pose math, the approach, and the keys
/// themselves. Each method's own files (its registry line's `code`) are added per episode, so
/// editing one estimator reruns only its rows, and the registry file is in no key (adding a
/// method builds only its episodes).
pub const EVAL_CODE: &[&str] = &[
    "src/estimate/mod.rs",
    "src/estimate/pose.rs",
    "src/bench/approach.rs",
    "src/bench/engine.rs",
    "src/bench/units.rs",
];

/// Source files in no unit's key, each for a reason: what they compute is keyed by value (the
/// configuration), does not change any unit's bytes (storage, threads, reports, the command
/// line), or is a registry whose entries key their own files. Every other file under `src/` must
/// be in a code list above, a scene's own file or a method's (a unit test checks that each file
/// is classified, so a new file cannot silently escape the keys).
pub const KEYLESS: &[&str] = &[
    "src/lib.rs",
    "src/main.rs",
    "src/error.rs",
    "src/cache.rs",
    "src/files.rs",
    "src/paths.rs",
    "src/validate.rs",
    "src/config.rs",
    // The step-able environments of the Python package: they run no cached unit.
    "src/envs.rs",
    "src/par.rs",
    "src/cli/",
    "src/report/",
    "src/bench/mod.rs",
    "src/bench/plan.rs",
    "src/bench/observe.rs",
    "src/bench/video.rs",
    "src/bench/ablation.rs",
    "src/estimate/registry.rs",
    "src/estimate/stats.rs",
    "src/learn/mod.rs",
    "src/tasks/mod.rs",
];

/// The sha256 of source files, by path relative to the crate root.
#[derive(Debug, Clone, Copy)]
pub struct Code<'a> {
    files: &'a [(&'a str, &'a str)],
}

impl Code<'static> {
    /// The source this binary was built from.
    pub fn built() -> Code<'static> {
        Code { files: generated::FILES }
    }
}

impl<'a> Code<'a> {
    /// A table of (path, sha256), e.g. a modified copy of [`Code::built`]'s in a test.
    pub fn from_table(files: &'a [(&'a str, &'a str)]) -> Code<'a> {
        Code { files }
    }

    /// Every (path, sha256) of the table.
    pub fn files(&self) -> &'a [(&'a str, &'a str)] {
        self.files
    }

    /// The fingerprint of the files matching any of `patterns` (a path ending in `/` matches
    /// everything below it; otherwise the path itself). A pattern that matches nothing is an
    /// error in the harness, caught by the unit tests.
    pub fn fingerprint<S: AsRef<str>>(&self, patterns: &[S]) -> String {
        let mut text = String::new();
        for (path, sum) in self.files {
            if patterns.iter().any(|p| {
                let p = p.as_ref();
                if p.ends_with('/') {
                    path.starts_with(p)
                } else {
                    *path == p
                }
            }) {
                text.push_str(path);
                text.push(' ');
                text.push_str(sum);
                text.push('\n');
            }
        }
        sha256_hex(text.as_bytes())[..16].to_string()
    }

    /// The `.rs` files under `root/src/` whose text differs from this table (changed, missing or
    /// new), e.g. a binary run against a checkout it was not built from.
    pub fn differences_on_disk(&self, root: &std::path::Path) -> Vec<String> {
        fn walk(root: &std::path::Path, dir: &std::path::Path, out: &mut Vec<String>) {
            let Ok(rd) = std::fs::read_dir(dir) else { return };
            for p in rd.flatten().map(|e| e.path()) {
                if p.is_dir() {
                    walk(root, &p, out);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    if let Ok(rel) = p.strip_prefix(root) {
                        out.push(rel.to_string_lossy().replace('\\', "/"));
                    }
                }
            }
        }
        let mut on_disk = Vec::new();
        walk(root, &root.join("src"), &mut on_disk);
        let mut out: Vec<String> = self
            .files
            .iter()
            .filter(|(p, sum)| std::fs::read(root.join(p)).map(|b| sha256_hex(&b) != *sum).unwrap_or(true))
            .map(|(p, _)| p.to_string())
            .collect();
        out.extend(on_disk.into_iter().filter(|p| !self.files.iter().any(|(f, _)| f == p)));
        out.sort();
        out
    }
}

fn patterns(groups: &[&[&str]], extra: Vec<String>) -> Vec<String> {
    groups.iter().flat_map(|g| g.iter().map(|s| s.to_string())).chain(extra).collect()
}

/// The dataset unit `kind` of `setup` for training seed `seed`.
pub fn dataset_unit(code: Code, setup: &dyn Setup, cfg: &Config, kind: Kind, seed: u64) -> Unit {
    let b = setup.bottleneck();
    let t = b.translation.vector;
    // Only this dataset's own settings (`trajectories_d` and `d_*` for D): E's do not change D.
    let own = match kind {
        Kind::D => "d",
        Kind::E => "e",
    };
    let mut collect = serde_json::to_value(&cfg.collect).unwrap_or(serde_json::Value::Null);
    if let Some(c) = collect.as_object_mut() {
        c.retain(|k, _| k.starts_with(&format!("{own}_")) || *k == format!("trajectories_{own}"));
    }
    let inputs = serde_json::json!({
        "scene": setup.name(),
        "fingerprint": setup.fingerprint(),
        "bottleneck": [t.x, t.y, t.z, yaw_of(&b.rotation)],
        "seed": seed,
        "collect": collect,
        "sim": cfg.sim,
        "motion": cfg.motion,
        "ik": cfg.ik,
        "realism": cfg.realism,
        "wrist_size": cfg.camera.wrist_size,
        "input": cfg.train.net.input,
        "task_space": cfg.task_space,
        "code": code.fingerprint(&patterns(&[SIM_CODE, COLLECT_CODE], setup.code())),
    });
    Unit::new("datasets", &setup.name(), &format!("{}-s{seed}", kind.name()), inputs)
}

/// The network unit `role` ("f" on D, "g" on E) trained on `dataset` with seed `seed`.
pub fn network_unit(code: Code, scene: &str, role: &str, dataset: &Unit, cfg: &Config, seed: u64) -> Unit {
    let inputs = serde_json::json!({
        "dataset": dataset.key,
        "train": cfg.train,
        "role": role,
        "seed": seed,
        "code": code.fingerprint(LEARN_CODE),
    });
    Unit::new("nets", scene, &format!("{role}-s{seed}"), inputs)
}

/// An episode unit of `bench` ("imitation" or "reaching"): `method` on test pose `pose` with the
/// networks of training seed `seed`; `what` holds whatever else determines it (the object pose,
/// the method's settings).
#[allow(clippy::too_many_arguments)]
pub fn episode_unit(
    code: Code,
    bench: &str,
    setup: &dyn Setup,
    cfg: &Config,
    method: &str,
    estimator: &MethodSpec,
    seed: u64,
    pose: usize,
    nets: &[&Unit],
    what: serde_json::Value,
) -> Unit {
    let runner = format!("src/bench/{bench}.rs");
    let own: Vec<String> =
        [setup.code(), vec![runner], estimator.code.iter().map(|s| s.to_string()).collect()].concat();
    let mut inputs = serde_json::json!({
        "bench": bench,
        "scene": setup.name(),
        "fingerprint": setup.fingerprint(),
        "method": method,
        // The estimator's registry line (its files are in `code`).
        "estimator": { "slug": estimator.slug, "name": estimator.name, "sigma": estimator.sigma },
        "seed": seed,
        "pose": pose,
        "nets": nets.iter().map(|u| u.key.clone()).collect::<Vec<_>>(),
        "sim": cfg.sim,
        "motion": cfg.motion,
        "ik": cfg.ik,
        "realism": cfg.realism,
        "camera": cfg.camera,
        "task_space": cfg.task_space,
        "what": what,
        "code": code.fingerprint(&patterns(&[SIM_CODE, LEARN_CODE, EVAL_CODE], own)),
    });
    // A user method's own code and state (the registry's lines key their files in `code`).
    if let Some(fp) = estimator.fingerprint {
        inputs["estimator"]["user"] = serde_json::Value::from(fp);
    }
    Unit::new("episodes", &setup.name(), &format!("{method}-s{seed}-p{pose:03}"), inputs)
}

/// Which dataset a network role trains on.
pub fn kind_of(role: &str) -> Result<Kind> {
    match role {
        "f" => Ok(Kind::D),
        "g" => Ok(Kind::E),
        other => Err(Error::Invalid(format!("unknown network '{other}'; use f (trained on D) or g (on E)"))),
    }
}

/// The trajectories `cfg` collects into a dataset of `kind`.
pub fn trajectories(cfg: &Config, kind: Kind) -> usize {
    match kind {
        Kind::D => cfg.collect.trajectories_d,
        Kind::E => cfg.collect.trajectories_e,
    }
}

/// The dataset `kind` of `setup` for seed `seed`, from the cache or collected.
pub fn dataset(
    cache: &Cache,
    code: Code,
    setup: &dyn Setup,
    cfg: &Config,
    kind: Kind,
    seed: u64,
    progress: crate::learn::collect::Progress,
) -> Result<Dataset> {
    let unit = dataset_unit(code, setup, cfg, kind, seed);
    cache.get_or_build(&unit, || {
        let n = trajectories(cfg, kind);
        let mut ds = crate::learn::collect::collect(setup, &cfg.collect_settings(), kind, n, seed, progress)?;
        ds.meta.key = unit.key.clone();
        ds.meta.inputs = unit.inputs.clone();
        Ok(ds)
    })
}

/// Timings of one [`network`] call, s: (collecting or reading its dataset, training or reading
/// the network).
pub type NetTimes = (f64, f64);

/// The network `role` of `setup` for training seed `seed` with its unit; its dataset is read or
/// collected only when the network itself must be trained.
pub fn network(
    cache: &Cache,
    code: Code,
    setup: &dyn Setup,
    cfg: &Config,
    role: &str,
    seed: u64,
    hooks: &Hooks,
) -> Result<(Trained, Unit, NetTimes)> {
    let kind = kind_of(role)?;
    let name = setup.name();
    let du = dataset_unit(code, setup, cfg, kind, seed);
    let nu = network_unit(code, &name, role, &du, cfg, seed);
    let t0 = std::time::Instant::now();
    let mut t_data = 0.0;
    let trained = cache.get_or_build(&nu, || {
        (hooks.stage)(&format!("{name}: dataset {} (seed {seed})", kind.name()));
        let total = trajectories(cfg, kind);
        let ds = dataset(cache, code, setup, cfg, kind, seed, &|k| (hooks.collect)(k, total))?;
        t_data = t0.elapsed().as_secs_f64();
        (hooks.stage)(&format!("{name}: training {role} (seed {seed})"));
        let mut t = train(&ds, &cfg.train, seed, &name, role, hooks.epoch)?;
        t.info.key = nu.key.clone();
        Ok(t)
    })?;
    let total = t0.elapsed().as_secs_f64();
    healthy(&trained, &name, role, cfg)?;
    Ok((trained, nu, (t_data, total - t_data)))
}

/// How far above its validation labels' spread a network's position error may lie before the
/// run calls it diverged: predicting the labels' mean scores 1, so 3 is far worse than learning
/// nothing.
pub const DIVERGED_SPREADS: f64 = 3.0;

/// The least position RMS (m) called diverged, whatever the spread: a smoke run's validation set
/// can be one trajectory whose labels barely vary (4.7 mm), while 25 cm is wrong anywhere in a
/// 40 cm task space.
pub const DIVERGED_FLOOR: f64 = 0.25;

/// The health check of a trained network: a validation error that is not finite, or above both
/// [`DIVERGED_SPREADS`] times the labels' spread and [`DIVERGED_FLOOR`], stops the run (no table is written from a
/// diverged network), naming the settings most likely at fault.
pub fn healthy(t: &Trained, scene: &str, role: &str, cfg: &Config) -> Result<()> {
    let v = &t.info.val;
    let rms = (v.rms_x.powi(2) + v.rms_y.powi(2)).sqrt() / 2f64.sqrt();
    if rms.is_finite() && v.rms_yaw.is_finite() && rms <= (DIVERGED_SPREADS * v.label_std_pos).max(DIVERGED_FLOOR) {
        return Ok(());
    }
    Err(Error::Invalid(format!(
        "{role} of {scene} diverged: its validation RMS error is {:.1} mm against a label spread of {:.1} mm \
         (predicting the mean would score the spread; the bound is 3 spreads, at least 25 cm); no table is written \
         from it. Lower train.adam.lr (now {}), \
         or check train.* and the dataset (collect.*)",
        rms * 1e3,
        v.label_std_pos * 1e3,
        cfg.train.adam.lr
    )))
}

/// Test images at the bottleneck height per scene and seed ([`crate::learn::collect::collect_at_h`]).
pub const AT_H_IMAGES: usize = 100;

/// f's and g's errors at the bottleneck height on the same held-out images.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AtH {
    /// Test images.
    pub n: usize,
    /// f's RMS error: x mm, y mm, yaw °.
    pub f: [f64; 3],
    /// g's.
    pub g: [f64; 3],
    /// f's mean horizontal position error, mm.
    pub f_pos_mm: f64,
    /// g's.
    pub g_pos_mm: f64,
}

fn rms_mm_deg(v: &crate::learn::train::ValErrors) -> [f64; 3] {
    [v.rms_x * 1e3, v.rms_y * 1e3, v.rms_yaw.to_degrees()]
}

/// f and g of one scene and seed, measured on [`AT_H_IMAGES`] held-out views at h (their own
/// unit: keyed by both networks, so it follows either). Neither network saw these images.
pub fn at_h(
    cache: &Cache,
    code: Code,
    setup: &dyn Setup,
    cfg: &Config,
    seed: u64,
    f: (&Trained, &Unit),
    g: (&Trained, &Unit),
) -> Result<AtH> {
    let inputs = serde_json::json!({
        "scene": setup.name(),
        "fingerprint": setup.fingerprint(),
        "seed": seed,
        "images": AT_H_IMAGES,
        "nets": [f.1.key, g.1.key],
        "sim": cfg.sim,
        "motion": cfg.motion,
        "ik": cfg.ik,
        "realism": cfg.realism,
        "wrist_size": cfg.camera.wrist_size,
        "code": code.fingerprint(&patterns(&[SIM_CODE, COLLECT_CODE, LEARN_CODE], setup.code())),
    });
    let unit = Unit::new("checks", &setup.name(), &format!("at-h-s{seed}"), inputs);
    let r = cache.get_or_build(&unit, || {
        let ds = crate::learn::collect::collect_at_h(setup, &cfg.collect_settings(), AT_H_IMAGES, seed)?;
        let idx: Vec<usize> = (0..ds.len()).collect();
        let ef =
            crate::learn::train::val_errors(&ds, &idx, &crate::learn::train::predict_indices(&f.0.net, &ds, &idx)?);
        let eg =
            crate::learn::train::val_errors(&ds, &idx, &crate::learn::train::predict_indices(&g.0.net, &ds, &idx)?);
        Ok(Stored(AtH {
            n: ds.len(),
            f: rms_mm_deg(&ef),
            g: rms_mm_deg(&eg),
            f_pos_mm: ef.mean_pos * 1e3,
            g_pos_mm: eg.mean_pos * 1e3,
        }))
    })?;
    Ok(r.0)
}

/// An episode record in the cache: one `episode.json`, floats round-tripped exactly.
#[derive(Debug, Clone)]
pub struct Stored<T>(pub T);

impl<T: serde::Serialize + serde::de::DeserializeOwned> Artefact for Stored<T> {
    fn write_files(&self, dir: &std::path::Path) -> Result<()> {
        crate::cache::write_json(dir, "episode.json", &self.0)
    }
    fn read_files(dir: &std::path::Path) -> std::result::Result<Self, String> {
        crate::cache::read_json(dir, "episode.json").map(Stored)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_pattern_names_existing_files() {
        let code = Code::built();
        for p in SIM_CODE.iter().chain(COLLECT_CODE).chain(LEARN_CODE).chain(EVAL_CODE) {
            assert!(
                code.files().iter().any(|(f, _)| if p.ends_with('/') { f.starts_with(p) } else { f == p }),
                "pattern {p} matches no source file"
            );
        }
        for t in crate::tasks::registry() {
            let f = format!("src/tasks/{}.rs", t.name());
            assert!(code.files().iter().any(|(p, _)| *p == f), "{f} is not fingerprinted");
        }
        for b in ["src/bench/imitation.rs", "src/bench/reaching.rs", "src/tasks/reach.rs"] {
            assert!(code.files().iter().any(|(p, _)| *p == b), "{b} is not fingerprinted");
        }
    }

    #[test]
    fn every_source_file_is_keyed_or_declared_keyless() {
        let code = Code::built();
        let matches = |p: &str, f: &str| if p.ends_with('/') { f.starts_with(p) } else { f == p };
        let mut keyed: Vec<String> =
            SIM_CODE.iter().chain(COLLECT_CODE).chain(LEARN_CODE).chain(EVAL_CODE).map(|s| s.to_string()).collect();
        keyed.extend(crate::tasks::registry().iter().map(|t| format!("src/tasks/{}.rs", t.name())));
        keyed.extend(["src/tasks/reach.rs", "src/bench/imitation.rs", "src/bench/reaching.rs"].map(String::from));
        keyed.extend(crate::estimate::registry::REGISTRY.iter().flat_map(|m| m.code.iter().map(|s| s.to_string())));
        for (f, _) in code.files() {
            let k = keyed.iter().any(|p| matches(p, f));
            let l = KEYLESS.iter().any(|p| matches(p, f));
            assert!(
                k || l,
                "{f} is in no cache key and not in KEYLESS: add it to the code list of the units it shapes"
            );
            assert!(!(k && l), "{f} is both keyed and declared keyless");
        }
    }

    #[test]
    fn a_dataset_key_follows_its_own_collection_settings_only() {
        let (code, cfg) = (Code::built(), Config::default());
        let t = crate::tasks::find("lid").unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demos/lid.yaml");
        let demo = crate::tasks::demo::Demo::load(&path, Some("lid"), &cfg.world()).unwrap();
        let setup = crate::tasks::setup::TaskSetup::new(t, demo, &path);
        let keys =
            |c: &Config| (dataset_unit(code, &setup, c, Kind::D, 0).key, dataset_unit(code, &setup, c, Kind::E, 0).key);
        let (d0, e0) = keys(&cfg);
        let mut e_changed = cfg.clone();
        e_changed.collect.e_start_pos /= 2.0;
        e_changed.collect.e_moves = 3;
        e_changed.collect.trajectories_e = 7;
        let (d1, e1) = keys(&e_changed);
        assert_eq!(d0, d1, "E's settings must not change D");
        assert_ne!(e0, e1);
        let mut d_changed = cfg.clone();
        d_changed.collect.d_target_pos /= 2.0;
        let (d2, e2) = keys(&d_changed);
        assert_ne!(d0, d2);
        assert_eq!(e0, e2, "D's settings must not change E");
    }

    #[test]
    fn the_binarys_sources_are_compared_with_a_checkout() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("src/sim")).unwrap();
        std::fs::write(dir.path().join("src/lib.rs"), "a").unwrap();
        std::fs::write(dir.path().join("src/sim/world.rs"), "b").unwrap();
        let (a, b) = (sha256_hex(b"a"), sha256_hex(b"b"));
        let table = [("src/lib.rs", a.as_str()), ("src/sim/world.rs", b.as_str())];
        let code = Code::from_table(&table);
        assert!(code.differences_on_disk(dir.path()).is_empty());
        std::fs::write(dir.path().join("src/sim/world.rs"), "c").unwrap();
        std::fs::write(dir.path().join("src/new.rs"), "n").unwrap();
        assert_eq!(code.differences_on_disk(dir.path()), vec!["src/new.rs", "src/sim/world.rs"]);
        std::fs::remove_file(dir.path().join("src/lib.rs")).unwrap();
        assert_eq!(code.differences_on_disk(dir.path()).len(), 3);
        // This binary and its own checkout agree.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        assert_eq!(Code::built().differences_on_disk(root), Vec::<String>::new());
    }

    #[test]
    fn fingerprint_changes_with_matching_files_only() {
        let a = [("src/sim/world.rs", "1"), ("src/tasks/plug.rs", "2"), ("src/report/mod.rs", "3")];
        let b = [("src/sim/world.rs", "1"), ("src/tasks/plug.rs", "2"), ("src/report/mod.rs", "X")];
        let c = [("src/sim/world.rs", "1"), ("src/tasks/plug.rs", "X"), ("src/report/mod.rs", "3")];
        let (a, b, c) = (Code::from_table(&a), Code::from_table(&b), Code::from_table(&c));
        let pats = ["src/sim/", "src/tasks/plug.rs"];
        assert_eq!(a.fingerprint(&pats), b.fingerprint(&pats));
        assert_ne!(a.fingerprint(&pats), c.fingerprint(&pats));
        assert_eq!(a.fingerprint(&["src/sim/"]), c.fingerprint(&["src/sim/"]));
    }

    /// Every key of one task's units (D, E, f, g and one episode) under `code`.
    fn task_keys(code: Code, task: &str) -> Vec<String> {
        let cfg = Config::default();
        let t = crate::tasks::find(task).unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/demos/{task}.yaml"));
        let demo = crate::tasks::demo::Demo::load(&path, Some(task), &cfg.world()).unwrap();
        let setup = crate::tasks::setup::TaskSetup::new(t, demo, &path);
        let d = dataset_unit(code, &setup, &cfg, Kind::D, 0);
        let e = dataset_unit(code, &setup, &cfg, Kind::E, 0);
        let f = network_unit(code, task, "f", &d, &cfg, 0);
        let g = network_unit(code, task, "g", &e, &cfg, 0);
        let vs = crate::estimate::Method::VisualServoing.spec();
        let ep = episode_unit(code, "imitation", &setup, &cfg, "vs", vs, 0, 0, &[&f, &g], serde_json::json!({}));
        [d, e, f, g, ep].into_iter().map(|u| u.key).collect()
    }

    /// The built table with `path`'s hash replaced.
    fn edited(path: &str) -> Vec<(&'static str, &'static str)> {
        let v: Vec<(&'static str, &'static str)> =
            Code::built().files().iter().map(|&(p, h)| if p == path { (p, "edited") } else { (p, h) }).collect();
        assert!(v.iter().any(|(p, h)| *p == path && *h == "edited"), "{path} is not a source file");
        v
    }

    /// (slug, episode key) of every registered method on one pose of `task`, under `code`.
    fn method_keys(code: Code, task: &str) -> Vec<(String, String)> {
        let cfg = Config::default();
        let t = crate::tasks::find(task).unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/demos/{task}.yaml"));
        let demo = crate::tasks::demo::Demo::load(&path, Some(task), &cfg.world()).unwrap();
        let setup = crate::tasks::setup::TaskSetup::new(t, demo, &path);
        let f = network_unit(code, task, "f", &dataset_unit(code, &setup, &cfg, Kind::D, 0), &cfg, 0);
        crate::estimate::Method::all()
            .into_iter()
            .map(|m| {
                let u = episode_unit(
                    code,
                    "reaching",
                    &setup,
                    &cfg,
                    &m.slug(),
                    m.spec(),
                    0,
                    0,
                    &[&f],
                    serde_json::json!({}),
                );
                (m.slug(), u.key)
            })
            .collect()
    }

    #[test]
    fn an_estimators_file_reruns_only_its_methods_and_the_registry_none() {
        let built = method_keys(Code::built(), "lid");
        let changed = |path: &str| -> Vec<String> {
            let t = edited(path);
            let after = method_keys(Code::from_table(&t), "lid");
            built.iter().zip(&after).filter(|(a, b)| a.1 != b.1).map(|(a, _)| a.0.clone()).collect()
        };
        assert_eq!(changed("src/estimate/batch.rs"), ["batch-prior", "batch-dropout", "batch-predicted"]);
        // Every file a registry line names reruns exactly the methods that name it.
        for spec in crate::estimate::registry::REGISTRY {
            for file in spec.code {
                let want: Vec<String> = crate::estimate::registry::REGISTRY
                    .iter()
                    .filter(|m| m.code.contains(file))
                    .map(|m| m.slug.to_string())
                    .collect();
                assert_eq!(changed(file), want, "{file}");
            }
        }
        // A new registry line touches no other method's key: the registry is in no fingerprint.
        assert!(changed("src/estimate/registry.rs").is_empty());
        // The shared trait reruns every method.
        assert_eq!(changed("src/estimate/mod.rs").len(), built.len());
    }

    #[test]
    fn a_task_file_invalidates_that_tasks_units_only_and_writers_none() {
        let built = Code::built();
        let (plug, bottle) = (task_keys(built, "plug"), task_keys(built, "bottle"));
        let t = edited("src/tasks/plug.rs");
        let c = Code::from_table(&t);
        let (plug2, bottle2) = (task_keys(c, "plug"), task_keys(c, "bottle"));
        assert!(plug.iter().zip(&plug2).all(|(a, b)| a != b), "plug's units must all change");
        assert_eq!(bottle, bottle2, "bottle's units must not change");
        // The report writers, the command line and the configuration code shape no unit.
        for f in [
            "src/report/mod.rs",
            "src/report/imitation.rs",
            "src/report/figure.rs",
            "src/cli/bench.rs",
            "src/config.rs",
        ] {
            let t = edited(f);
            assert_eq!(task_keys(Code::from_table(&t), "plug"), plug, "{f} invalidated units");
        }
        // Training code invalidates the networks and the episodes, not the datasets.
        let t = edited("src/learn/train.rs");
        let k = task_keys(Code::from_table(&t), "plug");
        assert_eq!(k[..2], plug[..2]);
        assert!(k[2..].iter().zip(&plug[2..]).all(|(a, b)| a != b));
        // The simulation invalidates everything.
        let t = edited("src/sim/world.rs");
        assert!(task_keys(Code::from_table(&t), "bottle").iter().zip(&bottle).all(|(a, b)| a != b));
    }
}
