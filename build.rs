//! Build script: makes sure MuJoCo 3.17.0 is present (fetched from PyPI by
//! scripts/fetch_mujoco.py unless the user points MUJOCO_DYNAMIC_LINK_DIR at their own copy) and
//! bakes its directory into every binary's rpath, so nothing needs LD_LIBRARY_PATH.

use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=MUJOCO_WHEEL");
    println!("cargo::rerun-if-changed=scripts/fetch_mujoco.py");
    let lib_dir = match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(d) => PathBuf::from(d),
        Err(_) => {
            let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
            let dir =
                std::env::var("C2F_MUJOCO_DIR").map(PathBuf::from).unwrap_or_else(|_| root.join("third_party/mujoco"));
            let so = dir.join("lib/libmujoco.so.3.17.0");
            println!("cargo::rerun-if-changed={}", so.display());
            if !so.is_file() {
                let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
                let status =
                    Command::new(&py).arg(root.join("scripts/fetch_mujoco.py")).env("MUJOCO_LOCAL_DIR", &dir).status();
                match status {
                    Ok(s) if s.success() => {}
                    Ok(_) => panic!("fetching MuJoCo 3.17.0 failed (see the message above)"),
                    Err(e) => panic!(
                        "could not run `{py}` to fetch MuJoCo 3.17.0 from PyPI ({e}). How to fix: install \
                         Python 3 with pip, or set MUJOCO_DYNAMIC_LINK_DIR=/abs/path/to/mujoco/lib"
                    ),
                }
            }
            dir.join("lib")
        }
    };
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
}
