//! The one cache of work units: every artefact a run builds (a dataset, a network, an episode)
//! is a *unit* in a directory of its own, named by a key that hashes everything that determines
//! it, with a self-checksummed manifest of every file's sha256.
//!
//! [`Cache::get_or_build`] is the only way in or out:
//! - an intact unit is read back (every file verified against the manifest first);
//! - a missing one is built, written into a temporary directory (files 0644, directories 0755)
//!   and renamed into place, so nothing half-written is ever visible;
//! - a damaged one (a flipped byte anywhere, a truncated or missing file) is rebuilt, with one
//!   line naming the unit and what was wrong;
//! - an advisory lock per unit (`<cache>/locks/...`, `flock`) makes a second process that needs
//!   the same unit wait for the first and then read its result: two processes on one cache never
//!   build the same unit twice and never see a half-replaced one.
//!
//! Layout: `<cache>/<kind>/<scene>/<name>-<key>/` with `manifest.json` and the artefact's files.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::hash::{key_of, sha256_hex};

/// Something the cache can store: it writes its own files and reads them back.
pub trait Artefact: Sized {
    /// Writes the artefact's files into `dir` (an empty temporary directory).
    fn write_files(&self, dir: &Path) -> Result<()>;
    /// Reads the artefact back from `dir`, whose files have already been verified against their
    /// checksums; an error is a reason to rebuild.
    fn read_files(dir: &Path) -> std::result::Result<Self, String>;
}

/// What a unit is, in words and on disk: its kind (`datasets`, `nets`, `episodes`), its scene
/// and its name within the scene (`D-s0`, `f-s0`, `vs-s0-p003`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct UnitId {
    /// `datasets`, `nets` or `episodes`.
    pub kind: String,
    /// The task or reaching object.
    pub scene: String,
    /// The unit's name within its scene and kind.
    pub name: String,
}

impl std::fmt::Display for UnitId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}/{}", self.kind, self.scene, self.name)
    }
}

/// A unit: its identity and the inputs that determine it (configuration section, the keys of
/// the units it is built from, and fingerprints of the files and code that shape it).
#[derive(Debug, Clone)]
pub struct Unit {
    /// What it is.
    pub id: UnitId,
    /// Everything that determines it, as JSON.
    pub inputs: serde_json::Value,
    /// Hash of `id.kind` and `inputs` (16 hex digits).
    pub key: String,
}

impl Unit {
    /// A unit of `kind` for `scene` named `name`, determined by `inputs`.
    pub fn new(kind: &str, scene: &str, name: &str, inputs: serde_json::Value) -> Unit {
        let key = key_of(&serde_json::json!({ "kind": kind, "inputs": inputs }));
        Unit { id: UnitId { kind: kind.into(), scene: scene.into(), name: name.into() }, inputs, key }
    }
}

/// Whether a cache may build what it lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// Build missing or damaged units.
    Build,
    /// Every unit must already be in the cache (`c2f merge`): a missing one is an error.
    Require,
}

/// What [`Cache::get_or_build`] did for one unit.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// An intact unit was read back.
    Reused,
    /// None existed; built.
    Built,
    /// One existed but was damaged (the reason); built anew.
    Rebuilt(String),
}

/// One unit's outcome, for the run's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Event {
    /// The unit.
    pub id: UnitId,
    /// What happened.
    pub outcome: Outcome,
    /// Seconds spent (waiting, building or reading).
    pub seconds: f64,
    /// Seconds its build took: this run's for a unit it built, the manifest's for one read back
    /// (0 for a unit stored before manifests kept it).
    #[serde(default)]
    pub build_seconds: f64,
    /// The unit's key (empty in events recorded before it was kept).
    #[serde(default)]
    pub key: String,
}

/// The manifest of a unit: its identity, key, inputs and every file's checksum.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Manifest {
    format: u32,
    id: UnitId,
    key: String,
    inputs: serde_json::Value,
    files: BTreeMap<String, String>,
    build_seconds: f64,
}

const MANIFEST: &str = "manifest.json";
const FORMAT: u32 = 1;

/// A message callback (the command line prints it; tests collect it).
pub type Notify = Box<dyn Fn(&str) + Send + Sync>;

/// The cache of one run.
pub struct Cache {
    root: PathBuf,
    policy: Policy,
    notify: Notify,
    events: Mutex<Vec<Event>>,
}

impl std::fmt::Debug for Cache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cache").field("root", &self.root).field("policy", &self.policy).finish()
    }
}

/// Threads of this process waiting for another process's lock on a unit.
static WAITING: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Whether a thread of this process is waiting for another process's unit (which it holds only
/// while it lives, so the wait is progress elsewhere, not a stall).
pub fn waiting() -> bool {
    WAITING.load(std::sync::atomic::Ordering::Relaxed) > 0
}

/// Where the cache lives by default: `$C2F_CACHE` (unless empty), else `cache/` in the data root.
pub fn default_dir() -> PathBuf {
    match std::env::var_os("C2F_CACHE") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => crate::paths::data("cache"),
    }
}

/// Checks that the cache directory `dir` can be created and written, naming it and the fix.
pub fn ensure_writable(dir: &Path) -> Result<()> {
    crate::files::ensure_writable_dir(dir, "--cache")
}

fn set_mode(path: &Path, mode: u32) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))
        .map_err(Error::io("setting permissions of", path))
}

/// Encodes a manifest as its checksum line followed by its JSON, so a flipped byte anywhere in it
/// is found.
fn encode_manifest(m: &Manifest) -> Result<Vec<u8>> {
    let body = serde_json::to_vec_pretty(m).map_err(|e| Error::Invalid(format!("encoding a manifest: {e}")))?;
    let mut out = format!("{}\n", sha256_hex(&body)).into_bytes();
    out.extend_from_slice(&body);
    Ok(out)
}

fn decode_manifest(bytes: &[u8]) -> std::result::Result<Manifest, String> {
    let nl = bytes.iter().position(|&b| b == b'\n').ok_or("manifest.json has no checksum line")?;
    let (sum, body) = (&bytes[..nl], &bytes[nl + 1..]);
    if sum != sha256_hex(body).as_bytes() {
        return Err("manifest.json checksum mismatch (corrupted)".into());
    }
    serde_json::from_slice(body).map_err(|e| format!("manifest.json: {e}"))
}

impl Cache {
    /// A cache rooted at `root` that builds what it lacks (the directory is created on the first
    /// write).
    pub fn new(root: impl Into<PathBuf>) -> Cache {
        Cache { root: root.into(), policy: Policy::Build, notify: Box::new(|_| {}), events: Mutex::new(Vec::new()) }
    }

    /// Sets whether missing units may be built.
    pub fn with_policy(mut self, policy: Policy) -> Cache {
        self.policy = policy;
        self
    }

    /// Sets the callback that receives one line per rebuilt or awaited unit.
    pub fn with_notify(mut self, notify: Notify) -> Cache {
        self.notify = notify;
        self
    }

    /// The cache's directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The directory of a unit.
    pub fn dir(&self, unit: &Unit) -> PathBuf {
        self.dir_of(&unit.id, &unit.key)
    }

    /// The directory of the unit `id` of key `key`.
    fn dir_of(&self, id: &UnitId, key: &str) -> PathBuf {
        self.root.join(&id.kind).join(&id.scene).join(format!("{}-{key}", id.name))
    }

    /// The manifest of the unit `id` of key `key`, checked to be intact and that unit's; the error
    /// says why not ("absent" when the unit's directory does not exist).
    fn manifest(&self, id: &UnitId, key: &str) -> std::result::Result<Manifest, String> {
        let dir = self.dir_of(id, key);
        let bytes = match std::fs::read(dir.join(MANIFEST)) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && !dir.exists() => return Err("absent".into()),
            Err(e) => return Err(format!("manifest.json: {e}")),
        };
        let m = decode_manifest(&bytes)?;
        if m.format != FORMAT || m.key != key || m.id != *id {
            return Err(format!("manifest.json names another unit ({} key {})", m.id, m.key));
        }
        Ok(m)
    }

    fn lock_path(&self, unit: &Unit) -> PathBuf {
        self.root
            .join("locks")
            .join(&unit.id.kind)
            .join(&unit.id.scene)
            .join(format!("{}-{}.lock", unit.id.name, unit.key))
    }

    /// Every outcome so far, in the order they happened.
    pub fn events(&self) -> Vec<Event> {
        self.events.lock().map(|e| e.clone()).unwrap_or_default()
    }

    /// Counts of (reused, built or rebuilt) distinct units (id and key) so far: a unit asked for
    /// twice in one run (an ablation's base level, shared by every factor) counts once, as built
    /// when any of its asks built it.
    pub fn counts(&self) -> (usize, usize) {
        let mut built: BTreeMap<(UnitId, String), bool> = BTreeMap::new();
        for e in self.events() {
            *built.entry((e.id, e.key)).or_default() |= e.outcome != Outcome::Reused;
        }
        let b = built.values().filter(|&&b| b).count();
        (built.len() - b, b)
    }

    fn record(&self, unit: &Unit, outcome: Outcome, t: Instant, build_seconds: f64) {
        if let Ok(mut e) = self.events.lock() {
            e.push(Event {
                id: unit.id.clone(),
                outcome,
                seconds: t.elapsed().as_secs_f64(),
                build_seconds,
                key: unit.key.clone(),
            });
        }
    }

    /// The inputs and build seconds that the stored unit `id` of key `key` records in its
    /// manifest, without reading its files (None when it is absent, damaged or another unit's).
    pub fn manifest_record(&self, id: &UnitId, key: &str) -> Option<(serde_json::Value, f64)> {
        self.manifest(id, key).ok().map(|m| (m.inputs, m.build_seconds))
    }

    /// Reads a unit back if it is present and intact; the error says why not (absent, damaged).
    pub fn load<T: Artefact>(&self, unit: &Unit) -> std::result::Result<T, String> {
        self.load_with_cost(unit).map(|(v, _)| v)
    }

    /// [`Cache::load`], with the seconds its build took.
    fn load_with_cost<T: Artefact>(&self, unit: &Unit) -> std::result::Result<(T, f64), String> {
        let dir = self.dir(unit);
        let m = self.manifest(&unit.id, &unit.key)?;
        for (name, sum) in &m.files {
            let data = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
            if &sha256_hex(&data) != sum {
                return Err(format!("{name} checksum mismatch (corrupted or truncated)"));
            }
        }
        T::read_files(&dir).map(|v| (v, m.build_seconds))
    }

    /// The unit's artefact: read back when intact, otherwise built by `build` (under the unit's
    /// lock) and stored. A unit another process is building is waited for, then read.
    pub fn get_or_build<T: Artefact>(&self, unit: &Unit, build: impl FnOnce() -> Result<T>) -> Result<T> {
        let t = Instant::now();
        let mut why = match self.load_with_cost::<T>(unit) {
            Ok((v, cost)) => {
                self.record(unit, Outcome::Reused, t, cost);
                return Ok(v);
            }
            Err(why) => why,
        };
        if self.policy == Policy::Require {
            return Err(Error::Invalid(format!(
                "{} (key {}) is not in the cache {} ({why}); run every shard first (or rerun without `merge` to build it)",
                unit.id,
                unit.key,
                self.root.display()
            )));
        }
        ensure_writable(&self.root)?;
        let lock_path = self.lock_path(unit);
        if let Some(p) = lock_path.parent() {
            std::fs::create_dir_all(p).map_err(Error::io("creating", p))?;
        }
        let lock = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(Error::io("opening the lock", &lock_path))?;
        if let Err(std::fs::TryLockError::WouldBlock) = lock.try_lock() {
            (self.notify)(&format!("cache: waiting for another process building {}", unit.id));
            WAITING.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let locked = lock.lock();
            WAITING.fetch_sub(1, std::sync::atomic::Ordering::Relaxed);
            locked.map_err(Error::io("locking", &lock_path))?;
        }
        // Another process may have built it while we waited.
        match self.load_with_cost::<T>(unit) {
            Ok((v, cost)) => {
                self.record(unit, Outcome::Reused, t, cost);
                return Ok(v);
            }
            Err(w) => why = w,
        }
        let damaged = why != "absent";
        if damaged {
            // Moved aside, never deleted: the user may want it back (or to see what went wrong).
            let aside = self.move_aside(unit)?;
            (self.notify)(&format!(
                "cache: {} is damaged ({why}); moved it to {} and rebuilding it",
                unit.id,
                aside.display()
            ));
        }
        let tb = Instant::now();
        let value = build()?;
        let build_seconds = tb.elapsed().as_secs_f64();
        self.store(unit, &value, build_seconds)?;
        drop(lock);
        self.record(unit, if damaged { Outcome::Rebuilt(why) } else { Outcome::Built }, t, build_seconds);
        Ok(value)
    }

    /// Moves whatever is at `unit`'s path (a damaged unit, a stray file) to
    /// `<cache>/damaged/<kind>/<scene>/<name>-<key>.<unix time>-<pid>-<k>`; returns where.
    fn move_aside(&self, unit: &Unit) -> Result<PathBuf> {
        let from = self.dir(unit);
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
        let base = self.root.join("damaged").join(&unit.id.kind).join(&unit.id.scene);
        let name = |k: usize| format!("{}-{}.{secs}-{}-{k}", unit.id.name, unit.key, std::process::id());
        let to = (0..).map(|k| base.join(name(k))).find(|p| std::fs::symlink_metadata(p).is_err()).unwrap_or_default();
        if let Some(p) = to.parent() {
            std::fs::create_dir_all(p).map_err(Error::io("creating", p))?;
        }
        if std::fs::symlink_metadata(&from).is_ok() {
            std::fs::rename(&from, &to).map_err(Error::io("moving aside", &from))?;
        }
        Ok(to)
    }

    /// Removes the temporaries of writes whose process is dead (a killed run's `.NAME.tmp-PID-N`
    /// beside its units); returns how many and their bytes. Live processes' temporaries are
    /// left alone, so a concurrent run is never disturbed.
    pub fn sweep_leftovers(&self) -> (usize, u64) {
        fn size(p: &Path) -> u64 {
            match std::fs::symlink_metadata(p) {
                Ok(m) if m.is_dir() => {
                    std::fs::read_dir(p).map(|rd| rd.flatten().map(|e| size(&e.path())).sum()).unwrap_or(0)
                }
                Ok(m) => m.len(),
                Err(_) => 0,
            }
        }
        let (mut n, mut bytes) = (0, 0);
        let level = |d: &Path| -> Vec<PathBuf> {
            std::fs::read_dir(d).map(|rd| rd.flatten().map(|e| e.path()).collect()).unwrap_or_default()
        };
        for kind in level(&self.root).into_iter().filter(|p| p.is_dir()) {
            for scene in level(&kind).into_iter().filter(|p| p.is_dir()) {
                for p in level(&scene) {
                    let name = p.file_name().and_then(|s| s.to_str()).unwrap_or_default();
                    match crate::files::temp_owner(name) {
                        Some(pid) if !crate::files::process_alive(pid) => {
                            bytes += size(&p);
                            let gone = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                            n += gone.is_ok() as usize;
                        }
                        _ => {}
                    }
                }
            }
        }
        (n, bytes)
    }

    fn store<T: Artefact>(&self, unit: &Unit, value: &T, build_seconds: f64) -> Result<()> {
        crate::files::write_dir_atomic(&self.dir(unit), |tmp| {
            value.write_files(tmp)?;
            let mut files = BTreeMap::new();
            for entry in std::fs::read_dir(tmp).map_err(Error::io("listing", tmp))? {
                let path = entry.map_err(Error::io("listing", tmp))?.path();
                let name = path.file_name().and_then(|s| s.to_str()).unwrap_or_default().to_string();
                if !path.is_file() || name == MANIFEST {
                    return Err(Error::Invalid(format!("artefact of {} wrote an unexpected entry {name}", unit.id)));
                }
                set_mode(&path, 0o644)?;
                files.insert(name, sha256_hex(&std::fs::read(&path).map_err(Error::io("reading", &path))?));
            }
            let m = Manifest {
                format: FORMAT,
                id: unit.id.clone(),
                key: unit.key.clone(),
                inputs: unit.inputs.clone(),
                files,
                build_seconds,
            };
            let mp = tmp.join(MANIFEST);
            std::fs::write(&mp, encode_manifest(&m)?).map_err(Error::io("writing", &mp))?;
            set_mode(&mp, 0o644)?;
            set_mode(tmp, 0o755)
        })
    }
}

/// A JSON artefact in one file (`NAME.json`), floats round-tripped exactly.
pub fn write_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> Result<()> {
    let path = dir.join(name);
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::Invalid(format!("encoding {name}: {e}")))?;
    std::fs::write(&path, bytes).map_err(Error::io("writing", &path))
}

/// Reads a JSON file written by [`write_json`].
pub fn read_json<T: serde::de::DeserializeOwned>(dir: &Path, name: &str) -> std::result::Result<T, String> {
    let bytes = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
    serde_json::from_slice(&bytes).map_err(|e| format!("{name}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Value(Vec<f64>);

    impl Artefact for Value {
        fn write_files(&self, dir: &Path) -> Result<()> {
            write_json(dir, "value.json", &self.0)
        }
        fn read_files(dir: &Path) -> std::result::Result<Self, String> {
            read_json(dir, "value.json").map(Value)
        }
    }

    fn unit(x: u64) -> Unit {
        Unit::new("things", "scene", "v", serde_json::json!({ "x": x }))
    }

    #[test]
    fn counts_name_each_unit_once() {
        let dir = tempfile::tempdir().unwrap();
        let c = Cache::new(dir.path());
        for _ in 0..3 {
            let _: Value = c.get_or_build(&unit(1), || Ok(Value(vec![1.0]))).unwrap();
        }
        let _: Value = c.get_or_build(&unit(2), || Ok(Value(vec![2.0]))).unwrap();
        assert_eq!(c.events().len(), 4);
        // unit 1 was built once and read back twice: one built unit, not one built and two reused.
        assert_eq!(c.counts(), (0, 2));
        let later = Cache::new(dir.path());
        for x in [1, 1, 2, 3] {
            let _: Value = later.get_or_build(&unit(x), || Ok(Value(vec![3.0]))).unwrap();
        }
        assert_eq!(later.counts(), (2, 1));
    }

    #[test]
    fn a_unit_read_back_brings_its_original_build_time() {
        let dir = tempfile::tempdir().unwrap();
        let first = Cache::new(dir.path());
        let _: Value = first
            .get_or_build(&unit(7), || {
                std::thread::sleep(std::time::Duration::from_millis(60));
                Ok(Value(vec![1.0]))
            })
            .unwrap();
        let built = first.events()[0].build_seconds;
        assert!(built >= 0.06, "{built}");
        // A later run reads it back in far less time, yet reports what building it took.
        let later = Cache::new(dir.path());
        let _: Value = later.get_or_build(&unit(7), || panic!("must be reused")).unwrap();
        let _: Value = later.get_or_build(&unit(8), || Ok(Value(vec![2.0]))).unwrap();
        let ev = later.events();
        assert_eq!(ev[0].outcome, Outcome::Reused);
        assert_eq!(ev[0].build_seconds, built);
        assert!(ev[0].seconds < built);
        let by = crate::bench::cold_seconds(&later, &later.events());
        assert_eq!(by.len(), 1);
        assert_eq!(by[0].0, "things");
        assert!((by[0].1 - built - ev[1].build_seconds).abs() < 1e-12);
    }

    #[test]
    fn builds_once_reuses_and_rebuilds_damage() {
        let dir = tempfile::tempdir().unwrap();
        let c = Cache::new(dir.path());
        let u = unit(1);
        let v = vec![0.1 + 0.2, 1.0 / 3.0, std::f64::consts::PI * 1e-7];
        let a: Value = c.get_or_build(&u, || Ok(Value(v.clone()))).unwrap();
        let b: Value = c.get_or_build(&u, || panic!("must be reused")).unwrap();
        assert_eq!(a, b);
        assert_eq!(b.0, v, "floats must round-trip exactly");
        // Files are 0644, whatever wrote them.
        use std::os::unix::fs::PermissionsExt;
        let m = std::fs::metadata(c.dir(&u).join("value.json")).unwrap().permissions().mode();
        assert_eq!(m & 0o777, 0o644);
        // A flipped byte in the artefact or in the manifest is found and rebuilt.
        for file in ["value.json", MANIFEST] {
            let p = c.dir(&u).join(file);
            let mut bytes = std::fs::read(&p).unwrap();
            let k = bytes.len() / 2;
            bytes[k] ^= 0x01;
            std::fs::write(&p, &bytes).unwrap();
            let mut rebuilt = false;
            let d: Value = c
                .get_or_build(&u, || {
                    rebuilt = true;
                    Ok(Value(v.clone()))
                })
                .unwrap();
            assert!(rebuilt, "damage in {file} went unnoticed");
            assert_eq!(d.0, v);
        }
        let ev = c.events();
        assert!(matches!(&ev[2].outcome, Outcome::Rebuilt(w) if w.contains("value.json")), "{:?}", ev[2]);
        assert!(matches!(&ev[3].outcome, Outcome::Rebuilt(w) if w.contains("manifest")), "{:?}", ev[3]);
        // Other inputs, another key.
        assert_ne!(unit(1).key, unit(2).key);
    }

    #[test]
    fn require_policy_names_the_missing_unit() {
        let dir = tempfile::tempdir().unwrap();
        let c = Cache::new(dir.path()).with_policy(Policy::Require);
        let e = c.get_or_build::<Value>(&unit(3), || Ok(Value(vec![]))).unwrap_err();
        assert!(e.to_string().contains("things scene/v") && e.to_string().contains("shard"), "{e}");
    }

    #[test]
    fn concurrent_builders_build_once() {
        let dir = tempfile::tempdir().unwrap();
        let builds = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    // Separate Cache values stand for separate processes (flock is per open file).
                    let c = Cache::new(dir.path());
                    let v: Value = c
                        .get_or_build(&unit(9), || {
                            builds.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                            std::thread::sleep(std::time::Duration::from_millis(200));
                            Ok(Value(vec![9.0]))
                        })
                        .unwrap();
                    assert_eq!(v.0, vec![9.0]);
                });
            }
        });
        assert_eq!(builds.load(std::sync::atomic::Ordering::SeqCst), 1);
    }

    #[test]
    fn a_stray_file_at_a_units_path_is_moved_aside_and_the_unit_built_once() {
        let dir = tempfile::tempdir().unwrap();
        let c = Cache::new(dir.path());
        let u = unit(5);
        std::fs::create_dir_all(c.dir(&u).parent().unwrap()).unwrap();
        std::fs::write(c.dir(&u), b"not a unit").unwrap();
        let v: Value = c.get_or_build(&u, || Ok(Value(vec![1.0]))).unwrap();
        assert_eq!(v.0, vec![1.0]);
        let again: Value = c.get_or_build(&u, || panic!("must be reused")).unwrap();
        assert_eq!(again.0, vec![1.0]);
        // The stray file is kept under damaged/, byte for byte; no temporary is left.
        let aside: Vec<_> = std::fs::read_dir(dir.path().join("damaged/things/scene")).unwrap().flatten().collect();
        assert_eq!(aside.len(), 1);
        assert_eq!(std::fs::read(aside[0].path()).unwrap(), b"not a unit");
        let left: Vec<_> = std::fs::read_dir(c.dir(&u).parent().unwrap())
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn leftovers_of_dead_processes_are_swept_and_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let c = Cache::new(dir.path());
        let scene = dir.path().join("datasets/mug");
        std::fs::create_dir_all(&scene).unwrap();
        // A pid far above the kernel's limit is never alive; ours is.
        let dead = scene.join(".D-s0-abc.tmp-999999999-0");
        std::fs::create_dir_all(&dead).unwrap();
        std::fs::write(dead.join("images.bin"), vec![0u8; 1000]).unwrap();
        let live = scene.join(format!(".D-s1-abc.tmp-{}-3", std::process::id()));
        std::fs::create_dir_all(&live).unwrap();
        let unit_dir = scene.join("D-s0-abc");
        std::fs::create_dir_all(&unit_dir).unwrap();
        assert_eq!(c.sweep_leftovers(), (1, 1000));
        assert!(!dead.exists() && live.exists() && unit_dir.exists());
        assert_eq!(crate::files::temp_owner(".reaching.tmp-42-7.png"), Some(42));
        assert_eq!(crate::files::temp_owner("D-s0-abc"), None);
    }
}
