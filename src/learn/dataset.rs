//! Datasets D and E on disk: wrist images with their bottleneck labels T_EB, the configuration
//! that made them, and checksums, so a cache is reused only when it is intact and made by the
//! same configuration.
//!
//! Layout of one dataset directory (`<cache>/datasets/<scene>/<kind>-<key>/`):
//! - `images.u8`: N images, 64×64×3 bytes each, row-major, top row first, RGB;
//! - `labels.f64`: N records of [`LABEL_FIELDS`] little-endian f64 ([`Sample`]);
//! - `meta.json`: [`Meta`]: kind, count, image size, the key's inputs (configuration, scene
//!   fingerprint, seed) and the sha256 of both files.
//!
//! A directory is written under a temporary name and renamed into place, so an interrupted
//! collection never leaves a half-written dataset behind; a truncated or corrupted file fails the
//! checksum and the dataset is rebuilt.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};

/// Which dataset: D (coarse, whole approach) or E (at the bottleneck height, last inch).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
pub enum Kind {
    /// Trajectories from 50 cm above the table down to the bottleneck height; trains f.
    D,
    /// Horizontal trajectories at the bottleneck height; trains g.
    E,
}

impl Kind {
    /// "D" or "E".
    pub fn name(self) -> &'static str {
        match self {
            Kind::D => "D",
            Kind::E => "E",
        }
    }
}

/// Number of f64 fields per label record.
pub const LABEL_FIELDS: usize = 9;

/// One sample's label and bookkeeping (the image is stored separately).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// T_EB: bottleneck x in the (vertical) tcp frame, m.
    pub x: f64,
    /// T_EB: bottleneck y in the tcp frame, m.
    pub y: f64,
    /// T_EB: bottleneck yaw relative to the tcp, rad, in (−π, π].
    pub yaw: f64,
    /// Height of the tcp above the bottleneck, m (≥ 0 while collecting).
    pub dz: f64,
    /// The tcp pose T_RE when the image was taken: x, y, z (m) and yaw (rad).
    pub tcp: [f64; 4],
    /// Index of the trajectory the sample came from.
    pub trajectory: f64,
}

impl Sample {
    fn to_fields(self) -> [f64; LABEL_FIELDS] {
        [self.x, self.y, self.yaw, self.dz, self.tcp[0], self.tcp[1], self.tcp[2], self.tcp[3], self.trajectory]
    }
    fn from_fields(f: &[f64]) -> Sample {
        Sample { x: f[0], y: f[1], yaw: f[2], dz: f[3], tcp: [f[4], f[5], f[6], f[7]], trajectory: f[8] }
    }
}

/// The metadata file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Format version of this layout.
    pub format: u32,
    /// D or E.
    pub kind: Kind,
    /// Number of samples.
    pub count: usize,
    /// Image side in pixels.
    pub image_size: usize,
    /// Number of trajectories collected.
    pub trajectories: usize,
    /// The cache key (hex sha256 of `inputs`).
    pub key: String,
    /// Everything that determines the content (configuration, scene fingerprint, seed), as JSON.
    pub inputs: serde_json::Value,
    /// sha256 of images.u8.
    pub images_sha256: String,
    /// sha256 of labels.f64.
    pub labels_sha256: String,
    /// Wall time of the collection, s.
    pub wall_time_s: f64,
}

/// Current layout version.
pub const FORMAT: u32 = 1;

/// A dataset in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Metadata.
    pub meta: Meta,
    /// Images, `image_size² · 3` bytes each, concatenated.
    pub images: Vec<u8>,
    /// Labels, one per image.
    pub samples: Vec<Sample>,
}

/// Hex sha256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let mut h = Sha256::new();
    h.update(bytes);
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The cache key of a dataset: sha256 of its inputs' canonical JSON.
pub fn key_of(inputs: &serde_json::Value) -> String {
    sha256_hex(inputs.to_string().as_bytes())[..16].to_string()
}

fn labels_bytes(samples: &[Sample]) -> Vec<u8> {
    let mut out = Vec::with_capacity(samples.len() * LABEL_FIELDS * 8);
    for s in samples {
        for f in s.to_fields() {
            out.extend_from_slice(&f.to_le_bytes());
        }
    }
    out
}

/// Writes `bytes` to `path` in full.
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = std::fs::File::create(path).map_err(Error::io("creating", path))?;
    f.write_all(bytes).map_err(Error::io("writing", path))?;
    f.sync_all().map_err(Error::io("syncing", path))
}

impl Dataset {
    /// Image side in pixels.
    pub fn image_size(&self) -> usize {
        self.meta.image_size
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The bytes of image `i`.
    pub fn image(&self, i: usize) -> &[u8] {
        let n = self.meta.image_size * self.meta.image_size * 3;
        &self.images[i * n..(i + 1) * n]
    }

    /// Writes the dataset into `dir` atomically (a temporary sibling, then rename).
    pub fn save(&self, dir: &Path) -> Result<()> {
        crate::files::write_dir_atomic(dir, |tmp| {
            write_file(&tmp.join("images.u8"), &self.images)?;
            write_file(&tmp.join("labels.f64"), &labels_bytes(&self.samples))?;
            let meta = serde_json::to_vec_pretty(&self.meta).map_err(|e| Error::Invalid(e.to_string()))?;
            write_file(&tmp.join("meta.json"), &meta)
        })
    }

    /// Loads and verifies a dataset; `Ok(None)` when it is absent, stale (another key) or
    /// damaged (the reason is returned for logging), so the caller rebuilds it.
    pub fn load_verified(dir: &Path, key: &str) -> std::result::Result<Dataset, String> {
        let meta_path = dir.join("meta.json");
        let text = std::fs::read(&meta_path).map_err(|e| format!("{}: {e}", meta_path.display()))?;
        let meta: Meta = serde_json::from_slice(&text).map_err(|e| format!("{}: {e}", meta_path.display()))?;
        if meta.format != FORMAT {
            return Err(format!("format {} (expected {FORMAT})", meta.format));
        }
        if meta.key != key {
            return Err(format!("made by another configuration (key {} ≠ {key})", meta.key));
        }
        let images = std::fs::read(dir.join("images.u8")).map_err(|e| format!("images.u8: {e}"))?;
        let labels = std::fs::read(dir.join("labels.f64")).map_err(|e| format!("labels.f64: {e}"))?;
        let per = meta.image_size * meta.image_size * 3;
        if images.len() != meta.count * per {
            return Err(format!("images.u8 holds {} bytes, expected {} (truncated?)", images.len(), meta.count * per));
        }
        if labels.len() != meta.count * LABEL_FIELDS * 8 {
            return Err(format!(
                "labels.f64 holds {} bytes, expected {} (truncated?)",
                labels.len(),
                meta.count * LABEL_FIELDS * 8
            ));
        }
        if sha256_hex(&images) != meta.images_sha256 {
            return Err("images.u8 checksum mismatch (corrupted)".into());
        }
        if sha256_hex(&labels) != meta.labels_sha256 {
            return Err("labels.f64 checksum mismatch (corrupted)".into());
        }
        let vals: Vec<f64> =
            labels.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect();
        let samples = vals.chunks_exact(LABEL_FIELDS).map(Sample::from_fields).collect();
        Ok(Dataset { meta, images, samples })
    }

    /// Builds a dataset from collected parts, filling in the checksums.
    pub fn from_parts(
        kind: Kind,
        image_size: usize,
        trajectories: usize,
        inputs: serde_json::Value,
        images: Vec<u8>,
        samples: Vec<Sample>,
        wall_time_s: f64,
    ) -> Dataset {
        let meta = Meta {
            format: FORMAT,
            kind,
            count: samples.len(),
            image_size,
            trajectories,
            key: key_of(&inputs),
            inputs,
            images_sha256: sha256_hex(&images),
            labels_sha256: sha256_hex(&labels_bytes(&samples)),
            wall_time_s,
        };
        Dataset { meta, images, samples }
    }
}

/// Where datasets and networks are cached: `$C2F_CACHE`, else `cache/` in the project.
pub fn default_cache_dir() -> PathBuf {
    match std::env::var_os("C2F_CACHE") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("cache"),
    }
}

/// Checks that `dir` can be created and written, with an error that names it.
pub fn ensure_writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Invalid(format!(
            "cache directory {} cannot be created ({e}); pass another with --cache DIR",
            dir.display()
        ))
    })?;
    let probe = dir.join(format!(".write-test-{}", std::process::id()));
    std::fs::write(&probe, b"ok").map_err(|e| {
        Error::Invalid(format!(
            "cache directory {} is not writable ({e}); pass another with --cache DIR",
            dir.display()
        ))
    })?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}
