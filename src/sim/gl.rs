//! The offscreen OpenGL context MuJoCo draws into: EGL (a pbuffer on the first EGL device that
//! gives one, Mesa's software device included) or OSMesa (Mesa's off-screen library, loaded at
//! run time, so a machine with only one of the two still builds and runs).
//!
//! One backend per process: MuJoCo's GL loader binds the first context's platform for the whole
//! process (`mjGladLoadGL` runs once), so the choice is made once, before the first context:
//! - `C2F_GL=egl|osmesa`, else MuJoCo's own `MUJOCO_GL=egl|osmesa`, forces one (any other value is
//!   an error that names the two);
//! - otherwise EGL, and when no EGL device gives a context, OSMesa, said once on stderr.
//!
//! OSMesa is opened with `RTLD_GLOBAL` so that MuJoCo's loader finds `OSMesaGetProcAddress` in
//! the global scope; glutin opens libEGL locally, so an EGL library tried first and given up on
//! does not capture MuJoCo's loader. Both backends run Mesa's llvmpipe and MuJoCo draws into its
//! own framebuffer object, so the pixels are the same byte for byte (`tests/gl_backends.rs`).

use std::ffi::c_void;
use std::num::NonZero;
use std::sync::OnceLock;

use glutin::api::egl::context::PossiblyCurrentContext;
use glutin::api::egl::device::Device;
use glutin::api::egl::display::Display;
use glutin::api::egl::surface::Surface;
use glutin::config::{ConfigSurfaceTypes, ConfigTemplateBuilder};
use glutin::context::{ContextApi, ContextAttributesBuilder, GlProfile, Version};
use glutin::prelude::*;
use glutin::surface::{PbufferSurface, SurfaceAttributesBuilder};

use super::render::RenderError;

/// An offscreen GL backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// EGL with a pbuffer surface.
    Egl,
    /// Mesa's OSMesa.
    OsMesa,
}

impl Backend {
    /// "egl", "osmesa".
    pub fn name(self) -> &'static str {
        match self {
            Backend::Egl => "egl",
            Backend::OsMesa => "osmesa",
        }
    }
}

/// Which libraries provide the backends, for error messages.
pub const GL_HINT: &str = "How to fix: install Mesa's EGL (Debian/Ubuntu: `apt-get install libegl1 libegl-mesa0 \
libgl1-mesa-dri`) or Mesa's OSMesa (`apt-get install libosmesa6`); on headless machines Mesa's software renderer \
(llvmpipe) is enough. Force one with C2F_GL=egl or C2F_GL=osmesa (MuJoCo's MUJOCO_GL is honoured too).";

/// The backend asked for in the environment (`C2F_GL`, then `MUJOCO_GL`), if any.
pub fn requested() -> Result<Option<Backend>, RenderError> {
    for var in ["C2F_GL", "MUJOCO_GL"] {
        let Ok(v) = std::env::var(var) else { continue };
        return match v.trim().to_ascii_lowercase().as_str() {
            "egl" => Ok(Some(Backend::Egl)),
            "osmesa" => Ok(Some(Backend::OsMesa)),
            "" => continue,
            other => Err(RenderError::Egl(format!(
                "{var}={other}: c2f renders offscreen with egl or osmesa only (MuJoCo's glfw and glx need a \
                 display); set {var}=egl or {var}=osmesa, or unset it to let c2f choose"
            ))),
        };
    }
    Ok(None)
}

/// The process's backend, chosen at the first context (see the module docs).
static CHOSEN: OnceLock<Result<Backend, String>> = OnceLock::new();

/// The backend this process renders with, once a context was made (`None` before).
pub fn chosen() -> Option<Backend> {
    CHOSEN.get().and_then(|r| r.as_ref().ok().copied())
}

/// A GL context current on an offscreen surface (public for the examples that draw with MuJoCo
/// directly).
pub enum Gl {
    /// EGL: a context on a pbuffer.
    Egl {
        /// The context.
        context: PossiblyCurrentContext,
        /// Its pbuffer.
        surface: Surface<PbufferSurface>,
    },
    /// OSMesa: a context drawing into a buffer of ours.
    OsMesa(OsMesaGl),
}

impl Gl {
    /// A context of the process's backend, made current in this thread (the first call chooses
    /// the backend).
    pub fn new(width: NonZero<u32>, height: NonZero<u32>) -> Result<Gl, RenderError> {
        if let Some(r) = CHOSEN.get() {
            return match r {
                Ok(Backend::Egl) => egl(width, height),
                Ok(Backend::OsMesa) => OsMesaGl::new(width, height).map(Gl::OsMesa),
                Err(e) => Err(RenderError::Egl(e.clone())),
            };
        }
        let (backend, gl) = match requested()? {
            Some(Backend::Egl) => (Backend::Egl, egl(width, height)),
            Some(Backend::OsMesa) => (Backend::OsMesa, OsMesaGl::new(width, height).map(Gl::OsMesa)),
            None => match egl(width, height) {
                Ok(gl) => (Backend::Egl, Ok(gl)),
                Err(RenderError::Egl(why_egl)) => match OsMesaGl::new(width, height) {
                    Ok(gl) => {
                        eprintln!("c2f: no EGL device gave a context ({why_egl}); rendering with OSMesa");
                        (Backend::OsMesa, Ok(Gl::OsMesa(gl)))
                    }
                    Err(RenderError::Egl(why_osmesa)) => (
                        Backend::Egl,
                        Err(RenderError::Egl(format!(
                            "neither backend gave a context: EGL ({why_egl}); OSMesa ({why_osmesa})"
                        ))),
                    ),
                    Err(e) => (Backend::OsMesa, Err(e)),
                },
                Err(e) => (Backend::Egl, Err(e)),
            },
        };
        match &gl {
            Ok(_) => {
                let _ = CHOSEN.set(Ok(backend));
            }
            Err(RenderError::Egl(m)) => {
                let _ = CHOSEN.set(Err(m.clone()));
            }
            Err(_) => {}
        }
        gl
    }

    /// Makes this context current in this thread again (another camera may have taken it).
    pub fn make_current(&mut self) -> Result<(), RenderError> {
        match self {
            Gl::Egl { context, surface } => {
                context.make_current(surface).map_err(|e| RenderError::Egl(format!("EGL make current: {e}")))
            }
            Gl::OsMesa(g) => g.make_current(),
        }
    }
}

/// The first EGL device that gives a context (Mesa's software device qualifies), made current in
/// this thread.
fn egl(width: NonZero<u32>, height: NonZero<u32>) -> Result<Gl, RenderError> {
    let devices = Device::query_devices().map_err(|e| RenderError::Egl(format!("no EGL devices ({e})")))?;
    let mut last = String::from("EGL lists no devices");
    for device in devices {
        match on_device(&device, width, height) {
            Ok(gl) => return Ok(gl),
            Err(e) => last = e.to_string(),
        }
    }
    Err(RenderError::Egl(last))
}

fn on_device(device: &Device, width: NonZero<u32>, height: NonZero<u32>) -> glutin::error::Result<Gl> {
    // SAFETY: `device` comes from `Device::query_devices`.
    let display = unsafe { Display::with_device(device, None)? };
    let template = ConfigTemplateBuilder::new()
        .with_surface_type(ConfigSurfaceTypes::PBUFFER)
        .with_alpha_size(0)
        .with_depth_size(24)
        .with_stencil_size(8)
        .build();
    // SAFETY: a valid display and template.
    let config = unsafe { display.find_configs(template)? }
        .next()
        .ok_or(glutin::error::ErrorKind::NotSupported("no pbuffer configuration"))?;
    let attrs = ContextAttributesBuilder::new()
        .with_profile(GlProfile::Compatibility)
        .with_context_api(ContextApi::OpenGl(Some(Version::new(2, 0))))
        .build(None);
    // SAFETY: display and config are valid; MuJoCo needs a compatibility profile.
    let context = unsafe { display.create_context(&config, &attrs)? };
    let surface_attrs = SurfaceAttributesBuilder::<PbufferSurface>::new().build(width, height);
    // SAFETY: display and config are valid; the size is non-zero.
    let surface = unsafe { display.create_pbuffer_surface(&config, &surface_attrs)? };
    let context = context.make_current(&surface)?;
    Ok(Gl::Egl { context, surface })
}

/// OSMesa's entry points, looked up once.
struct OsMesa {
    create: unsafe extern "C" fn(u32, i32, i32, i32, *mut c_void) -> *mut c_void,
    make_current: unsafe extern "C" fn(*mut c_void, *mut c_void, u32, i32, i32) -> u8,
    destroy: unsafe extern "C" fn(*mut c_void),
}

/// The library names tried, in order.
const OSMESA_LIBS: [&str; 3] = ["libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"];

fn osmesa() -> Result<&'static OsMesa, RenderError> {
    static LIB: OnceLock<Result<OsMesa, String>> = OnceLock::new();
    LIB.get_or_init(|| {
        for name in OSMESA_LIBS {
            let c = std::ffi::CString::new(name).expect("no NUL in a library name");
            // SAFETY: dlopen with a valid C string; the handle is kept for the process's life.
            let h = unsafe { libc::dlopen(c.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL) };
            if h.is_null() {
                continue;
            }
            let sym = |s: &str| {
                let c = std::ffi::CString::new(s).expect("no NUL in a symbol name");
                // SAFETY: a valid handle and C string.
                let p = unsafe { libc::dlsym(h, c.as_ptr()) };
                (!p.is_null()).then_some(p).ok_or_else(|| format!("{name} has no {s}"))
            };
            let (create, make_current, destroy) =
                (sym("OSMesaCreateContextExt")?, sym("OSMesaMakeCurrent")?, sym("OSMesaDestroyContext")?);
            // SAFETY: the symbols are OSMesa's, with these C signatures (GL/osmesa.h).
            return Ok(unsafe {
                OsMesa {
                    create: std::mem::transmute::<*mut c_void, _>(create),
                    make_current: std::mem::transmute::<*mut c_void, _>(make_current),
                    destroy: std::mem::transmute::<*mut c_void, _>(destroy),
                }
            });
        }
        Err(format!("none of {} could be loaded", OSMESA_LIBS.join(", ")))
    })
    .as_ref()
    .map_err(|e| RenderError::Egl(e.clone()))
}

/// An OSMesa context and the colour buffer it draws its default framebuffer into (MuJoCo
/// renders into its own offscreen framebuffer object; this buffer only makes the context
/// current).
pub struct OsMesaGl {
    context: *mut c_void,
    buffer: Vec<u8>,
    width: i32,
    height: i32,
}

/// GL_RGBA, OSMesa's colour format.
const OSMESA_RGBA: u32 = 0x1908;
/// GL_UNSIGNED_BYTE.
const GL_UNSIGNED_BYTE: u32 = 0x1401;

impl OsMesaGl {
    /// A context with a 24-bit depth and 8-bit stencil buffer, made current in this thread.
    pub fn new(width: NonZero<u32>, height: NonZero<u32>) -> Result<OsMesaGl, RenderError> {
        let lib = osmesa()?;
        // SAFETY: OSMesa's documented call; a null share list.
        let context = unsafe { (lib.create)(OSMESA_RGBA, 24, 8, 0, std::ptr::null_mut()) };
        if context.is_null() {
            return Err(RenderError::Egl("OSMesaCreateContextExt gave no context".into()));
        }
        let (w, h) = (width.get() as usize, height.get() as usize);
        let mut gl = OsMesaGl { context, buffer: vec![0; w * h * 4], width: w as i32, height: h as i32 };
        gl.make_current()?;
        Ok(gl)
    }

    fn make_current(&mut self) -> Result<(), RenderError> {
        let lib = osmesa()?;
        // SAFETY: our context and a buffer of width × height RGBA bytes that lives as long as it.
        let ok = unsafe {
            (lib.make_current)(self.context, self.buffer.as_mut_ptr().cast(), GL_UNSIGNED_BYTE, self.width, self.height)
        };
        if ok == 0 {
            return Err(RenderError::Egl("OSMesaMakeCurrent failed".into()));
        }
        Ok(())
    }
}

impl Drop for OsMesaGl {
    fn drop(&mut self) {
        if let Ok(lib) = osmesa() {
            // SAFETY: destroyed once, here.
            unsafe { (lib.destroy)(self.context) };
        }
    }
}
