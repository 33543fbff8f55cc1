//! Scene files: every `scenes/NAME.xml` is a scene called NAME (shared parts live in
//! `scenes/common/` and are included, not listed). Names are the contract between the Rust code
//! and the MJCF: looked up once, at load time.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mujoco_rs::prelude::*;

use crate::error::{Error, Result};

/// The scene directory: `$C2F_SCENES` if set (and not empty), else `scenes/` in the data root
/// ([`crate::paths`]).
pub fn scenes_dir() -> PathBuf {
    match std::env::var_os("C2F_SCENES") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => crate::paths::data("scenes"),
    }
}

/// Every scene name, sorted.
pub fn list() -> Result<Vec<String>> {
    let dir = scenes_dir();
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(Error::io("listing scenes in", &dir))? {
        let entry = entry.map_err(Error::io("listing scenes in", &dir))?;
        let p = entry.path();
        if p.extension().is_some_and(|e| e == "xml") && p.is_file() {
            if let Some(stem) = p.file_stem().and_then(|s| s.to_str()) {
                names.push(stem.to_string());
            }
        }
    }
    names.sort();
    Ok(names)
}

/// The MJCF file of a named scene; an unknown name is an error listing the available ones.
pub fn path(name: &str) -> Result<PathBuf> {
    let names = list()?;
    if names.iter().any(|n| n == name) {
        Ok(scenes_dir().join(format!("{name}.xml")))
    } else {
        Err(Error::UnknownScene { name: name.to_string(), available: names })
    }
}

/// MuJoCo's warnings go to our stderr, prefixed, instead of its default handler (which also
/// drops a `MUJOCO_LOG.TXT` into the current directory).
unsafe extern "C" fn mujoco_warning(msg: *const std::ffi::c_char) {
    if !msg.is_null() {
        // SAFETY: MuJoCo passes a NUL-terminated message that lives for the call.
        let text = unsafe { std::ffi::CStr::from_ptr(msg) }.to_string_lossy();
        eprintln!("MuJoCo warning: {text}");
    }
}

/// Installs [`mujoco_warning`] once per process, before the first model is loaded.
pub fn route_mujoco_warnings() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // SAFETY: the hook is written once, before any model exists, so no MuJoCo call reads it
    // concurrently; the function has the signature MuJoCo expects.
    ONCE.call_once(|| unsafe { mujoco_rs::mujoco_c::mju_user_warning = Some(mujoco_warning) });
}

/// Loads an MJCF file; MuJoCo's message and the file path are kept in the error.
pub fn load_file(path: &Path) -> Result<Arc<MjModel>> {
    route_mujoco_warnings();
    if !path.is_file() {
        return Err(Error::ModelLoad { path: path.to_path_buf(), message: "no such file".into() });
    }
    match MjModel::from_xml(path) {
        Ok(m) => Ok(Arc::new(m)),
        Err(e) => {
            let message = match e {
                // mujoco-rs keeps 100 bytes of MuJoCo's message: load once more for all of it.
                MjModelError::LoadFailed(s) => full_load_error(path).unwrap_or(s),
                other => format!("{other:?}"),
            };
            Err(Error::ModelLoad { path: path.to_path_buf(), message })
        }
    }
}

/// MuJoCo's whole message for a file that does not load (up to 4 kB), from a second load of it.
fn full_load_error(path: &Path) -> Option<String> {
    let c = std::ffi::CString::new(path.to_str()?).ok()?;
    let mut buf = vec![0 as std::os::raw::c_char; 4096];
    // SAFETY: a valid C path, no VFS and a buffer of the size given; a model that loads after
    // all is freed at once.
    let m = unsafe {
        mujoco_rs::mujoco_c::mj_loadXML(
            c.as_ptr(),
            std::ptr::null(),
            buf.as_mut_ptr(),
            buf.len() as std::os::raw::c_int,
        )
    };
    if !m.is_null() {
        // SAFETY: the model was just made by mj_loadXML and is used nowhere else.
        unsafe { mujoco_rs::mujoco_c::mj_deleteModel(m) };
        return None;
    }
    // SAFETY: MuJoCo writes a NUL-terminated message into the buffer.
    let msg = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().trim().to_string();
    (!msg.is_empty()).then_some(msg)
}

/// Loads a named scene.
pub fn load(name: &str) -> Result<Arc<MjModel>> {
    load_file(&path(name)?)
}
