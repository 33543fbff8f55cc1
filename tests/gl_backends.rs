//! The two offscreen backends draw the same pixels: every scene's wrist and third-person views
//! (`c2f render`) under `C2F_GL=egl` and `C2F_GL=osmesa` are byte-identical, so a cache unit
//! does not depend on the backend; with no EGL device the harness falls back to OSMesa and says
//! so once; a backend name it does not know is refused, naming both.
//!
//! One backend per process (MuJoCo binds its GL loader once), so each render is its own process.
//! Without libOSMesa on the machine the comparisons are skipped with a message, unless
//! `C2F_REQUIRE_OSMESA=1` (`.ci/run` sets it after installing Debian's libosmesa6).

use std::path::Path;
use std::process::{Command, Output};

fn c2f(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_c2f"));
    c.args(args).env_remove("C2F_GL").env_remove("MUJOCO_GL");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn osmesa_here() -> bool {
    let here = ["/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/lib/aarch64-linux-gnu"]
        .iter()
        .any(|d| Path::new(d).join("libOSMesa.so.8").exists() || Path::new(d).join("libOSMesa.so.6").exists());
    if !here {
        assert!(
            std::env::var_os("C2F_REQUIRE_OSMESA").is_none(),
            "C2F_REQUIRE_OSMESA is set but libOSMesa is not installed (apt-get install libosmesa6)"
        );
        eprintln!("skipped: libOSMesa is not installed here (apt-get install libosmesa6)");
    }
    here
}

fn render(scene: &str, dir: &Path, env: &[(&str, &str)]) -> (Vec<u8>, Vec<u8>, String) {
    let o = c2f(&["render", "--scene", scene, "--out", dir.to_str().unwrap()], env);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "render {scene} {env:?}: {err}");
    (std::fs::read(dir.join("wrist.png")).unwrap(), std::fs::read(dir.join("scene.png")).unwrap(), err)
}

#[test]
fn both_backends_draw_every_scene_byte_for_byte_alike() {
    if !osmesa_here() {
        return;
    }
    let list = c2f(&["list"], &[]);
    let scenes: Vec<String> = String::from_utf8_lossy(&list.stdout).lines().map(String::from).collect();
    assert!(scenes.len() >= 15, "{scenes:?}");
    let tmp = tempfile::tempdir().unwrap();
    for s in &scenes {
        let e = render(s, &tmp.path().join(format!("{s}-egl")), &[("C2F_GL", "egl")]);
        let o = render(s, &tmp.path().join(format!("{s}-osmesa")), &[("C2F_GL", "osmesa")]);
        assert!(e.0 == o.0, "{s}: the wrist views differ between EGL and OSMesa");
        assert!(e.1 == o.1, "{s}: the third-person views differ between EGL and OSMesa");
    }
    // MuJoCo's own variable picks the backend too.
    let m = render("knife", &tmp.path().join("knife-mujoco-gl"), &[("MUJOCO_GL", "osmesa")]);
    assert!(m.0 == render("knife", &tmp.path().join("knife-egl2"), &[]).0);
}

#[test]
fn without_an_egl_device_the_harness_falls_back_to_osmesa_and_says_so() {
    if !osmesa_here() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // glvnd finds no EGL vendor library: no device gives a context.
    let (w, _, err) =
        render("mug", &tmp.path().join("fallback"), &[("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent")]);
    assert_eq!(err.matches("rendering with OSMesa").count(), 1, "{err}");
    let (e, _, _) = render("mug", &tmp.path().join("egl"), &[("C2F_GL", "egl")]);
    assert!(w == e);
}

#[test]
fn an_unknown_backend_is_refused_naming_both() {
    let tmp = tempfile::tempdir().unwrap();
    for (var, v) in [("C2F_GL", "vulkan"), ("MUJOCO_GL", "glfw")] {
        let o = c2f(&["render", "--scene", "mug", "--out", tmp.path().to_str().unwrap()], &[(var, v)]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains(var) && e.contains("egl") && e.contains("osmesa") && e.contains("libosmesa6"), "{e}");
    }
}
