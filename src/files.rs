//! Atomic writes: every file and directory the harness produces (results, datasets, networks,
//! demos, episode records, generated scenes) is written under a temporary name beside its
//! destination and renamed into place, so an interrupted run never leaves half a file behind.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

static SERIAL: AtomicU64 = AtomicU64::new(0);

/// A fresh temporary path beside `path` (`.NAME.tmp-PID-N.EXT`): unique per process and call,
/// and ending in the destination's extension (writers that pick the format from it need that).
pub fn temp_sibling(path: &Path) -> PathBuf {
    let n = SERIAL.fetch_add(1, Ordering::Relaxed);
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("file");
    let name = match path.extension().and_then(|s| s.to_str()) {
        Some(ext) => format!(".{stem}.tmp-{}-{n}.{ext}", std::process::id()),
        None => format!(".{stem}.tmp-{}-{n}", std::process::id()),
    };
    path.with_file_name(name)
}

fn create_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => std::fs::create_dir_all(p).map_err(Error::io("creating", p)),
        _ => Ok(()),
    }
}

/// Moves a finished temporary file or directory onto `path` (replacing a directory there); on
/// failure the temporary is removed, so no error leaves a partial file behind.
pub fn commit(tmp: &Path, path: &Path) -> Result<()> {
    let r = (|| {
        if tmp.is_dir() && path.is_dir() {
            std::fs::remove_dir_all(path).map_err(Error::io("removing", path))?;
        }
        std::fs::rename(tmp, path).map_err(Error::io("renaming into", path))
    })();
    if r.is_err() {
        remove_any(tmp);
    }
    r
}

/// Removes a file or a directory tree, ignoring errors (cleanup of our own temporaries).
fn remove_any(p: &Path) {
    if p.is_dir() {
        let _ = std::fs::remove_dir_all(p);
    } else {
        let _ = std::fs::remove_file(p);
    }
}

/// Writes `contents` to `path` atomically, creating its directory; a failed write (disk full)
/// leaves nothing behind.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    create_parent(path)?;
    let tmp = temp_sibling(path);
    if let Err(e) = std::fs::write(&tmp, contents) {
        remove_any(&tmp);
        return Err(Error::io("writing", &tmp)(e));
    }
    commit(&tmp, path)
}

/// The process id in a temporary's name from [`temp_sibling`] (`.NAME.tmp-PID-N[.EXT]`).
pub fn temp_owner(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let rest = &name[name.rfind(".tmp-")? + 5..];
    rest.split('-').next()?.parse().ok()
}

/// Whether process `pid` is alive on this machine.
pub fn process_alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Builds the directory `dir` atomically: `fill` writes its files into a temporary directory,
/// which then replaces `dir` in one rename.
pub fn write_dir_atomic(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    create_parent(dir)?;
    let tmp = temp_sibling(dir);
    std::fs::create_dir_all(&tmp).map_err(Error::io("creating", &tmp))?;
    if let Err(e) = fill(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    commit(&tmp, dir)
}

/// Checks, before any work, that `dir` can be created and written (a probe file is written and
/// removed); the error names the directory, the option it came from (`--out`, `--cache`) and the
/// fix.
pub fn ensure_writable_dir(dir: &Path, option: &str) -> Result<()> {
    let fail = |what: &str, e: std::io::Error| {
        Error::Invalid(format!("{option} {}: {what} ({e}); pass another directory with {option} DIR", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| fail("cannot be created", e))?;
    let probe = dir.join(format!(".write-test-{}", std::process::id()));
    std::fs::write(&probe, b"ok").map_err(|e| fail("is not writable", e))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}
