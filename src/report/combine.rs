//! `c2f combine`: runs of one ablation over other training seeds, objects or levels (each on its
//! own machine or day, with no cache in common) made into the report that one run over all of
//! them would have written, from the records in their `.json` (nothing is simulated or trained).
//!
//! The runs must share the code and scenes their cache keys hash (runs over other objects are
//! each checked against this binary's, since a run's fingerprint covers its own objects' scenes),
//! the configuration, the pose seed, the poses per object and the reading. A level's
//! measurements are cells, one per (object, training seed); a cell two runs both measured (a
//! shared base level, a seed run twice) must be identical in both, and counts once. Every level
//! must end with every object at the same seeds. The objects take the order in which the runs
//! name them (list the runs so, e.g. mug's before kettle's, as `--objects mug,kettle` would), and
//! the episodes are put in the order one run would have made them (objects, then seeds
//! ascending), so every mean, interval and p is the one that run would print. Test poses are
//! drawn per object from the pose seed alone, so an object's poses are the same whichever
//! objects ran beside it; the combine checks they agree.

use std::path::{Path, PathBuf};

use super::ablation::{AblationReport, LevelRecords};
use super::provenance::{Provenance, Source};
use crate::bench::ablation::{factors, keyed_code, FactorRun, LevelRun, FACTORS, METHODS};
use crate::bench::reaching::ReachingRun;
use crate::config::Config;
use crate::error::{Error, Result};

/// Reads one ablation result with its records.
fn read(path: &Path) -> Result<AblationReport> {
    let bytes = std::fs::read(path).map_err(|e| {
        Error::Invalid(format!("cannot read {}: {e}; pass a bench ablation's ablations.json", path.display()))
    })?;
    let r: AblationReport = serde_json::from_slice(&bytes).map_err(|e| {
        Error::Invalid(format!(
            "{} is not an ablation result ({e}); `c2f combine` takes the ablations.json files that `c2f bench \
             ablation` writes",
            path.display()
        ))
    })?;
    if r.records.is_none() {
        return Err(Error::Invalid(format!(
            "{} holds summaries only: it was written before ablations kept their episodes. Run its command again \
             with this version (whatever its cache still holds is read back, not rebuilt), then combine that",
            path.display()
        )));
    }
    Ok(r)
}

/// Adds each (name, seconds) of `from` to `into`'s entry of that name, appending new names.
fn add_by_name(into: &mut Vec<(String, f64)>, from: &[(String, f64)]) {
    for (k, t) in from {
        match into.iter_mut().find(|(n, _)| n == k) {
            Some((_, s)) => *s += t,
            None => into.push((k.clone(), *t)),
        }
    }
}

/// One object's test-pose draw counts: redrawn by reason, replaced (outside), outside D's support.
type DrawCounts<'a> = (&'a Vec<(String, usize)>, usize, usize);

/// One run's records of one level, with the objects that run measured (in its order).
#[derive(Clone, Copy)]
struct Part<'a> {
    path: &'a Path,
    objects: &'a [String],
    rec: &'a LevelRecords,
}

impl Part<'_> {
    /// Its (object, training seed) cells, sorted.
    fn cells(&self) -> Vec<(String, u64)> {
        let mut c: Vec<(String, u64)> =
            self.objects.iter().flat_map(|o| self.rec.seeds.iter().map(move |&s| (o.clone(), s))).collect();
        c.sort_unstable();
        c
    }

    /// Object `name`'s test poses: what was redrawn, replaced, and left outside D's support.
    fn poses_of(&self, name: &str) -> Option<DrawCounts<'_>> {
        let i = self.objects.iter().position(|o| o == name)?;
        Some((self.rec.redrawn.get(i)?, *self.rec.outside.get(i)?, *self.rec.uncovered.get(i)?))
    }
}

/// The same measurement of one (object, training seed) cell in two runs: its episodes, f's
/// validation errors and the checks at h (not what depends on the machine, its wall times, or on the
/// cache: cold costs are read from the manifests of whichever cache built the units).
fn same_cell(a: &LevelRecords, b: &LevelRecords, (o, s): (&str, u64)) -> bool {
    let eps =
        |r: &LevelRecords| r.episodes.iter().filter(|e| e.object == o && e.seed == s).cloned().collect::<Vec<_>>();
    let info =
        |r: &LevelRecords| r.object_info.iter().filter(|i| i.name == o && i.seed == s).cloned().collect::<Vec<_>>();
    let at_h = |r: &LevelRecords| r.at_h.iter().filter(|(n, t, _)| n == o && *t == s).cloned().collect::<Vec<_>>();
    eps(a) == eps(b) && info(a) == info(b) && at_h(a) == at_h(b)
}

/// One level's records from every run that measured it, merged over their training seeds and
/// objects into a run over `objects` (in that order). A cell (object, training seed) measured by
/// several runs must be measured identically and is counted once; a run's wall times and cold
/// costs count in the share of its cells that no earlier run measured (a run's stages are not
/// split by object, so a run that adds some of its cells counts in proportion).
fn merge_level(factor: &str, parts: &[Part], objects: &[String]) -> Result<LevelRecords> {
    // Each cell and the part (index into `parts`) that first measured it.
    let mut owner: Vec<((String, u64), usize)> = Vec::new();
    let (mut stages, mut cold_s): (Vec<(String, f64)>, (f64, f64)) = (Vec::new(), (0.0, 0.0));
    for (i, &part) in parts.iter().enumerate() {
        for o in part.objects {
            if let Some(k) = owner.iter().find(|((n, _), _)| n == o).map(|(_, j)| parts[*j]) {
                if k.poses_of(o) != part.poses_of(o) {
                    return Err(Error::Invalid(format!(
                        "{factor} level '{}': the test poses of {o} in {} and {} differ; combine runs drawn with the \
                         same pose seed and reading",
                        part.rec.label,
                        k.path.display(),
                        part.path.display()
                    )));
                }
            }
        }
        let cells = part.cells();
        let mut new = 0usize;
        for (o, s) in &cells {
            match owner.iter().find(|((n, t), _)| n == o && t == s).map(|(_, j)| parts[*j]) {
                Some(k) if !same_cell(k.rec, part.rec, (o, *s)) => {
                    return Err(Error::Invalid(format!(
                        "{factor} level '{}', {o} at training seed {s}, differs between {} and {}: they were not made \
                         by the same code and inputs, though their fingerprints agree; rerun one of them",
                        part.rec.label,
                        k.path.display(),
                        part.path.display()
                    )));
                }
                Some(_) => {}
                None => {
                    new += 1;
                    owner.push(((o.clone(), *s), i));
                }
            }
        }
        if new > 0 {
            let share = new as f64 / cells.len() as f64;
            let scaled: Vec<(String, f64)> = part.rec.stages.iter().map(|(n, t)| (n.clone(), t * share)).collect();
            add_by_name(&mut stages, &scaled);
            cold_s = (cold_s.0 + share * part.rec.cold_s.0, cold_s.1 + share * part.rec.cold_s.1);
        }
    }
    let Some(first) = owner.first().map(|(_, j)| parts[*j]) else {
        return Err(Error::Invalid(format!("{factor}: a level with no measurements; its .json is damaged, rerun it")));
    };
    let label = first.rec.label.clone();
    let mut seeds: Vec<u64> = owner.iter().map(|((_, s), _)| *s).collect();
    seeds.sort_unstable();
    seeds.dedup();
    // Every object at every seed, or the level is not the one a single run would have measured.
    for o in objects {
        let mut has: Vec<u64> = owner.iter().filter(|((n, _), _)| n == o).map(|((_, s), _)| *s).collect();
        has.sort_unstable();
        if has != seeds {
            let missing: Vec<String> = seeds.iter().filter(|s| !has.contains(s)).map(|s| s.to_string()).collect();
            return Err(Error::Invalid(format!(
                "{factor} level '{label}' has {o} at training seeds {has:?} in these runs but the level's seeds are \
                 {seeds:?}: every object needs every seed; add a run of the missing ones (`--objects {o} --seeds \
                 {},`)",
                missing.join(",")
            )));
        }
    }
    let object = |name: &str| objects.iter().position(|o| o == name).unwrap_or(usize::MAX);
    let method = |name: &str| METHODS.iter().position(|m| m.name() == name).unwrap_or(usize::MAX);
    let mine = |o: &str, s: u64, i: usize| owner.iter().any(|((n, t), j)| n == o && *t == s && *j == i);
    let (mut episodes, mut object_info, mut at_h) = (Vec::new(), Vec::new(), Vec::new());
    for (i, k) in parts.iter().enumerate() {
        episodes.extend(k.rec.episodes.iter().filter(|e| mine(&e.object, e.seed, i)).cloned());
        object_info.extend(k.rec.object_info.iter().filter(|o| mine(&o.name, o.seed, i)).cloned());
        at_h.extend(k.rec.at_h.iter().filter(|(n, s, _)| mine(n, *s, i)).cloned());
    }
    episodes.sort_by_key(|e| (object(&e.object), e.seed, e.pose, method(&e.method)));
    object_info.sort_by_key(|o| (object(&o.name), o.seed));
    at_h.sort_by_key(|(o, s, _)| (object(o), *s));
    let (mut redrawn, mut outside, mut uncovered) = (Vec::new(), Vec::new(), Vec::new());
    for o in objects {
        let Some((r, out, unc)) = owner.iter().find_map(|(_, j)| parts[*j].poses_of(o)) else {
            return Err(Error::Invalid(format!(
                "{factor} level '{label}': no run records {o}'s test poses; its .json is damaged, rerun it"
            )));
        };
        redrawn.push(r.clone());
        outside.push(out);
        uncovered.push(unc);
    }
    Ok(LevelRecords { label, seeds, episodes, object_info, redrawn, outside, uncovered, at_h, stages, cold_s })
}

/// The report one run over all of `paths`' seeds and levels would have written.
pub fn ablations(paths: &[PathBuf]) -> Result<AblationReport> {
    if paths.len() < 2 {
        return Err(Error::Invalid("`c2f combine` needs at least two ablations.json files".into()));
    }
    let runs: Vec<AblationReport> = paths.iter().map(|p| read(p)).collect::<Result<_>>()?;
    let (first, p0) = (&runs[0], &paths[0]);
    let code = |r: &AblationReport| r.records.as_ref().map(|x| x.code.clone()).unwrap_or_default();
    for (r, p) in runs.iter().zip(paths).skip(1) {
        let differs = |what: &str, a: String, b: String, fix: &str| -> Result<()> {
            if a == b {
                return Ok(());
            }
            Err(Error::Invalid(format!(
                "{} and {} differ in {what} ({a} against {b}); {fix}",
                p0.display(),
                p.display()
            )))
        };
        let rerun = "combine only runs of one ablation: rerun one of them to match the other";
        // Runs over other objects fingerprint other scenes: those are checked against this
        // binary below.
        if r.objects == first.objects {
            differs(
                "the code and scenes their units are keyed by",
                code(first),
                code(r),
                "their units are not the same: rerun the older one with the newer code",
            )?;
        }
        differs(
            "configuration (config hash)",
            first.provenance.config_hash.clone(),
            r.provenance.config_hash.clone(),
            rerun,
        )?;
        differs("pose seed", first.provenance.seed.to_string(), r.provenance.seed.to_string(), rerun)?;
        differs("poses per object", first.poses.to_string(), r.poses.to_string(), rerun)?;
        differs("reading of the test poses", first.reading().name().into(), r.reading().name().into(), rerun)?;
        differs("smoke preset (--quick)", first.provenance.smoke.to_string(), r.provenance.smoke.to_string(), rerun)?;
    }
    let cfg: Config = serde_json::from_value(first.provenance.config.clone()).map_err(|e| {
        Error::Invalid(format!("{}: its configuration does not read as this version's ({e}); rerun it", p0.display()))
    })?;
    // Every object any run measured, in the order the runs name them (pass the runs in the order
    // one run would list its objects: the objects are the bootstrap's strata, in this order).
    let mut objects: Vec<String> = Vec::new();
    for o in runs.iter().flat_map(|r| &r.objects) {
        if !objects.contains(o) {
            objects.push(o.clone());
        }
    }
    // A run's fingerprint hashes the code with its own objects' scenes, so runs over other
    // objects cannot be compared with each other: each must match what this binary's code and
    // scenes give for its objects, and the combined run is this binary's over all of them.
    let seed = first.provenance.seed;
    let combined_code = if runs.iter().all(|r| r.objects == first.objects) {
        code(first)
    } else {
        for (r, p) in runs.iter().zip(paths) {
            let here = keyed_code(&cfg, &r.objects, seed)?;
            if code(r) != here {
                return Err(Error::Invalid(format!(
                    "{} was built by other code or scenes than this binary's ({} against {here} for {}): runs over \
                     different objects are checked against the binary that combines them; combine them with a \
                     binary whose keyed code is the runs' (their headers name the commit), or rerun it with this one",
                    p.display(),
                    code(r),
                    r.objects.join(",")
                )));
            }
        }
        keyed_code(&cfg, &objects, seed)?
    };

    // Every (factor, level) any run measured, merged over the runs.
    let mut merged: Vec<(String, Vec<LevelRecords>)> = Vec::new();
    let mut all_seeds: Option<(String, Vec<u64>)> = None;
    for name in FACTORS {
        let mut labels: Vec<&str> = Vec::new();
        for r in &runs {
            for f in r.records.iter().flat_map(|x| &x.factors).filter(|f| f.name == name) {
                for l in &f.levels {
                    if !labels.contains(&l.label.as_str()) {
                        labels.push(&l.label);
                    }
                }
            }
        }
        if labels.is_empty() {
            continue;
        }
        let mut levels = Vec::new();
        for label in labels {
            let parts: Vec<Part> = runs
                .iter()
                .zip(paths)
                .flat_map(|(r, p)| {
                    r.records
                        .iter()
                        .flat_map(|x| &x.factors)
                        .filter(|f| f.name == name)
                        .flat_map(|f| &f.levels)
                        .filter(|l| l.label == label)
                        .map(move |l| Part { path: p.as_path(), objects: &r.objects, rec: l })
                })
                .collect();
            let level = merge_level(name, &parts, &objects)?;
            match &all_seeds {
                None => all_seeds = Some((format!("{name} level '{label}'"), level.seeds.clone())),
                Some((which, seeds)) if *seeds != level.seeds => {
                    return Err(Error::Invalid(format!(
                        "{name} level '{label}' has training seeds {:?} in these runs, {which} has {:?}: every level \
                         needs the same seeds; add a run of the missing ones (e.g. `--seeds 2,` for seed 2 alone)",
                        level.seeds, seeds
                    )));
                }
                Some(_) => {}
            }
            levels.push(level);
        }
        merged.push((name.to_string(), levels));
    }
    let seeds = all_seeds.map(|(_, s)| s).unwrap_or_default();

    // The levels as this code defines them, in its order, each with its merged records.
    let value = |label: &str| {
        runs.iter()
            .flat_map(|r| &r.factors)
            .filter(|f| f.name == "d-size")
            .flat_map(|f| &f.levels)
            .find(|l| l.label == label)
            .map(|l| l.value)
            .unwrap_or(f64::NAN)
    };
    let d_sizes: Vec<usize> = merged
        .iter()
        .filter(|(n, _)| n == "d-size")
        .flat_map(|(_, ls)| ls.iter().map(|l| value(&l.label) as usize))
        .collect();
    let defined = factors(&cfg, true, (!d_sizes.is_empty()).then_some(d_sizes.as_slice()));
    let mut factor_runs = Vec::new();
    for (name, recs) in merged {
        let Some(mut factor) = defined.iter().find(|f| f.name == name).cloned() else {
            return Err(Error::Invalid(format!("factor '{name}' is not one this version knows")));
        };
        let base_label = factor.levels[factor.base].label.clone();
        if let Some(r) = recs.iter().find(|r| !factor.levels.iter().any(|l| l.label == r.label)) {
            return Err(Error::Invalid(format!(
                "{name} level '{}' is not one this version defines; combine with the version that ran it",
                r.label
            )));
        }
        factor.levels.retain(|l| recs.iter().any(|r| r.label == l.label));
        let Some(base) = factor.levels.iter().position(|l| l.label == base_label) else {
            return Err(Error::Invalid(format!(
                "no run measured {name}'s base level '{base_label}', which every comparison needs"
            )));
        };
        factor.base = base;
        let levels = factor
            .levels
            .iter()
            .map(|level| {
                let Some(r) = recs.iter().find(|r| r.label == level.label) else { unreachable!() };
                LevelRun {
                    level: level.clone(),
                    run: ReachingRun {
                        objects: objects.clone(),
                        poses: first.poses,
                        seed: first.provenance.seed,
                        seeds: r.seeds.clone(),
                        methods: METHODS.to_vec(),
                        object_info: r.object_info.clone(),
                        episodes: r.episodes.clone(),
                        test: crate::bench::engine::TestSet {
                            pose_range: first.reading(),
                            redrawn: r.redrawn.clone(),
                            outside: r.outside.clone(),
                            uncovered: r.uncovered.clone(),
                            task_space: cfg.task_space.clone(),
                            d_start: cfg.collect.d_start,
                        },
                        stages: r.stages.clone(),
                    },
                    at_h: r.at_h.clone(),
                    cold_s: r.cold_s,
                }
            })
            .collect();
        factor_runs.push(FactorRun { factor, levels, code: combined_code.clone() });
    }
    let prov = provenance(&cfg, first, &runs, &seeds);
    Ok(super::ablation::report(&factor_runs, &objects, first.poses, &seeds, prov))
}

/// This process's provenance for a report combined from `runs`: their configuration as they
/// recorded it, and their wall times, stages and cache counts summed.
fn provenance(cfg: &Config, first: &AblationReport, runs: &[AblationReport], seeds: &[u64]) -> Provenance {
    let mut p = Provenance::new(cfg, first.provenance.seed, seeds);
    p.config = first.provenance.config.clone();
    p.config_hash = first.provenance.config_hash.clone();
    p.smoke = first.provenance.smoke;
    p.cpus = runs.iter().map(|r| r.provenance.cpus).max().unwrap_or(p.cpus);
    for r in runs {
        let q = &r.provenance;
        p.wall_time_s += q.wall_time_s;
        add_by_name(&mut p.stages, &q.stages);
        add_by_name(&mut p.build_s, &q.build_s);
        p.units_reused += q.units_reused;
        p.units_built += q.units_built;
        p.combined.push(Source {
            command: q.command.clone(),
            git_commit: q.git_commit.clone(),
            date: q.date.clone(),
            seeds: q.seeds.clone(),
            wall_time_s: q.wall_time_s,
        });
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(seeds: &[u64], mm: f64) -> LevelRecords {
        level_of("mug", seeds, mm)
    }

    fn level_of(object: &str, seeds: &[u64], mm: f64) -> LevelRecords {
        let episodes = seeds
            .iter()
            .flat_map(|&seed| {
                METHODS.iter().map(move |m| crate::report::ablation::test_episode(object, m.name(), seed, 0, mm))
            })
            .collect();
        LevelRecords {
            label: "50 trajectories".into(),
            seeds: seeds.to_vec(),
            episodes,
            object_info: vec![],
            redrawn: vec![vec![]],
            outside: vec![0],
            uncovered: vec![0],
            at_h: vec![],
            stages: vec![("train".into(), 10.0)],
            cold_s: (1.0, 100.0),
        }
    }

    fn part<'a>(path: &'a str, objects: &'a [String], rec: &'a LevelRecords) -> Part<'a> {
        Part { path: Path::new(path), objects, rec }
    }

    #[test]
    fn levels_merge_over_disjoint_seeds_and_count_a_shared_measurement_once() {
        let objects = vec!["mug".to_string()];
        let (s1, s0, s0_again) = (level(&[1], 3.0), level(&[0], 2.0), level(&[0], 2.0));
        let parts = [part("a.json", &objects, &s1), part("b.json", &objects, &s0), part("b.json", &objects, &s0_again)];
        let m = merge_level("d-size", &parts, &objects).unwrap();
        assert_eq!(m.seeds, vec![0, 1]);
        // Seed 0's episodes first, in METHODS order, as one run over seeds 0,1 makes them.
        let order: Vec<(u64, String)> = m.episodes.iter().map(|e| (e.seed, e.method.clone())).collect();
        let want: Vec<(u64, String)> =
            [0, 1].iter().flat_map(|&s| METHODS.iter().map(move |m| (s, m.name().to_string()))).collect();
        assert_eq!(order, want);
        // The duplicate of seed 0 is not counted twice.
        assert_eq!(m.cold_s, (2.0, 200.0));
        assert_eq!(m.stages, vec![("train".to_string(), 20.0)]);
        // Seeds 0,1 and 1,2: seed 1 is checked against itself and counted once, in half of the
        // second run's costs.
        let (a, b) = (level(&[0, 1], 2.0), level(&[1, 2], 2.0));
        let m = merge_level("d-size", &[part("a", &objects, &a), part("b", &objects, &b)], &objects).unwrap();
        assert_eq!(m.seeds, vec![0, 1, 2]);
        assert_eq!(m.episodes.len(), 3 * METHODS.len());
        assert_eq!(m.cold_s, (1.5, 150.0));
    }

    #[test]
    fn levels_merge_over_objects_run_apart() {
        let (mug, kettle, both) =
            (vec!["mug".to_string()], vec!["kettle".to_string()], vec!["mug".to_string(), "kettle".to_string()]);
        let k = level_of("kettle", &[0], 4.0);
        let m = level(&[0], 2.0);
        // Kettle's run first, yet the level is the one a run over `mug,kettle` makes.
        let merged = merge_level("d-size", &[part("k", &kettle, &k), part("m", &mug, &m)], &both).unwrap();
        let objects: Vec<&str> = merged.episodes.iter().map(|e| e.object.as_str()).collect();
        let want: Vec<&str> = ["mug", "kettle"].iter().flat_map(|o| METHODS.iter().map(move |_| *o)).collect();
        assert_eq!(objects, want);
        assert_eq!((merged.outside.len(), merged.redrawn.len(), merged.uncovered.len()), (2, 2, 2));
        // Kettle at a seed mug lacks: refused, naming the missing seed.
        let k1 = level_of("kettle", &[0, 1], 4.0);
        let e = merge_level("d-size", &[part("k", &kettle, &k1), part("m", &mug, &m)], &both).unwrap_err();
        assert!(
            e.to_string().contains("has mug at training seeds [0]")
                && e.to_string().contains("[0, 1]")
                && e.to_string().contains("`--objects mug --seeds 1,`"),
            "{e}"
        );
        // Mug's cell in a run over both objects and in a mug-only run: the same measurement, once.
        let mut mk = level(&[0], 2.0);
        mk.episodes.extend(k.episodes.iter().cloned());
        mk.outside = vec![0, 0];
        mk.redrawn = vec![vec![], vec![]];
        mk.uncovered = vec![0, 0];
        let merged = merge_level("d-size", &[part("mk", &both, &mk), part("m", &mug, &m)], &both).unwrap();
        assert_eq!(merged.episodes.len(), 2 * METHODS.len());
        assert_eq!(merged.cold_s, (1.0, 100.0));
    }

    #[test]
    fn levels_that_disagree_are_refused() {
        let objects = vec!["mug".to_string()];
        let (a, b) = (level(&[0], 2.0), level(&[0], 2.5));
        let e =
            merge_level("d-size", &[part("a.json", &objects, &a), part("b.json", &objects, &b)], &objects).unwrap_err();
        assert!(e.to_string().contains("mug at training seed 0, differs between a.json and b.json"), "{e}");
        let (a, b) = (level(&[0, 1], 2.0), level(&[1, 2], 2.5));
        let e = merge_level("d-size", &[part("a", &objects, &a), part("b", &objects, &b)], &objects).unwrap_err();
        assert!(e.to_string().contains("seed 1, differs"), "{e}");
        let mut other_poses = level(&[1], 2.0);
        other_poses.outside = vec![3];
        let a = level(&[0], 2.0);
        let e =
            merge_level("d-size", &[part("a", &objects, &a), part("b", &objects, &other_poses)], &objects).unwrap_err();
        assert!(e.to_string().contains("test poses of mug"), "{e}");
    }
}
