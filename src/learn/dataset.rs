//! Datasets D and E: wrist images with their bottleneck labels T_EB, and their files in a cache
//! unit ([`crate::cache`] checksums them, writes them atomically and rebuilds a damaged one).
//!
//! Files of one dataset unit (`<cache>/datasets/<scene>/<D|E>-s<seed>-<key>/`):
//! - `images.u8`: N images, 64×64×c bytes each (c = 3 for RGB, 4 for RGB-D), row-major, top row
//!   first, pixel by pixel R, G, B (and the depth byte, [`crate::sim::camera::depth_byte`]);
//! - `labels.f64`: N records of [`LABEL_FIELDS`] little-endian f64 ([`Sample`]);
//! - `meta.json`: [`Meta`]: kind, count, image size, trajectories, the unit's key and inputs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::cache::Artefact;
use crate::error::{Error, Result};
use crate::sim::camera::Channels;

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
    /// Bytes per pixel: RGB or RGB-D (files without the field are RGB).
    #[serde(default)]
    pub channels: Channels,
    /// Number of trajectories collected.
    pub trajectories: usize,
    /// The key of the cache unit that holds it (empty until stored).
    pub key: String,
    /// Everything that determines the content (configuration, scene fingerprint, seed, code), as
    /// JSON: the unit's inputs.
    pub inputs: serde_json::Value,
    /// Wall time of the collection, s.
    pub wall_time_s: f64,
}

/// Current layout version.
pub const FORMAT: u32 = 2;

/// A dataset in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Metadata.
    pub meta: Meta,
    /// Images, `image_size² · channels` bytes each, concatenated.
    pub images: Vec<u8>,
    /// Labels, one per image.
    pub samples: Vec<Sample>,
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

    /// What each pixel holds.
    pub fn channels(&self) -> Channels {
        self.meta.channels
    }

    /// The bytes of image `i`.
    pub fn image(&self, i: usize) -> &[u8] {
        let n = self.meta.image_size * self.meta.image_size * self.meta.channels.count();
        &self.images[i * n..(i + 1) * n]
    }

    /// Builds a dataset from collected parts.
    pub fn from_parts(
        kind: Kind,
        image_size: usize,
        channels: Channels,
        trajectories: usize,
        images: Vec<u8>,
        samples: Vec<Sample>,
        wall_time_s: f64,
    ) -> Dataset {
        let meta = Meta {
            format: FORMAT,
            kind,
            count: samples.len(),
            image_size,
            channels,
            trajectories,
            key: String::new(),
            inputs: serde_json::Value::Null,
            wall_time_s,
        };
        Dataset { meta, images, samples }
    }
}

impl Artefact for Dataset {
    fn write_files(&self, dir: &Path) -> Result<()> {
        let w = |name: &str, bytes: &[u8]| {
            let p = dir.join(name);
            std::fs::write(&p, bytes).map_err(Error::io("writing", &p))
        };
        w("images.u8", &self.images)?;
        w("labels.f64", &labels_bytes(&self.samples))?;
        crate::cache::write_json(dir, "meta.json", &self.meta)
    }

    fn read_files(dir: &Path) -> std::result::Result<Dataset, String> {
        let meta: Meta = crate::cache::read_json(dir, "meta.json")?;
        if meta.format != FORMAT {
            return Err(format!("dataset format {} (expected {FORMAT})", meta.format));
        }
        let images = std::fs::read(dir.join("images.u8")).map_err(|e| format!("images.u8: {e}"))?;
        let labels = std::fs::read(dir.join("labels.f64")).map_err(|e| format!("labels.f64: {e}"))?;
        let per = meta.image_size * meta.image_size * meta.channels.count();
        if images.len() != meta.count * per || labels.len() != meta.count * LABEL_FIELDS * 8 {
            return Err(format!("images.u8 / labels.f64 do not hold the {} samples meta.json names", meta.count));
        }
        let vals: Vec<f64> =
            labels.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect();
        let samples = vals.chunks_exact(LABEL_FIELDS).map(Sample::from_fields).collect();
        Ok(Dataset { meta, images, samples })
    }
}
