//! The binary runs from any directory and away from its checkout: `cargo install` then `c2f list`
//! from `/`; a copied binary finds its data next to itself (`../share/c2f`) before the build-time
//! checkout, and `$C2F_HOME` overrides both.

mod common;
use common::copy_dir;
use std::path::Path;
use std::process::Command;

/// A data root holding only the arm scene (and the shared parts).
fn arm_only(root: &Path) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"));
    copy_dir(&src.join("scenes/common"), &root.join("scenes/common"));
    std::fs::copy(src.join("scenes/arm.xml"), root.join("scenes/arm.xml")).unwrap();
}

fn list(bin: &Path, home: Option<&Path>) -> String {
    let mut c = Command::new(bin);
    c.arg("list").current_dir("/").env_remove("C2F_HOME").env_remove("C2F_SCENES");
    if let Some(h) = home {
        c.env("C2F_HOME", h);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn cargo_install_runs_from_the_root_directory() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(env!("CARGO"))
        .args(["install", "--path", ".", "--locked", "--offline", "--target-dir", "target", "--root"])
        .arg(dir.path())
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = list(&dir.path().join("bin/c2f"), None);
    assert!(names.lines().any(|l| l == "plug") && names.lines().any(|l| l == "mug"), "{names}");
}

#[test]
fn a_copied_binary_finds_its_data_next_to_itself_or_in_c2f_home() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin/c2f");
    std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_c2f"), &bin).unwrap();
    // With data in ../share/c2f (only the arm scene), that is what it lists, not the checkout's.
    arm_only(&dir.path().join("share/c2f"));
    assert_eq!(list(&bin, None), "arm\n");
    // $C2F_HOME wins; an empty one counts as unset.
    let home = dir.path().join("home");
    arm_only(&home);
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mug.xml"), home.join("scenes/mug.xml")).unwrap();
    assert_eq!(list(&bin, Some(&home)), "arm\nmug\n");
    assert_eq!(list(&bin, Some(Path::new(""))), "arm\n");
}
