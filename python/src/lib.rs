//! `c2f._native`: the Rust side of the Python package. A thin layer over the `c2f` library: the
//! step-able environments ([`c2f::envs`]), the command line run in-process (so a bench sees the
//! estimators registered from Python), and Python estimators as registry methods. The GIL is
//! released during physics, rendering and whole bench runs; a Python estimator takes it back for
//! each call.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use c2f::envs::{Env as CoreEnv, EnvOptions, Observation, StepOutcome};
use c2f::estimate::registry::{Context, UserMethod};
use c2f::estimate::{EstimateError, Estimator, Method, Pose2, Prediction, Sigma3, Uncertainty, View};
use c2f::sim::motion::Twist;

fn err(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// A task or reaching object as a step-able environment (wrapped by `c2f.envs` as Gymnasium
/// environments). Its GL context belongs to the thread that made it, so the object stays on
/// that thread (`unsendable`: another thread gets an error); a vector env runs one per process.
#[pyclass(module = "c2f._native", name = "Env", unsendable)]
struct Env {
    inner: CoreEnv,
}

/// Lets a closure over thread-bound data (the world, the GL context) run with the GIL released:
/// `Python::detach` runs it on the calling thread, so nothing crosses threads.
struct SameThread<T>(T);
// SAFETY: only used for `Python::detach`, whose closure runs on the thread that made the value.
unsafe impl<T> Send for SameThread<T> {}

impl<T> SameThread<T> {
    fn run<R>(self, py: Python<'_>, f: impl FnOnce(T) -> R) -> R {
        let both = SameThread((self.0, f));
        // `into_inner` takes the wrapper whole, so the closure captures it and not its fields.
        let out = py.detach(move || {
            let (v, f) = both.into_inner();
            SameThread(f(v))
        });
        out.into_inner()
    }

    fn into_inner(self) -> T {
        self.0
    }
}

fn obs_dict<'py>(py: Python<'py>, o: Observation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let img = PyArray1::from_vec(py, o.image).reshape([o.size, o.size, o.channels])?;
    d.set_item("image", img)?;
    d.set_item("tcp_pose", PyArray1::from_vec(py, o.tcp.to_vec()))?;
    d.set_item("gripper", PyArray1::from_vec(py, vec![o.gripper]))?;
    Ok(d)
}

fn outcome_dict<'py>(py: Python<'py>, o: StepOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("success", o.success)?;
    d.set_item("terminated", o.terminated)?;
    d.set_item("reason", o.reason)?;
    let m = PyDict::new(py);
    for (k, v) in o.metrics {
        m.set_item(k, v)?;
    }
    d.set_item("metrics", m)?;
    Ok(d)
}

#[pymethods]
impl Env {
    /// Env(name, *, config=None, pose_range="inside", bottleneck_seed=0, demos=None,
    /// object_file=None, wrappers=None, scene_size=(320, 240), success_mm=10.0, success_deg=5.0)
    #[new]
    #[pyo3(signature = (name, *, config=None, pose_range="inside", bottleneck_seed=0, demos=None, object_file=None,
                        wrappers=None, scene_size=(320, 240), success_mm=10.0, success_deg=5.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        name: &str,
        config: Option<PathBuf>,
        pose_range: &str,
        bottleneck_seed: u64,
        demos: Option<PathBuf>,
        object_file: Option<PathBuf>,
        wrappers: Option<PathBuf>,
        scene_size: (usize, usize),
        success_mm: f64,
        success_deg: f64,
    ) -> PyResult<Env> {
        let mut opts = EnvOptions::default();
        if let Some(c) = config {
            opts.config = c2f::config::Config::from_yaml_file(&c).map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        opts.pose_range = pose_range.parse().map_err(PyValueError::new_err)?;
        opts.bottleneck_seed = bottleneck_seed;
        if let Some(d) = demos {
            opts.demos = d;
        }
        opts.object_file = object_file;
        if let Some(w) = wrappers {
            opts.wrappers = w;
        }
        if !(16..=4096).contains(&scene_size.0) || !(16..=4096).contains(&scene_size.1) {
            return Err(PyValueError::new_err(format!(
                "scene_size {scene_size:?}: each side must be 16 to 4096 pixels"
            )));
        }
        opts.scene_size = scene_size;
        if !(success_mm > 0.0 && success_mm.is_finite() && success_deg > 0.0 && success_deg.is_finite()) {
            return Err(PyValueError::new_err("success_mm and success_deg must be positive and finite"));
        }
        (opts.success_mm, opts.success_deg) = (success_mm, success_deg);
        let name = name.to_string();
        let inner = SameThread(())
            .run(py, move |_| CoreEnv::new(&name, opts))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Env { inner })
    }

    /// The task's or object's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// Whether it is one of the eight tasks (False: a reaching object).
    #[getter]
    fn is_task(&self) -> bool {
        self.inner.is_task()
    }

    /// The wrist image's side (pixels) and bytes per pixel.
    #[getter]
    fn image_shape(&self) -> (usize, usize, usize) {
        let cfg = &self.inner.options().config;
        (cfg.camera.wrist_size, cfg.camera.wrist_size, cfg.train.net.input.count())
    }

    /// Speed caps of the twist action: (linear m/s, angular rad/s).
    #[getter]
    fn speed_caps(&self) -> (f64, f64) {
        let m = &self.inner.options().config.motion;
        (m.linear_speed, m.angular_speed)
    }

    /// Control rate, Hz.
    #[getter]
    fn control_hz(&self) -> f64 {
        self.inner.options().config.sim.control_hz
    }

    /// The task space: (centre x, centre y, side, start height), m.
    #[getter]
    fn task_space(&self) -> (f64, f64, f64, f64) {
        let t = &self.inner.options().config.task_space;
        (t.center_x, t.center_y, t.size, t.start_height)
    }

    /// The demo's control steps (0 for a reaching object).
    #[getter]
    fn demo_steps(&self) -> usize {
        self.inner.demo_steps()
    }

    /// Resets to test pose `index` of `seed` (the pose `bench … --seed SEED` runs as pose
    /// `index`); returns the observation.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64, index: usize) -> PyResult<Bound<'py, PyDict>> {
        if index > 10_000 {
            return Err(PyValueError::new_err(format!(
                "pose index {index}: at most 10000 (the benches' --poses bound)"
            )));
        }
        let o = SameThread(&mut self.inner).run(py, |e| e.reset(seed, index).and_then(|_| e.observe())).map_err(err)?;
        obs_dict(py, o)
    }

    /// The current observation.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = SameThread(&mut self.inner).run(py, |e| e.observe()).map_err(err)?;
        obs_dict(py, o)
    }

    /// One control step of a tcp-frame twist: `action` = (vx, vy, vz m/s, wx, wy, wz rad/s,
    /// gripper opening m). Returns (observation, outcome).
    fn step_twist<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let a = action.as_slice()?;
        if a.len() != 7 {
            return Err(PyValueError::new_err(format!("a twist action has 7 values, got {}", a.len())));
        }
        let t = Twist { v: [a[0], a[1], a[2]], w: [a[3], a[4], a[5]], gripper: a[6] };
        let (o, out) = SameThread(&mut self.inner)
            .run(py, |e| -> c2f::Result<_> {
                let out = e.step_twist(&t)?;
                Ok((e.observe()?, out))
            })
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((obs_dict(py, o)?, outcome_dict(py, out)?))
    }

    /// One trial of the paper's protocol from a bottleneck estimate (x, y m, yaw rad): the
    /// straight-line approach to it, then the demo's replay. Returns (observation, outcome).
    fn attempt<'py>(
        &mut self,
        py: Python<'py>,
        x: f64,
        y: f64,
        yaw: f64,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let (o, out) = SameThread(&mut self.inner)
            .run(py, |e| -> c2f::Result<_> {
                let out = e.attempt(Pose2::new(x, y, yaw))?;
                Ok((e.observe()?, out))
            })
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((obs_dict(py, o)?, outcome_dict(py, out)?))
    }

    /// The third-person view (H × W × 3 uint8).
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (rgb, w, h) = SameThread(&mut self.inner).run(py, |e| e.render_scene()).map_err(err)?;
        Ok(PyArray1::from_vec(py, rgb).reshape([h, w, 3])?.into_any())
    }

    /// What the episode is: seed, pose index, object pose (x, y, yaw), the true bottleneck
    /// (x, y, z, yaw), the training bottleneck, control steps so far.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let (seed, index) = self.inner.episode();
        let o = self.inner.object_pose();
        d.set_item("seed", seed)?;
        d.set_item("pose_index", index)?;
        d.set_item("object_pose", PyArray1::from_vec(py, vec![o.x, o.y, o.yaw]))?;
        d.set_item("bottleneck", PyArray1::from_vec(py, self.inner.bottleneck().to_vec()))?;
        d.set_item("training_bottleneck", PyArray1::from_vec(py, self.inner.training_bottleneck().to_vec()))?;
        d.set_item("steps", self.inner.steps())?;
        Ok(d)
    }
}

/// Every environment name: the eight tasks, then the seven reaching objects.
#[pyfunction]
fn names() -> PyResult<Vec<String>> {
    c2f::envs::names().map_err(err)
}

/// Runs the `c2f` command line in this process (`args` without the program name) with the GIL
/// released, so that benches can call the Python estimators registered before; returns its exit
/// status. `command` names the run in the result files' headers.
///
/// The run goes on in a thread of its own while this thread watches for Ctrl-C (Python handles
/// signals only on its main thread, between bytecodes): an interrupt ends the process at once
/// with status 130, as the binary's would; what the run cached stays valid (every unit is written
/// atomically).
#[pyfunction]
#[pyo3(signature = (args, command=None))]
fn run_cli(py: Python<'_>, args: Vec<String>, command: Option<String>) -> PyResult<i32> {
    if let Some(c) = command {
        c2f::report::provenance::set_command(&c);
    }
    let run = std::thread::Builder::new()
        .name("c2f-run".into())
        .spawn(move || c2f::cli::run_args(Some(args)))
        .map_err(|e| err(format!("could not start the run's thread: {e}")))?;
    loop {
        if run.is_finished() {
            return run.join().map_err(|_| err("the run panicked (its message is above)"));
        }
        py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
        if let Err(e) = py.check_signals() {
            eprintln!("\ninterrupted ({}): stopping the run; what it cached is kept", e.value(py));
            // What the user's script printed before the run, then out at once, as the binary's
            // default SIGINT would (`std::process::exit` here corrupted the heap in 7 of 15
            // interrupts during D's collection: see `exit_now`).
            if let Ok(sys) = py.import("sys") {
                for stream in ["stdout", "stderr"] {
                    let _ = sys.getattr(stream).and_then(|s| s.call_method0("flush"));
                }
            }
            c2f::cli::exit_now(130)
        }
    }
}

/// A Python estimator inside the benches: one instance per episode (from its factory), fed the
/// wrist image, the tcp pose and, if it asks (`uses_f`), f's prediction.
struct PyEstimator {
    name: String,
    obj: Result<Py<PyAny>, String>,
    uses_f: bool,
    sigma: Option<Uncertainty>,
    last: Option<Pose2>,
    last_sigma: Option<Sigma3>,
}

fn user_error(method: &str, message: impl Into<String>) -> EstimateError {
    EstimateError::User { method: method.to_string(), message: message.into() }
}

/// A Python exception as one line with its type (and the last traceback line, where it is).
fn describe(py: Python<'_>, e: &PyErr) -> String {
    let t = e.get_type(py).name().map(|n| n.to_string()).unwrap_or_else(|_| "Exception".into());
    let mut s = format!("{t}: {}", e.value(py));
    if let Some(tb) = e.traceback(py) {
        if let Ok(f) = tb.format() {
            if let Some(l) = f.lines().rev().find(|l| l.trim_start().starts_with("File ")) {
                s.push_str(&format!(" (at {})", l.trim()));
            }
        }
    }
    s
}

fn three(v: &Bound<'_, PyAny>, what: &str) -> Result<[f64; 3], String> {
    let items: Vec<f64> = match v.extract::<Vec<f64>>() {
        Ok(x) => x,
        Err(_) => {
            // A numpy array (or anything with tolist()).
            match v.call_method0("tolist").and_then(|l| l.extract::<Vec<f64>>()) {
                Ok(x) => x,
                Err(_) => {
                    let r = v.repr().map(|r| r.to_string()).unwrap_or_default();
                    return Err(format!("{what} must be 3 numbers (x m, y m, yaw rad), got {r}"));
                }
            }
        }
    };
    if items.len() != 3 {
        return Err(format!("{what} must be 3 numbers (x m, y m, yaw rad), got {} values", items.len()));
    }
    if !items.iter().all(|x| x.is_finite()) {
        return Err(format!("{what} must be finite, got {items:?}"));
    }
    Ok([items[0], items[1], items[2]])
}

impl Estimator for PyEstimator {
    fn name(&self) -> &str {
        &self.name
    }
    fn reset(&mut self) {
        self.last = None;
        self.last_sigma = None;
        if let Ok(o) = &self.obj {
            let r = Python::attach(|py| o.bind(py).call_method0("reset").map(|_| ()).map_err(|e| describe(py, &e)));
            if let Err(e) = r {
                self.obj = Err(format!("reset() raised {e}"));
            }
        }
    }
    fn update(&mut self, p: &Prediction) -> Pose2 {
        // Only reached through paths that feed predictions without images; keeps the last
        // estimate (or the prediction).
        *self.last.get_or_insert(p.pose)
    }
    fn estimate(&self) -> Option<Pose2> {
        self.last
    }
    fn needs_sigma(&self) -> Option<Uncertainty> {
        self.sigma
    }
    fn needs_prediction(&self) -> bool {
        self.uses_f
    }
    fn sigma(&self) -> Option<Sigma3> {
        self.last_sigma
    }
    fn sees_images(&self) -> bool {
        true
    }
    fn update_view(&mut self, view: &View<'_>) -> Result<Pose2, EstimateError> {
        let obj = self.obj.as_ref().map_err(|e| user_error(&self.name, e.clone()))?;
        let name = self.name.clone();
        let (pose, sigma) = Python::attach(|py| -> Result<(Pose2, Option<Sigma3>), EstimateError> {
            let img = PyArray1::from_slice(py, view.image)
                .reshape([view.size, view.size, view.channels])
                .map_err(|e| user_error(&name, e.to_string()))?;
            let tcp = PyArray1::from_slice(py, &view.tcp);
            let pred: Option<Bound<'_, PyAny>> = view
                .prediction
                .as_ref()
                .map(|p| PyArray1::from_vec(py, vec![p.pose.x, p.pose.y, p.pose.yaw]).into_any());
            let out = obj
                .bind(py)
                .call_method1("update", (img, tcp, pred))
                .map_err(|e| user_error(&name, format!("update() raised {}", describe(py, &e))))?;
            // (x, y, yaw) or ((x, y, yaw), (σx, σy, σyaw)).
            let pair = out.cast::<PyTuple>().ok().filter(|t| t.len() == 2).map(|t| (t.get_item(0), t.get_item(1)));
            let pair = pair.and_then(|(a, b)| Some((a.ok()?, b.ok()?)));
            let nested = pair.as_ref().is_some_and(|(a, _)| a.len().is_ok_and(|n| n == 3));
            let (p, s) = if nested {
                let (a, b) = pair.expect("checked above");
                let p = three(&a, "update()'s estimate").map_err(|m| user_error(&name, m))?;
                let s = three(&b, "update()'s σ").map_err(|m| user_error(&name, m))?;
                if s.iter().any(|x| *x < 0.0) {
                    return Err(user_error(&name, format!("update()'s σ must be ≥ 0, got {s:?}")));
                }
                (p, Some(Sigma3::new(s[0], s[1], s[2])))
            } else {
                (three(&out, "update()'s estimate").map_err(|m| user_error(&name, m))?, None)
            };
            Ok((Pose2::new(p[0], p[1], p[2]), s))
        })?;
        self.last = Some(pose);
        self.last_sigma = sigma;
        Ok(pose)
    }
}

/// Registers a Python estimator as a bench method: `factory()` makes a fresh estimator (an
/// object with `reset()` and `update(image, tcp_pose, prediction)`), once per episode, from any
/// thread. `fingerprint` (its code and state) keys its cached episodes. Returns its slug.
#[pyfunction]
#[pyo3(signature = (slug, name, factory, fingerprint, uses_f=true, sigma=None))]
fn register_estimator(
    slug: String,
    name: String,
    factory: Py<PyAny>,
    fingerprint: String,
    uses_f: bool,
    sigma: Option<String>,
) -> PyResult<String> {
    let sigma = match sigma.as_deref() {
        None => None,
        Some("prior") => Some(Uncertainty::Prior),
        Some("dropout") => Some(Uncertainty::Dropout),
        Some("predicted") => Some(Uncertainty::Predicted),
        Some(o) => {
            return Err(PyValueError::new_err(format!("sigma {o:?}: use None, 'prior', 'dropout' or 'predicted'")))
        }
    };
    if sigma.is_some() && !uses_f {
        return Err(PyValueError::new_err("a σ of f's prediction needs uses_f=True"));
    }
    let label = name.clone();
    let build = move |_: &Context| -> Box<dyn Estimator + Send> {
        let obj = Python::attach(|py| {
            factory.bind(py).call0().map(|o| o.unbind()).map_err(|e| format!("its factory raised {}", describe(py, &e)))
        });
        Box::new(PyEstimator { name: label.clone(), obj, uses_f, sigma, last: None, last_sigma: None })
    };
    let m = Method::register(UserMethod { slug, name, sigma, fingerprint, build: Box::new(build) })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(m.slug())
}

/// The methods the benches know, as (slug, name, is_paper) in table order.
#[pyfunction]
fn methods() -> Vec<(String, String, bool)> {
    Method::all().into_iter().map(|m| (m.slug(), m.name().to_string(), m.spec().paper)).collect()
}

/// Dataset D or E of a task or reaching object, from the harness's cache (collected first when
/// missing, exactly as the benches collect it). Returns a dict: `images` (N × S × S × C uint8),
/// `labels` (N × 4: the bottleneck in the tcp frame x, y m, yaw rad, and the tcp's height above
/// it, m), `tcp` (N × 4: the tcp pose x, y, z m, yaw rad, robot frame), `trajectory` (N, int64),
/// and `meta` (the unit's key and inputs, as JSON text).
#[pyfunction]
#[pyo3(signature = (name, kind="d", seed=0, cache=None, config=None, trajectories=None))]
fn dataset<'py>(
    py: Python<'py>,
    name: &str,
    kind: &str,
    seed: u64,
    cache: Option<PathBuf>,
    config: Option<PathBuf>,
    trajectories: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use c2f::learn::dataset::Kind;
    let kind = match kind.to_ascii_lowercase().as_str() {
        "d" => Kind::D,
        "e" => Kind::E,
        o => return Err(PyValueError::new_err(format!("kind {o:?}: use 'd' (for f) or 'e' (for g)"))),
    };
    let mut cfg = match config {
        Some(c) => c2f::config::Config::from_yaml_file(&c).map_err(|e| PyValueError::new_err(e.to_string()))?,
        None => c2f::config::Config::default(),
    };
    if let Some(n) = trajectories {
        if !(1..=100_000).contains(&n) {
            return Err(PyValueError::new_err(format!("trajectories {n}: use 1 to 100000")));
        }
        cfg.collect.trajectories_d = n;
        cfg.collect.trajectories_e = n;
    }
    let name = name.to_string();
    let ds = SameThread(())
        .run(py, move |_| -> c2f::Result<_> {
            let setup = c2f::envs::setup(&name, &cfg, seed, &c2f::paths::data("assets/demos"))?;
            let cache = c2f::cache::Cache::new(cache.unwrap_or_else(c2f::cache::default_dir));
            c2f::bench::units::dataset(
                &cache,
                c2f::bench::units::Code::built(),
                setup.as_ref(),
                &cfg,
                kind,
                seed,
                &|_| {},
            )
        })
        .map_err(err)?;
    let (n, side, ch) = (ds.len(), ds.image_size(), ds.channels().count());
    let d = PyDict::new(py);
    d.set_item("images", PyArray1::from_vec(py, ds.images).reshape([n, side, side, ch])?)?;
    let labels: Vec<f64> = ds.samples.iter().flat_map(|s| [s.x, s.y, s.yaw, s.dz]).collect();
    d.set_item("labels", PyArray1::from_vec(py, labels).reshape([n, 4])?)?;
    let tcp: Vec<f64> = ds.samples.iter().flat_map(|s| s.tcp).collect();
    d.set_item("tcp", PyArray1::from_vec(py, tcp).reshape([n, 4])?)?;
    let traj: Vec<i64> = ds.samples.iter().map(|s| s.trajectory as i64).collect();
    d.set_item("trajectory", PyArray1::from_vec(py, traj))?;
    let meta = serde_json::json!({
        "kind": ds.meta.kind.name(),
        "key": ds.meta.key,
        "trajectories": ds.meta.trajectories,
        "inputs": ds.meta.inputs,
    });
    d.set_item("meta", meta.to_string())?;
    Ok(d)
}

/// A bottleneck prediction in the tcp frame (x, y m, yaw rad: a label of D, or a network's
/// output) as the robot-frame bottleneck (x, y, yaw), from the tcp pose (x, y, z m, yaw rad) the
/// image was taken at: T_RB = T_RE · T_EB, as the benches compute it.
#[pyfunction]
fn to_robot(tcp: [f64; 4], local: [f64; 3]) -> PyResult<(f64, f64, f64)> {
    if !tcp.iter().chain(&local).all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!("to_robot needs finite values, got tcp {tcp:?}, local {local:?}")));
    }
    let e = c2f::sim::pose::vertical(tcp[0], tcp[1], tcp[2], tcp[3]);
    let b = c2f::bench::approach::to_robot(&e, &local, 0.0);
    Ok((b.x, b.y, b.yaw))
}

/// The Python package's native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_function(wrap_pyfunction!(names, m)?)?;
    m.add_function(wrap_pyfunction!(run_cli, m)?)?;
    m.add_function(wrap_pyfunction!(register_estimator, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(dataset, m)?)?;
    m.add_function(wrap_pyfunction!(to_robot, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
