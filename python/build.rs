//! Build script of the extension: bakes MuJoCo's directory into its rpath, so `import c2f` needs no
//! LD_LIBRARY_PATH. The directory is the one the `c2f` crate's build script found or fetched (see
//! its build.rs), handed over as cargo's `links` metadata: one lookup for the binary and the
//! extension.

fn main() {
    println!("cargo::rerun-if-env-changed=DEP_C2F_MUJOCO_LIB_DIR");
    let dir = std::env::var("DEP_C2F_MUJOCO_LIB_DIR")
        .expect("the c2f crate's build script sets links metadata lib_dir (Cargo.toml: links = \"c2f-mujoco\")");
    println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
}
