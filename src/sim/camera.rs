//! Offscreen cameras through EGL ([`super::render`]; Mesa's software device is fine): the
//! 64×64 wrist camera the networks see (RGB, or RGB-D with MuJoCo's depth buffer as a fourth
//! channel), and a third-person camera for people.
//!
//! Settings are chosen for speed: the scenes turn MuJoCo's shadow map and multisampling off
//! (`scenes/common/arena.xml`), sites are hidden, geoms outside the view are not drawn (the
//! picture is the same pixel for pixel), and llvmpipe rasterises in the calling thread
//! (`LP_NUM_THREADS=0` unless the user set it), which at 64×64 is faster than its worker pool.

use std::path::Path;
use std::sync::Once;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::render::{RenderError, Renderer};
use crate::sim::robot::ArmHandles;

/// Packages that provide EGL on Debian/Ubuntu.

/// An RGB image, row-major, top row first, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixels, RGB interleaved.
    pub rgb: Vec<u8>,
}

impl Image {
    /// Writes the image as PNG, atomically (temporary file, then rename).
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let buf = image::RgbImage::from_raw(self.width as u32, self.height as u32, self.rgb.clone())
            .ok_or_else(|| Error::Invalid("image buffer has the wrong size".into()))?;
        let mut png = std::io::Cursor::new(Vec::new());
        buf.write_to(&mut png, image::ImageFormat::Png).map_err(|e| Error::Io {
            op: "encoding",
            path: path.to_path_buf(),
            error: std::io::Error::other(e),
        })?;
        crate::files::write_atomic(path, png.get_ref())
    }

    /// Mean absolute per-byte difference to another image of the same size.
    pub fn mean_abs_diff(&self, other: &Image) -> f64 {
        let n = self.rgb.len().min(other.rgb.len()).max(1);
        self.rgb.iter().zip(&other.rgb).map(|(a, b)| (*a as f64 - *b as f64).abs()).sum::<f64>() / n as f64
    }

    /// Standard deviation of the bytes (0 for a blank image).
    pub fn std_dev(&self) -> f64 {
        let n = self.rgb.len().max(1) as f64;
        let m = self.rgb.iter().map(|&v| v as f64).sum::<f64>() / n;
        (self.rgb.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n).sqrt()
    }
}

/// What a wrist image holds per pixel: RGB (the paper's input) or RGB-D (a fourth byte, the
/// distance from the camera, [`depth_byte`]; the paper names 3D vision as future work).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channels {
    /// 3 bytes per pixel: R, G, B.
    #[default]
    Rgb,
    /// 4 bytes per pixel: R, G, B, depth.
    Rgbd,
}

impl Channels {
    /// Bytes (and network input channels) per pixel: 3 or 4.
    pub fn count(self) -> usize {
        match self {
            Channels::Rgb => 3,
            Channels::Rgbd => 4,
        }
    }

    /// "rgb" or "rgbd".
    pub fn name(self) -> &'static str {
        match self {
            Channels::Rgb => "rgb",
            Channels::Rgbd => "rgbd",
        }
    }
}

/// Depth (m from the camera) that the depth byte's 255 stands for; nearer is linear in between
/// (3.1 mm per step). The wrist camera starts 50 cm above the table, so the table stays in range.
pub const DEPTH_RANGE_M: f32 = 0.8;

/// The depth byte of a distance `d` (m): `round(255 · d / DEPTH_RANGE_M)`, clamped to 0..=255.
pub fn depth_byte(d: f32) -> u8 {
    (d / DEPTH_RANGE_M * 255.0).round().clamp(0.0, 255.0) as u8
}

static LP_THREADS: Once = Once::new();

fn single_thread_rasteriser() {
    LP_THREADS.call_once(|| {
        if std::env::var_os("LP_NUM_THREADS").is_none() {
            std::env::set_var("LP_NUM_THREADS", "0");
        }
    });
}

/// One offscreen camera. Not `Send`: build it in the thread that uses it.
pub struct Camera {
    renderer: Renderer,
    channels: Channels,
    noise: Option<crate::sim::realism::ImageNoise>,
}

fn render_error(e: RenderError) -> Error {
    match e {
        RenderError::Egl(m) => Error::Render {
            message: format!("the offscreen renderer failed ({m})"),
            hint: crate::sim::gl::GL_HINT.into(),
        },
        RenderError::OtherModel => Error::Invalid(
            "a camera was asked to draw the state of another model than the one it was built for (build one camera per scene)"
                .into(),
        ),
        RenderError::ReadBack(m) => Error::Render { message: format!("reading the pixels back failed ({m})"), hint: String::new() },
    }
}

impl Camera {
    /// A camera rendering the model's camera `cam_id` at `width`×`height`. `show_group3`
    /// shows geom group 3 (task-space outline and other marks for people).
    pub fn new(model: &MjModel, cam_id: usize, width: usize, height: usize, show_group3: bool) -> Result<Self> {
        Self::with_channels(model, cam_id, width, height, show_group3, Channels::Rgb)
    }

    /// [`Camera::new`] delivering `channels` per pixel in [`Camera::render_into`].
    pub fn with_channels(
        model: &MjModel,
        cam_id: usize,
        width: usize,
        height: usize,
        show_group3: bool,
        channels: Channels,
    ) -> Result<Self> {
        single_thread_rasteriser();
        let vis = &model.vis().global;
        if width > vis.offwidth as usize || height > vis.offheight as usize {
            return Err(Error::Render {
                message: format!(
                    "{width}×{height} is larger than the model's offscreen buffer {}×{}",
                    vis.offwidth, vis.offheight
                ),
                hint: "How to fix: raise <visual><global offwidth offheight> in the scene, or ask for a smaller image."
                    .into(),
            });
        }
        let groups = [1, 1, 1, show_group3 as u8, 0, 0];
        let renderer =
            Renderer::new(model, cam_id, width, height, groups, channels == Channels::Rgbd).map_err(render_error)?;
        Ok(Camera { renderer, channels, noise: None })
    }

    /// The wrist camera at `size`×`size`, RGB.
    pub fn wrist(model: &MjModel, arm: &ArmHandles, size: usize) -> Result<Self> {
        Self::new(model, arm.wrist_cam, size, size, false)
    }

    /// The wrist camera at `size`×`size` delivering what a network takes (`channels`).
    pub fn wrist_for(model: &MjModel, arm: &ArmHandles, size: usize, channels: Channels) -> Result<Self> {
        Self::with_channels(model, arm.wrist_cam, size, size, false, channels)
    }

    /// The third-person camera.
    pub fn scene(model: &MjModel, arm: &ArmHandles, width: usize, height: usize) -> Result<Self> {
        Self::new(model, arm.scene_cam, width, height, true)
    }

    /// Draws every geom, as MuJoCo's own renderer does (`false`), or drops those outside the
    /// view first (`true`, the default; the picture is the same: [`super::render`]).
    pub fn set_culling(&mut self, on: bool) {
        self.renderer.set_culling(on);
    }

    /// Whether this camera drops geoms outside its view before drawing.
    pub fn culls(&self) -> bool {
        self.renderer.culls()
    }

    /// Geoms dropped by culling and geoms drawn, over this camera's life.
    pub fn cull_counts(&self) -> (u64, u64) {
        self.renderer.cull_counts()
    }

    /// Renders the current state into a new RGB image (a depth channel is left out).
    pub fn render<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Image> {
        self.renderer.render(data).map_err(render_error)?;
        let (width, height) = self.size();
        Ok(Image { width, height, rgb: self.renderer.rgb().to_vec() })
    }

    /// Bytes of one image from [`Camera::render_into`]: width · height · [`Camera::channels`].
    pub fn image_len(&self) -> usize {
        let (w, h) = self.size();
        w * h * self.channels.count()
    }

    /// Renders the current state into `out` ([`Camera::image_len`] bytes), pixel by pixel
    /// R, G, B (and the [`depth_byte`]).
    pub fn render_into<M: ModelType>(&mut self, data: &mut MjData<M>, out: &mut [u8]) -> Result<()> {
        let need = self.image_len();
        if out.len() != need {
            return Err(Error::Invalid(format!("render buffer holds {} bytes, image needs {need}", out.len())));
        }
        self.renderer.render(data).map_err(render_error)?;
        let px = self.renderer.rgb();
        let r = match (self.channels, self.renderer.depth()) {
            (Channels::Rgb, _) => out.copy_from_slice(px),
            (Channels::Rgbd, Some(depth)) => {
                for ((o, rgb), &d) in out.chunks_exact_mut(4).zip(px.chunks_exact(3)).zip(depth) {
                    o[..3].copy_from_slice(rgb);
                    o[3] = depth_byte(d);
                }
            }
            (Channels::Rgbd, None) => {
                return Err(Error::Render { message: "renderer returned no depth buffer".into(), hint: String::new() })
            }
        };
        if let Some(n) = &mut self.noise {
            n.apply(out);
        }
        Ok(r)
    }

    /// Adds `noise` (sensor noise and exposure, [`crate::sim::realism`]) to every image
    /// [`Camera::render_into`] delivers from now on (`None`: the renderer's pixels as they are).
    pub fn set_noise(&mut self, noise: Option<crate::sim::realism::ImageNoise>) {
        self.noise = noise;
    }

    /// Displaces the camera from where the model puts it by `error`, in the camera's frame
    /// (a camera that moved on its mount; `None`: back in place).
    pub fn set_view_error(&mut self, error: Option<nalgebra::Isometry3<f64>>) {
        self.renderer.set_view_error(error);
    }

    /// What [`Camera::render_into`] delivers per pixel.
    pub fn channels(&self) -> Channels {
        self.channels
    }

    /// Image size (width, height).
    pub fn size(&self) -> (usize, usize) {
        self.renderer.size()
    }
}
