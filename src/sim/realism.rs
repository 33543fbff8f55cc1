//! What a real robot adds to a perfect simulator, as settings that are all off by default: sensor
//! noise and exposure changes in the wrist images, a wrist camera that moved on its mount
//! between data collection and test, and an arm that lands slightly off where it believes it is.
//! Each is seeded from the trajectory's or episode's own stream (`crate::seeds`), so a unit stays
//! byte-identical for a seed, and each is part of every unit's key through the configuration.
//!
//! MuJoCo's own facilities do not fit here: a sensor's `noise` attribute is metadata that MuJoCo
//! never applies, and its renderer has no sensor model, so the noise is added to the pixels the
//! renderer reads back. The camera error moves MuJoCo's own OpenGL camera after the scene update,
//! so culling and drawing see the displaced camera.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The realism settings (section `realism`; all zero, a perfect robot, by default).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealismConfig {
    /// Sensor noise: σ of zero-mean Gaussian noise added to every byte of every wrist image
    /// (8-bit levels), drawn afresh per image.
    pub pixel_noise: f64,
    /// Exposure: every image of one trajectory or episode scaled by one gain uniform within
    /// 1 ± this (auto-exposure settling differently from one run to the next).
    pub exposure: f64,
    /// Camera error at test: the wrist camera displaced by this distance (mm, a random direction)
    /// from where it was during data collection, the same for every episode of a training seed.
    pub camera_shift_mm: f64,
    /// The same camera error's rotation: this angle (degrees) about a random axis.
    pub camera_tilt_deg: f64,
    /// Actuation and encoder error: the arm lands off its belief by a rigid offset per trajectory
    /// or episode, each axis's translation zero-mean Gaussian with this σ (mm) and the yaw with
    /// `actuation_deg`. Labels and estimates use the belief; errors are measured on the truth.
    pub actuation_mm: f64,
    /// σ of the actuation error's rotation about the vertical, degrees.
    pub actuation_deg: f64,
}

impl RealismConfig {
    /// Checks the values.
    pub fn validate(&self) -> std::result::Result<(), String> {
        use crate::validate::non_negative;
        non_negative("realism.pixel_noise", self.pixel_noise, 64.0)?;
        non_negative("realism.exposure", self.exposure, 0.5)?;
        non_negative("realism.camera_shift_mm", self.camera_shift_mm, 50.0)?;
        non_negative("realism.camera_tilt_deg", self.camera_tilt_deg, 10.0)?;
        non_negative("realism.actuation_mm", self.actuation_mm, 10.0)?;
        non_negative("realism.actuation_deg", self.actuation_deg, 5.0)
    }

    /// The image noise of one trajectory or episode, drawn from `rng` (`None` when off).
    pub fn image_noise(&self, mut rng: ChaCha8Rng) -> Option<ImageNoise> {
        if self.pixel_noise == 0.0 && self.exposure == 0.0 {
            return None;
        }
        let gain = if self.exposure > 0.0 { 1.0 + rng.gen_range(-self.exposure..=self.exposure) } else { 1.0 };
        Some(ImageNoise { sigma: self.pixel_noise, gain, rng })
    }

    /// The camera error at test, drawn from `rng` (`None` when off).
    pub fn camera_error(&self, rng: &mut ChaCha8Rng) -> Option<Isometry3<f64>> {
        if self.camera_shift_mm == 0.0 && self.camera_tilt_deg == 0.0 {
            return None;
        }
        let t = unit_vector(rng) * self.camera_shift_mm * 1e-3;
        let axis = nalgebra::Unit::new_normalize(unit_vector(rng));
        let r = UnitQuaternion::from_axis_angle(&axis, self.camera_tilt_deg.to_radians());
        Some(Isometry3::from_parts(Translation3::from(t), r))
    }

    /// The actuation error of one trajectory or episode, drawn from `rng`: where the tcp lands
    /// relative to where the arm believes it is (`None` when off).
    pub fn actuation_error(&self, rng: &mut ChaCha8Rng) -> Option<Isometry3<f64>> {
        if self.actuation_mm == 0.0 && self.actuation_deg == 0.0 {
            return None;
        }
        let s = self.actuation_mm * 1e-3;
        let t = Vector3::new(gauss(rng) * s, gauss(rng) * s, gauss(rng) * s);
        let yaw = gauss(rng) * self.actuation_deg.to_radians();
        Some(Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)))
    }

    /// Sets `world` and `camera` up for one trajectory or episode whose realism stream is `node`
    /// (its actuation error and image noise); nothing is drawn for a setting that is off.
    pub fn begin(&self, world: &mut crate::sim::World, camera: &mut crate::sim::Camera, node: crate::seeds::Seed) {
        world.set_tcp_error(self.actuation_error(&mut node.child("actuation").rng()));
        camera.set_noise(self.image_noise(node.child("pixels").rng()));
    }

    /// Sets `world` and `camera` up for test episode `pose` of `scene` under training seed `seed`:
    /// the pose's actuation error and image noise (every method alike) and the seed's camera error.
    pub fn begin_episode(
        &self,
        world: &mut crate::sim::World,
        camera: &mut crate::sim::Camera,
        seed: u64,
        scene: &str,
        pose: usize,
    ) {
        let node = crate::seeds::realism(seed, scene);
        self.begin(world, camera, node.child("episode").child(pose));
        camera.set_view_error(self.camera_error(&mut node.child("camera").rng()));
    }

    /// Whether every setting is off (a perfect robot).
    pub fn is_off(&self) -> bool {
        *self == RealismConfig::default()
    }
}

/// One trajectory's or episode's image noise: its exposure gain and the stream of its pixel noise.
#[derive(Debug, Clone)]
pub struct ImageNoise {
    sigma: f64,
    gain: f64,
    rng: ChaCha8Rng,
}

impl ImageNoise {
    /// Applies the gain and fresh noise to an image's bytes, rounding and clamping to 0–255.
    pub fn apply(&mut self, img: &mut [u8]) {
        for v in img.iter_mut() {
            let n = if self.sigma > 0.0 { gauss(&mut self.rng) * self.sigma } else { 0.0 };
            *v = (*v as f64 * self.gain + n).round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// A standard normal draw (Box–Muller; one of the pair).
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.gen_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A direction uniform on the sphere.
fn unit_vector(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let z: f64 = rng.gen_range(-1.0..=1.0);
    let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vector3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn off_by_default_and_seeded_when_on() {
        let off = RealismConfig::default();
        assert!(off.is_off());
        assert!(off.image_noise(ChaCha8Rng::seed_from_u64(0)).is_none());
        assert!(off.camera_error(&mut ChaCha8Rng::seed_from_u64(0)).is_none());
        assert!(off.actuation_error(&mut ChaCha8Rng::seed_from_u64(0)).is_none());
        let on = RealismConfig { pixel_noise: 3.0, exposure: 0.1, ..off };
        let img = vec![128u8; 4096];
        let noisy = |seed| {
            let mut a = img.clone();
            on.image_noise(ChaCha8Rng::seed_from_u64(seed)).unwrap().apply(&mut a);
            a
        };
        assert_eq!(noisy(1), noisy(1));
        assert_ne!(noisy(1), noisy(2));
        let a = noisy(1);
        let mean = a.iter().map(|&v| v as f64).sum::<f64>() / a.len() as f64;
        let sd = (a.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        assert!((sd - 3.0).abs() < 0.3, "pixel σ {sd}");
        assert!((mean / 128.0 - 1.0).abs() <= 0.1 + 0.01, "gain {mean}");
    }

    #[test]
    fn camera_and_actuation_errors_have_their_size() {
        let c = RealismConfig { camera_shift_mm: 2.0, camera_tilt_deg: 0.5, ..Default::default() };
        let e = c.camera_error(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        assert!((e.translation.vector.norm() - 0.002).abs() < 1e-12);
        assert!((e.rotation.angle() - 0.5f64.to_radians()).abs() < 1e-12);
        let a = RealismConfig { actuation_mm: 0.2, actuation_deg: 0.02, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let n = 2000;
        let rms = (0..n).map(|_| a.actuation_error(&mut rng).unwrap().translation.vector.norm_squared()).sum::<f64>();
        let rms = (rms / n as f64).sqrt();
        // √3 · 0.2 mm for three axes of σ 0.2 mm.
        assert!((rms - 0.2e-3 * 3f64.sqrt()).abs() < 0.02e-3, "{rms}");
    }
}
