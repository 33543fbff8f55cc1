//! [`Setup`]s for data collection: a reaching object at its training pose with its artificial
//! bottleneck (and, through the same trait, anything else with a scene and a bottleneck).

use std::path::Path;

use crate::config::Config;
use crate::error::Result;
use crate::learn::collect::{Scene, Setup};
use crate::learn::dataset::sha256_hex;
use crate::sim::pose::Pose;
use crate::sim::World;
use crate::tasks::reach::{self, ReachObject};

/// Hash of the files that shape a scene's images: the scene, `scenes/common/*`, the textures
/// and meshes under `assets/`, and `extra` (e.g. a user's object file).
pub fn scene_fingerprint(scene: &Path, extra: Option<&Path>) -> String {
    let mut files = vec![scene.to_path_buf()];
    if let Some(e) = extra {
        files.push(e.to_path_buf());
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in
        [crate::sim::scene::scenes_dir().join("common"), root.join("assets/textures"), root.join("assets/meshes")]
    {
        if let Ok(rd) = std::fs::read_dir(&dir) {
            let mut v: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
            v.sort();
            files.extend(v);
        }
    }
    let mut all = Vec::new();
    for f in files {
        all.extend_from_slice(f.file_name().and_then(|s| s.to_str()).unwrap_or("").as_bytes());
        all.extend_from_slice(&std::fs::read(&f).unwrap_or_default());
    }
    sha256_hex(&all)[..16].to_string()
}

/// A reaching object at its training pose with its seeded artificial bottleneck.
pub struct ReachSetup {
    obj: ReachObject,
    bottleneck: Pose,
    fingerprint: String,
}

impl ReachSetup {
    /// Loads the object once to place its artificial bottleneck (seeded by `bottleneck_seed`).
    pub fn new(obj: ReachObject, cfg: &Config, bottleneck_seed: u64) -> Result<ReachSetup> {
        let world = obj.load(cfg)?;
        let bottleneck = reach::bottleneck_in_world(&world, bottleneck_seed)?;
        let fingerprint = scene_fingerprint(obj.scene(), obj.source());
        Ok(ReachSetup { obj, bottleneck, fingerprint })
    }

    /// The object.
    pub fn object(&self) -> &ReachObject {
        &self.obj
    }

    /// A fresh world of the object at its training pose.
    pub fn new_world(&self, cfg: &Config) -> Result<World> {
        self.obj.load(cfg)
    }
}

impl Setup for ReachSetup {
    fn name(&self) -> String {
        self.obj.name().to_string()
    }
    fn new_scene(&self, cfg: &Config) -> Result<Box<dyn Scene>> {
        Ok(Box::new(self.obj.load(cfg)?))
    }
    fn bottleneck(&self) -> Pose {
        self.bottleneck
    }
    fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }
}
