//! The benchmarks that regenerate the paper's tables: the approach trajectory shared by both,
//! the experiment engine (work units and their keys, training seeds, shards), `bench reaching`
//! (Table I) and `bench imitation` (Table II). The tables themselves are written by
//! [`crate::report`].

pub mod ablation;
pub mod approach;
pub mod engine;
pub mod imitation;
pub mod observe;
pub mod plan;
pub mod reaching;
pub mod units;
pub mod video;

/// Progress hooks of a benchmark run (the command line draws bars with them; tests pass no-ops).
pub struct Hooks<'a> {
    /// A new stage starts ("mug: training f").
    pub stage: &'a (dyn Fn(&str) + Sync),
    /// Episodes done of the current batch: (done, total).
    pub episode: &'a (dyn Fn(usize, usize) + Sync),
    /// Trajectories collected of the current dataset: (done, total).
    pub collect: &'a (dyn Fn(usize, usize) + Sync),
    /// Training progress: (epoch, max epochs, train loss, validation loss).
    pub epoch: &'a (dyn Fn(usize, usize, f64, f64) + Sync),
}

impl Hooks<'static> {
    /// Hooks that report nothing.
    pub fn silent() -> Hooks<'static> {
        Hooks { stage: &|_| {}, episode: &|_, _| {}, collect: &|_, _| {}, epoch: &|_, _, _, _| {} }
    }
}

/// What the units in `events` cost to build, s, per kind ("datasets", "episodes", "nets", …):
/// each distinct unit (id and key) once, from its build time whether built here or read back,
/// plus the dataset of every network there. A network read back from the cache never opens its
/// dataset, so that dataset's cost comes from its own manifest, found by the key the network's
/// manifest names. So a run's cold cost is known however much of it the cache already held.
pub fn cold_seconds(cache: &crate::cache::Cache, events: &[crate::cache::Event]) -> Vec<(String, f64)> {
    use crate::cache::UnitId;
    use std::collections::btree_map::Entry;
    let mut units: std::collections::BTreeMap<(UnitId, String), f64> = std::collections::BTreeMap::new();
    for e in events {
        units.entry((e.id.clone(), e.key.clone())).or_insert(e.build_seconds);
    }
    let nets: Vec<(UnitId, String)> = units.keys().filter(|(id, _)| id.kind == "nets").cloned().collect();
    for (id, key) in nets {
        let Some(d) = dataset_of(cache, &id, &key) else { continue };
        if let Entry::Vacant(v) = units.entry(d) {
            if let Some((_, s)) = cache.manifest_record(&v.key().0, &v.key().1) {
                v.insert(s);
            }
        }
    }
    let mut by: std::collections::BTreeMap<String, f64> = std::collections::BTreeMap::new();
    for ((id, _), s) in units {
        *by.entry(id.kind).or_default() += s;
    }
    by.into_iter().collect()
}

/// The dataset unit (id, key) a stored network was trained on, from the `dataset`, `role` and
/// `seed` its manifest records (as `units::network_unit` writes them), under the name
/// `units::dataset_unit` gives it (`f`, seed 0 → `D-s0`; `g` → `E-s0`).
fn dataset_of(
    cache: &crate::cache::Cache,
    net: &crate::cache::UnitId,
    key: &str,
) -> Option<(crate::cache::UnitId, String)> {
    let (inputs, _) = cache.manifest_record(net, key)?;
    let dataset_key = inputs.get("dataset")?.as_str()?.to_string();
    let (role, seed) = (inputs.get("role")?.as_str()?, inputs.get("seed")?.as_u64()?);
    let kind = units::kind_of(role).ok()?;
    let id = crate::cache::UnitId {
        kind: "datasets".into(),
        scene: net.scene.clone(),
        name: format!("{}-s{seed}", kind.name()),
    };
    Some((id, dataset_key))
}
