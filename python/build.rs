//! Build script of the extension: bakes MuJoCo's directory into its rpath (the way the `c2f`
//! binary finds it, see the crate's own build.rs), so `import c2f` needs no LD_LIBRARY_PATH.

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=C2F_MUJOCO_DIR");
    let dir = match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(d) => std::path::PathBuf::from(d),
        Err(_) => {
            let root = std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it")).join("..");
            std::env::var("C2F_MUJOCO_DIR")
                .map(std::path::PathBuf::from)
                .unwrap_or_else(|_| root.join("third_party/mujoco"))
                .join("lib")
        }
    };
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
