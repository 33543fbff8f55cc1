//! The Python package as a user meets it: a fresh virtual environment, the package installed by
//! README's one command (`pip install ./python`), then its pytest suite (Gymnasium's `check_env`
//! on every environment, a vector env of 2, seeded resets against the bench's poses, numpy-only
//! estimators scored in both benches, bad estimators, the exports). Needs Python ≥ 3.10 with pip
//! and the package registry: without such a Python it is skipped, saying so, unless
//! `C2F_REQUIRE_PYTHON=1` (CI) makes that a failure; `C2F_SKIP_PYTHON=1` skips it outright, except
//! under `C2F_REQUIRE_PYTHON=1`, where it is an error (`.ci/run` unsets it too).

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(cmd: &mut Command, what: &str) {
    let status = cmd.status().unwrap_or_else(|e| panic!("{what}: could not start it: {e}"));
    assert!(status.success(), "{what} failed ({status})");
}

/// Whether a missing Python ≥ 3.10 fails the test (CI: `.ci/run` sets it) or skips it (a user
/// who never touches Python runs `cargo test` as before).
fn required() -> bool {
    std::env::var("C2F_REQUIRE_PYTHON").is_ok_and(|v| v == "1")
}

fn python() -> Option<String> {
    if let Ok(p) = std::env::var("PYTHON") {
        return Some(p);
    }
    // The first python3 of at least 3.10 (gymnasium 1.x needs it).
    for p in ["python3", "python3.13", "python3.12", "python3.11", "python3.10"] {
        let ok = Command::new(p)
            .args(["-c", "import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)"])
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            return Some(p.to_string());
        }
    }
    None
}

#[test]
fn the_python_package_installs_and_its_tests_pass() {
    if std::env::var("C2F_SKIP_PYTHON").is_ok_and(|v| v == "1") {
        assert!(!required(), "C2F_SKIP_PYTHON=1 and C2F_REQUIRE_PYTHON=1 contradict: CI requires the Python tests");
        eprintln!("skipped: C2F_SKIP_PYTHON=1 (the Python package's tests did not run)");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let work = tempfile::tempdir().expect("a temp dir");
    let venv = work.path().join("venv");
    let Some(py) = python() else {
        let why = "no Python >= 3.10 found (set PYTHON=/path/to/python3)";
        assert!(!required(), "{why}; C2F_REQUIRE_PYTHON=1 asks for the Python tests");
        eprintln!("skipped: {why}; the Python package's tests did not run");
        return;
    };
    let made = Command::new(&py).args(["-m", "venv"]).arg(&venv).status().is_ok_and(|s| s.success());
    if !made {
        // Debian's python3 without python3-venv: virtualenv from PyPI does the same.
        eprintln!("`{py} -m venv` failed (no python3-venv?); using virtualenv from PyPI");
        let pip = |extra: &[&str]| {
            Command::new(&py)
                .args(["-m", "pip", "install", "--quiet", "--user", "virtualenv"])
                .args(extra)
                .status()
                .is_ok_and(|s| s.success())
        };
        // A Debian-managed Python refuses --user installs unless told (older pips lack the flag).
        assert!(pip(&[]) || pip(&["--break-system-packages"]), "installing virtualenv failed");
        run(Command::new(&py).args(["-m", "virtualenv", "--quiet"]).arg(&venv), "creating a virtual environment");
    }
    let py: PathBuf = venv.join("bin/python");
    // README's command, in the fresh environment. The extension builds in the workspace's target
    // dir (cargo has released its lock once the tests run), reusing the library built for them.
    run(
        Command::new(&py)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
            .arg(root.join("python"))
            .current_dir(root),
        "pip install ./python",
    );
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "pytest>=8",
                "h5py>=3",
                "mujoco==3.17.0",
            ])
            .current_dir(root),
        "installing the test tools (pytest, h5py, mujoco)",
    );
    run(
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "python/tests"])
            .env("C2F_TEST_CACHE", work.path().join("cache"))
            // The plain binary, for the test that renders a Python run's report with it.
            .env("C2F_BIN", env!("CARGO_BIN_EXE_c2f"))
            .env_remove("VIRTUAL_ENV")
            .current_dir(root),
        "the Python package's tests (python/tests)",
    );
}
