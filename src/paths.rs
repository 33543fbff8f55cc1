//! Where the harness finds its data (scenes, demos, textures, meshes) at run time, so a binary
//! runs from any directory and keeps working when copied or installed away from its checkout.
//!
//! The data root is the first of: `$C2F_HOME` (if set and not empty); the executable's directory
//! or one of its ancestors, or `<exe>/../share/c2f`, holding `scenes/common/robot.xml`; the
//! working directory or one of its ancestors holding it; the checkout the binary was built from.
//! `$C2F_SCENES` still overrides the scene directory alone.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const MARKER: &str = "scenes/common/robot.xml";

fn holds_data(dir: &Path) -> bool {
    dir.join(MARKER).is_file()
}

fn search_up(start: &Path) -> Option<PathBuf> {
    start.ancestors().find(|d| holds_data(d)).map(Path::to_path_buf)
}

/// The data root (looked up once per process).
pub fn data_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        if let Some(h) = std::env::var_os("C2F_HOME").filter(|h| !h.is_empty()) {
            return PathBuf::from(h);
        }
        let exe = std::env::current_exe().ok().and_then(|e| e.canonicalize().ok());
        if let Some(dir) = exe.as_deref().and_then(Path::parent) {
            if let Some(r) = search_up(dir) {
                return r;
            }
            let share = dir.join("../share/c2f");
            if holds_data(&share) {
                return share;
            }
        }
        if let Some(r) = std::env::current_dir().ok().and_then(|d| search_up(&d)) {
            return r;
        }
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    })
}

/// `data_root()/rel`.
pub fn data(rel: &str) -> PathBuf {
    data_root().join(rel)
}
