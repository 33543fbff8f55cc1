//! One offscreen MuJoCo camera drawn through EGL or OSMesa ([`super::gl`]), with exact view-frustum culling: a geom
//! whose bounding sphere lies wholly outside the camera's view volume is dropped from the
//! scene before MuJoCo draws it, so the picture is the same pixel for pixel and the renderer
//! does less work.
//!
//! Why: on Mesa's software rasteriser a 64×64 wrist view costs what its geometry costs. The
//! arm's 21 capsules and cylinders are most of the vertices in every scene, and from the wrist
//! camera almost all of them are behind or beside the view. Drawing several views into one
//! buffer (batching) saves only the read-back, which is not where the time goes (measured by
//! `examples/batch_render.rs`); culling saves the geometry (`cargo bench --bench sim`).
//!
//! Culling is exact only when a geom outside the view cannot change a pixel inside it. MuJoCo
//! breaks that with shadows (an unseen geom casts one) and reflections (an unseen geom is
//! mirrored into view); a camera on a model with either, with a stereo or orthographic camera,
//! or with a scene transform, draws every geom.
//!
//! All GL work in the process (making a context, drawing and reading back, freeing it) holds
//! one lock, [`GL_LOCK`]. Mesa 22.3's llvmpipe (Debian 12's) crashed now and then when two
//! threads rendered at once: segfaults in `swrast_dri.so`, each in the loop of
//! `lp_scene_is_resource_referenced` that walks a scene's resource list (one in a 45-minute
//! parallel evaluation, two in tests under load, and one reproduced by `examples/gl_stress.rs`
//! after about 6 minutes of two rendering threads; with the lock, 600,000 renders ran clean).
//! Building the scene (`mjv_updateScene`) and culling need no GL and stay outside the lock. The
//! price: two threads that do nothing but render draw about as fast as one (collecting a
//! dataset, mostly rendering, takes up to 1.7× as long); training and physics are untouched.

use std::mem::ManuallyDrop;
use std::num::NonZero;
use std::sync::{Mutex, MutexGuard};

use mujoco_rs::mujoco_c::{mjtObj, mjvGLCamera};
use mujoco_rs::prelude::*;
use mujoco_rs::vis_common::flip_image_vertically;
use mujoco_rs::wrappers::mj_model::traits::ModelType;

/// Headroom for MuJoCo's decorative geoms on top of the model's own (mujoco-rs uses the same).
const EXTRA_GEOMS: usize = 100;

/// Safety margins of the culling test: a bounding sphere grows by this fraction plus
/// [`CULL_MARGIN_M`], and the view volume's sides open by the same fraction, so rounding
/// in MuJoCo's single-precision scene never culls a geom that reaches into the view.
const CULL_SLACK: f64 = 0.01;
/// See [`CULL_SLACK`] (metres).
const CULL_MARGIN_M: f64 = 0.002;

/// Held by every GL call this module makes (see the module's documentation).
pub static GL_LOCK: Mutex<()> = Mutex::new(());

/// [`GL_LOCK`], also after a thread panicked while holding it (the lock guards no data).
pub fn gl_lock() -> MutexGuard<'static, ()> {
    GL_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why rendering failed (the caller turns it into its own error).
#[derive(Debug)]
pub enum RenderError {
    /// No offscreen GL context (EGL or OSMesa) could be made.
    Egl(String),
    /// `data` belongs to another model than the renderer was built for.
    OtherModel,
    /// MuJoCo refused to read the pixels back.
    ReadBack(String),
}

pub use super::gl::Gl;

/// One offscreen camera: RGB (and optionally depth in metres) of `width`×`height`, top row first.
/// Not `Send`: build it in the thread that uses it.
pub struct Renderer {
    // Freed in `Drop`, under the GL lock with `gl` current, `context` first.
    context: ManuallyDrop<MjrContext>,
    gl: ManuallyDrop<Gl>,
    scene: MjvScene,
    option: MjvOption,
    camera: MjvCamera,
    width: usize,
    height: usize,
    rgb: Vec<u8>,
    depth: Option<Vec<f32>>,
    near: f32,
    far: f32,
    /// Per model geom, its bounding-sphere radius, or `None` when culling cannot be exact.
    rbound: Option<Vec<f64>>,
    cull: bool,
    culled: u64,
    drawn: u64,
    /// The camera's error in its own frame (MuJoCo's: x right, y up, looking along −z), applied
    /// to the scene's OpenGL cameras after every update.
    view_error: Option<nalgebra::Isometry3<f64>>,
}

impl Renderer {
    /// A renderer of the model's camera `cam_id` (`geomgroup` as MuJoCo's option; sites hidden).
    pub fn new(
        model: &MjModel,
        cam_id: usize,
        width: usize,
        height: usize,
        geomgroup: [u8; 6],
        depth: bool,
    ) -> Result<Renderer, RenderError> {
        let nz = |v: usize| NonZero::new(v as u32).ok_or_else(|| RenderError::Egl("zero-sized image".into()));
        let (gl, context) = {
            let _gl = gl_lock();
            let gl = Gl::new(nz(width)?, nz(height)?)?;
            // SAFETY: `gl` made its context current in this thread.
            let mut context = unsafe { MjrContext::new(model) };
            context.offscreen();
            (ManuallyDrop::new(gl), ManuallyDrop::new(context))
        };
        let scene = MjvScene::new(model, model.ffi().ngeom as usize + EXTRA_GEOMS);
        let option = MjvOption { sitegroup: [0; 6], geomgroup, ..Default::default() };
        // The depth buffer's clip planes in metres, as mujoco-rs computes them.
        let map = &model.vis().map;
        let extent = model.stat().extent as f32;
        let (near, far) = (map.znear * extent, map.zfar * extent);
        Ok(Renderer {
            context,
            scene,
            gl,
            option,
            camera: MjvCamera::new_fixed(cam_id),
            width,
            height,
            rgb: vec![0; width * height * 3],
            depth: depth.then(|| vec![0.0; width * height]),
            near,
            far,
            rbound: exact_culling(model).then(|| model.geom_rbound().to_vec()),
            cull: true,
            culled: 0,
            drawn: 0,
            view_error: None,
        })
    }

    /// Displaces the camera by `error` in its own frame from now on (`None`: where the model puts
    /// it).
    pub fn set_view_error(&mut self, error: Option<nalgebra::Isometry3<f64>>) {
        self.view_error = error;
    }

    /// Turns culling off (every geom drawn, as MuJoCo's own renderer does) or back on.
    pub fn set_culling(&mut self, on: bool) {
        self.cull = on;
    }

    /// Whether geoms outside the view are dropped before drawing (false when the model has
    /// shadows or reflections, or culling was turned off).
    pub fn culls(&self) -> bool {
        self.cull && self.rbound.is_some()
    }

    /// Geoms dropped by culling and geoms drawn, over this renderer's life.
    pub fn cull_counts(&self) -> (u64, u64) {
        (self.culled, self.drawn)
    }

    /// Draws `data`'s state and reads the pixels back.
    pub fn render<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<(), RenderError> {
        if !self.scene.is_compatible_with_model(data.model()) {
            return Err(RenderError::OtherModel);
        }
        self.scene.update(data, &self.option, &MjvPerturb::default(), &mut self.camera);
        if let Some(e) = &self.view_error {
            // SAFETY: the scene was just updated; only its two eye cameras' poses change.
            let s = unsafe { self.scene.ffi_mut() };
            for cam in s.camera.iter_mut() {
                displace(cam, e);
            }
        }
        if self.cull {
            if let Some(rbound) = &self.rbound {
                // SAFETY: the scene was just updated; `cull` only drops entries of its geom
                // array, keeping the rest in order.
                let dropped = cull(unsafe { self.scene.ffi_mut() }, rbound, self.width as f64 / self.height as f64);
                self.culled += dropped as u64;
            }
        }
        self.drawn += self.scene.ngeom() as u64;
        let vp = MjrRectangle::new(0, 0, self.width as i32, self.height as i32);
        {
            let _gl = gl_lock();
            self.gl.make_current()?;
            self.scene.render(&vp, &self.context);
            self.context
                .read_pixels(Some(&mut self.rgb), self.depth.as_deref_mut(), &vp)
                .map_err(|e| RenderError::ReadBack(format!("{e:?}")))?;
        }
        // OpenGL reads bottom-up.
        flip_image_vertically(&mut self.rgb, self.height, self.width * 3);
        if let Some(depth) = self.depth.as_deref_mut() {
            flip_image_vertically(depth, self.height, self.width);
            let (near, far) = (self.near, self.far);
            for v in depth {
                *v = near / (1.0 - *v * (1.0 - near / far));
            }
        }
        Ok(())
    }

    /// Image size (width, height).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The last render's RGB bytes.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The last render's depth (m from the camera plane), when asked for.
    pub fn depth(&self) -> Option<&[f32]> {
        self.depth.as_deref()
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        let _gl = gl_lock();
        // MuJoCo frees the context's GL objects, which needs this context current; then the
        // EGL context and surface go.
        let _ = self.gl.make_current();
        // SAFETY: dropped once, here; neither field is used afterwards.
        unsafe {
            ManuallyDrop::drop(&mut self.context);
            ManuallyDrop::drop(&mut self.gl);
        }
    }
}

/// Moves an OpenGL camera by `e`, given in the camera's own frame (x = forward × up, y = up,
/// z = −forward).
fn displace(cam: &mut mujoco_rs::mujoco_c::mjvGLCamera, e: &nalgebra::Isometry3<f64>) {
    use nalgebra::{Matrix3, Vector3};
    let v = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let (f, u) = (v(cam.forward).normalize(), v(cam.up).normalize());
    let r = Matrix3::from_columns(&[f.cross(&u), u, -f]);
    let pos = v(cam.pos) + r * e.translation.vector;
    let turned = r * e.rotation.to_rotation_matrix().matrix();
    let (f2, u2) = (-turned.column(2).into_owned(), turned.column(1).into_owned());
    let out = |x: Vector3<f64>| [x.x as f32, x.y as f32, x.z as f32];
    (cam.pos, cam.forward, cam.up) = (out(pos), out(f2), out(u2));
}

/// Whether a geom outside the view can never change a pixel in it: no shadow-casting light
/// with a shadow map, and no reflective material.
fn exact_culling(model: &MjModel) -> bool {
    let shadows = model.vis().quality.shadowsize > 0 && model.light_castshadow().iter().any(|&c| c);
    let mirrors = model.mat_reflectance().iter().any(|&r| r > 0.0);
    !shadows && !mirrors
}

/// The view volume of MuJoCo's OpenGL camera, as `mjr_render` sets it up for a viewport of
/// `aspect` (width / height): planes through the eye, plus near and far.
struct Frustum {
    pos: [f64; 3],
    right: [f64; 3],
    up: [f64; 3],
    forward: [f64; 3],
    near: f64,
    far: f64,
    /// Left, right, bottom, top edges of the near plane (view coordinates).
    edges: [f64; 4],
}

fn f64s(v: [f32; 3]) -> [f64; 3] {
    v.map(f64::from)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Frustum {
    /// The mono view of the scene's two eye cameras (`mjr_render` draws their average, the eyes
    /// being half the interpupillary distance to either side); `None` for the views culling
    /// leaves alone (stereo, orthographic, or eyes not side by side).
    fn of(cams: &[mjvGLCamera; 2], aspect: f64) -> Option<Frustum> {
        let (c, o) = (&cams[0], &cams[1]);
        let side_by_side = c.forward == o.forward && c.up == o.up && c.frustum_center == o.frustum_center;
        let same_volume = c.frustum_bottom == o.frustum_bottom
            && c.frustum_top == o.frustum_top
            && c.frustum_width == o.frustum_width
            && c.frustum_near == o.frustum_near
            && c.frustum_far == o.frustum_far;
        if !side_by_side || !same_volume || c.orthographic != 0 || o.orthographic != 0 || c.frustum_near <= 0.0 {
            return None;
        }
        let (forward, up) = (f64s(c.forward), f64s(c.up));
        let right = [
            forward[1] * up[2] - forward[2] * up[1],
            forward[2] * up[0] - forward[0] * up[2],
            forward[0] * up[1] - forward[1] * up[0],
        ];
        let (bottom, top) = (f64::from(c.frustum_bottom), f64::from(c.frustum_top));
        // mjr_render widens the frustum to the viewport's aspect ratio; take the wider of that
        // and the camera's own width, then open every side by the slack.
        let half = (0.5 * aspect * (top - bottom)).max(f64::from(c.frustum_width)) * (1.0 + CULL_SLACK);
        let centre = f64::from(c.frustum_center);
        let mid = 0.5 * (top + bottom);
        let half_h = 0.5 * (top - bottom) * (1.0 + CULL_SLACK);
        Some(Frustum {
            pos: [0, 1, 2].map(|i| 0.5 * (f64::from(c.pos[i]) + f64::from(o.pos[i]))),
            right,
            up,
            forward,
            near: f64::from(c.frustum_near),
            far: f64::from(c.frustum_far),
            edges: [centre - half, centre + half, mid - half_h, mid + half_h],
        })
    }

    /// Whether a sphere at `p` of radius `r` lies wholly outside the view volume.
    fn outside(&self, p: [f64; 3], r: f64) -> bool {
        let v = [p[0] - self.pos[0], p[1] - self.pos[1], p[2] - self.pos[2]];
        let (x, y, z) = (dot(v, self.right), dot(v, self.up), dot(v, self.forward));
        if z + r < self.near || z - r > self.far {
            return true;
        }
        let n = self.near;
        let [l, rt, b, t] = self.edges;
        // Signed distances to the four side planes, positive inside.
        let side = |a: f64, e: f64, sign: f64| sign * (a * n - e * z) / (n * n + e * e).sqrt();
        side(x, l, 1.0) < -r || side(x, rt, -1.0) < -r || side(y, b, 1.0) < -r || side(y, t, -1.0) < -r
    }
}

/// Drops the model geoms of `scene` that lie wholly outside its camera's view; returns how many.
/// Decorations and geoms without a bounding sphere (planes, height fields) are always kept.
fn cull(scene: &mut mujoco_rs::mujoco_c::mjvScene, rbound: &[f64], aspect: f64) -> usize {
    if scene.enabletransform != 0 || scene.stereo != 0 {
        return 0;
    }
    let Some(frustum) = Frustum::of(&scene.camera, aspect) else { return 0 };
    let n = scene.ngeom.max(0) as usize;
    if n == 0 || scene.geoms.is_null() {
        return 0;
    }
    // SAFETY: MuJoCo keeps `ngeom` initialised geoms at `geoms`.
    let geoms = unsafe { std::slice::from_raw_parts_mut(scene.geoms, n) };
    let mut kept = 0;
    for i in 0..n {
        let g = &geoms[i];
        let bound = (g.objtype == mjtObj::mjOBJ_GEOM as i32)
            .then(|| rbound.get(g.objid as usize).copied())
            .flatten()
            .filter(|&r| r > 0.0 && r.is_finite());
        let out = bound.is_some_and(|r| frustum.outside(f64s(g.pos), r * (1.0 + CULL_SLACK) + CULL_MARGIN_M));
        if !out {
            if kept != i {
                geoms[kept] = geoms[i].clone();
            }
            kept += 1;
        }
    }
    scene.ngeom = kept as i32;
    n - kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_looking_down_x() -> Frustum {
        // At the origin, looking along +x, up +z; 90° vertical field of view, near 0.1, far 10.
        Frustum {
            pos: [0.0; 3],
            forward: [1.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            right: [0.0, -1.0, 0.0],
            near: 0.1,
            far: 10.0,
            edges: [-0.1, 0.1, -0.1, 0.1],
        }
    }

    #[test]
    fn a_sphere_is_culled_only_when_wholly_outside_the_view() {
        let f = camera_looking_down_x();
        // In front, in view.
        assert!(!f.outside([1.0, 0.0, 0.0], 0.1));
        // Behind the eye, and behind the near plane but reaching through it.
        assert!(f.outside([-0.5, 0.0, 0.0], 0.1));
        assert!(!f.outside([0.05, 0.0, 0.0], 0.06));
        // Beyond the far plane.
        assert!(f.outside([10.5, 0.0, 0.0], 0.1));
        // Beside the 45° side plane y = x: the sphere at (1, 1.5) is 0.354 from it.
        assert!(f.outside([1.0, 1.5, 0.0], 0.3));
        assert!(!f.outside([1.0, 1.5, 0.0], 0.4));
        // Above the top plane z = x likewise, and below the bottom one.
        assert!(f.outside([1.0, 0.0, 1.5], 0.3));
        assert!(!f.outside([1.0, 0.0, 1.5], 0.4));
        assert!(f.outside([1.0, 0.0, -1.5], 0.3));
    }
}
