//! `c2f combine`: runs of one ablation over other training seeds or levels (each on its own
//! machine or day, with no cache in common) made into the report that one run over all of them
//! would have written, from the records in their `.json` (nothing is simulated or trained).
//!
//! The runs must share the code and scenes their cache keys hash, the configuration, the pose
//! seed, the objects, the poses and the reading. Where two runs measured the same level with the
//! same training seeds, their measurements must be identical (so a shared base level checks
//! them against each other); a level's seeds in two runs must be the same or disjoint, and every
//! level must end with the same seeds. The episodes are put in the order one run would have
//! made them (seeds ascending), so every mean, interval and p is the one that run would print.

use std::path::{Path, PathBuf};

use super::ablation::{AblationReport, LevelRecords};
use super::provenance::{Provenance, Source};
use crate::bench::ablation::{factors, FactorRun, LevelRun, FACTORS, METHODS};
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

/// The same measurement in two runs, apart from what depends on the machine (wall times) or the
/// cache (cold costs are read from the manifests of whichever cache built the units).
fn same_measurements(a: &LevelRecords, b: &LevelRecords) -> bool {
    a.episodes == b.episodes && a.object_info == b.object_info && same_test_poses(a, b) && a.at_h == b.at_h
}

/// The same test poses drawn (what was redrawn, replaced, and left outside D's support).
fn same_test_poses(a: &LevelRecords, b: &LevelRecords) -> bool {
    a.redrawn == b.redrawn && a.outside == b.outside && a.uncovered == b.uncovered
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

/// One level's records from every run that measured it, merged over their seeds.
fn merge_level(factor: &str, parts: &[(&Path, &LevelRecords)], objects: &[String]) -> Result<LevelRecords> {
    let mut kept: Vec<(&Path, &LevelRecords)> = Vec::new();
    for &(path, rec) in parts {
        let mut seeds = rec.seeds.clone();
        seeds.sort_unstable();
        if let Some((other, same)) = kept.iter().find(|(_, k)| {
            let mut ks = k.seeds.clone();
            ks.sort_unstable();
            ks == seeds
        }) {
            if !same_measurements(same, rec) {
                return Err(Error::Invalid(format!(
                    "{factor} level '{}' with training seeds {:?} differs between {} and {}: they were not made by \
                     the same code and inputs, though their fingerprints agree; rerun one of them",
                    rec.label,
                    seeds,
                    other.display(),
                    path.display()
                )));
            }
            continue;
        }
        if let Some((other, k)) = kept.iter().find(|(_, k)| k.seeds.iter().any(|s| rec.seeds.contains(s))) {
            return Err(Error::Invalid(format!(
                "{factor} level '{}': {} measured training seeds {:?} and {} measured {:?}; runs of one level must \
                 have the same seeds or none in common: leave one of them out",
                rec.label,
                other.display(),
                k.seeds,
                path.display(),
                rec.seeds
            )));
        }
        if let Some((other, k)) = kept.first() {
            if !same_test_poses(k, rec) {
                return Err(Error::Invalid(format!(
                    "{factor} level '{}': the test poses of {} and {} differ; combine runs drawn with the same pose \
                     seed and reading",
                    rec.label,
                    other.display(),
                    path.display()
                )));
            }
        }
        kept.push((path, rec));
    }
    let first = kept[0].1;
    let mut seeds: Vec<u64> = kept.iter().flat_map(|(_, k)| k.seeds.iter().copied()).collect();
    seeds.sort_unstable();
    let object = |name: &str| objects.iter().position(|o| o == name).unwrap_or(usize::MAX);
    let method = |name: &str| METHODS.iter().position(|m| m.name() == name).unwrap_or(usize::MAX);
    let mut episodes: Vec<_> = kept.iter().flat_map(|(_, k)| k.episodes.iter().cloned()).collect();
    episodes.sort_by_key(|e| (object(&e.object), e.seed, e.pose, method(&e.method)));
    let mut object_info: Vec<_> = kept.iter().flat_map(|(_, k)| k.object_info.iter().cloned()).collect();
    object_info.sort_by_key(|o| (object(&o.name), o.seed));
    let mut at_h: Vec<_> = kept.iter().flat_map(|(_, k)| k.at_h.iter().cloned()).collect();
    at_h.sort_by_key(|(o, s, _)| (object(o), *s));
    let mut stages: Vec<(String, f64)> = Vec::new();
    for (_, k) in &kept {
        add_by_name(&mut stages, &k.stages);
    }
    let cold_s = kept.iter().fold((0.0, 0.0), |(c, t), (_, k)| (c + k.cold_s.0, t + k.cold_s.1));
    Ok(LevelRecords {
        label: first.label.clone(),
        seeds,
        episodes,
        object_info,
        redrawn: first.redrawn.clone(),
        outside: first.outside.clone(),
        uncovered: first.uncovered.clone(),
        at_h,
        stages,
        cold_s,
    })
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
        differs(
            "the code and scenes their units are keyed by",
            code(first),
            code(r),
            "their units are not the same: rerun the older one with the newer code",
        )?;
        differs(
            "configuration (config hash)",
            first.provenance.config_hash.clone(),
            r.provenance.config_hash.clone(),
            rerun,
        )?;
        differs("pose seed", first.provenance.seed.to_string(), r.provenance.seed.to_string(), rerun)?;
        differs("objects", first.objects.join(","), r.objects.join(","), rerun)?;
        differs("poses per object", first.poses.to_string(), r.poses.to_string(), rerun)?;
        differs("reading of the test poses", first.reading().name().into(), r.reading().name().into(), rerun)?;
        differs("smoke preset (--quick)", first.provenance.smoke.to_string(), r.provenance.smoke.to_string(), rerun)?;
    }
    let cfg: Config = serde_json::from_value(first.provenance.config.clone()).map_err(|e| {
        Error::Invalid(format!("{}: its configuration does not read as this version's ({e}); rerun it", p0.display()))
    })?;
    let objects = first.objects.clone();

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
            let parts: Vec<(&Path, &LevelRecords)> = runs
                .iter()
                .zip(paths)
                .flat_map(|(r, p)| {
                    r.records
                        .iter()
                        .flat_map(|x| &x.factors)
                        .filter(|f| f.name == name)
                        .flat_map(|f| &f.levels)
                        .filter(|l| l.label == label)
                        .map(move |l| (p.as_path(), l))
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
        factor_runs.push(FactorRun { factor, levels, code: code(first) });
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
        let episodes = seeds
            .iter()
            .flat_map(|&seed| {
                METHODS.iter().map(move |m| crate::report::ablation::test_episode("mug", m.name(), seed, 0, mm))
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

    #[test]
    fn levels_merge_over_disjoint_seeds_and_count_a_shared_measurement_once() {
        let objects = vec!["mug".to_string()];
        let (a, b) = (Path::new("a.json"), Path::new("b.json"));
        let (s1, s0, s0_again) = (level(&[1], 3.0), level(&[0], 2.0), level(&[0], 2.0));
        let m = merge_level("d-size", &[(a, &s1), (b, &s0), (b, &s0_again)], &objects).unwrap();
        assert_eq!(m.seeds, vec![0, 1]);
        // Seed 0's episodes first, in METHODS order, as one run over seeds 0,1 makes them.
        let order: Vec<(u64, String)> = m.episodes.iter().map(|e| (e.seed, e.method.clone())).collect();
        let want: Vec<(u64, String)> =
            [0, 1].iter().flat_map(|&s| METHODS.iter().map(move |m| (s, m.name().to_string()))).collect();
        assert_eq!(order, want);
        // The duplicate of seed 0 is not counted twice.
        assert_eq!(m.cold_s, (2.0, 200.0));
        assert_eq!(m.stages, vec![("train".to_string(), 20.0)]);
    }

    #[test]
    fn levels_that_overlap_in_part_or_disagree_are_refused() {
        let objects = vec!["mug".to_string()];
        let (a, b) = (Path::new("a.json"), Path::new("b.json"));
        let e = merge_level("d-size", &[(a, &level(&[0, 1], 2.0)), (b, &level(&[1, 2], 2.0))], &objects).unwrap_err();
        assert!(e.to_string().contains("the same seeds or none in common"), "{e}");
        let e = merge_level("d-size", &[(a, &level(&[0], 2.0)), (b, &level(&[0], 2.5))], &objects).unwrap_err();
        assert!(e.to_string().contains("differs between a.json and b.json"), "{e}");
        let mut other_poses = level(&[1], 2.0);
        other_poses.outside = vec![3];
        let e = merge_level("d-size", &[(a, &level(&[0], 2.0)), (b, &other_poses)], &objects).unwrap_err();
        assert!(e.to_string().contains("test poses"), "{e}");
    }
}
