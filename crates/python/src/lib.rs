//! Python bindings of slung's vectorized environment: the `slung` extension module.
//!
//! ```python
//! import numpy as np, slung
//! env = slung.VecEnv("hover1", num_envs=100, seed=0)
//! obs = env.observations()          # (N, obs_dim) float32, a view of the Rust buffer
//! env.step(np.zeros((env.num_envs, env.num_actions), np.float32))
//! # `obs` now holds the new observations: it was not re-fetched.
//! ```
//!
//! Buffers. `observations()`, `rewards()`, `terminated()`, `truncated()` and
//! `episode_lengths()` return read-only numpy arrays that are **views** of the Rust buffers
//! (no copy; the array's `base` is the `VecEnv` object, which therefore stays alive as long as
//! any view does). The Rust buffers never reallocate, so a view stays valid for the life of the
//! env, but its contents are **overwritten by the next `step()` / `reset()`**, like Isaac Gym's
//! buffers: copy what must outlive a step.
//!
//! Errors. Wrong actions raise `TypeError` (not a float32 numpy array) or `ValueError` (wrong
//! shape); environment errors raise `ValueError`; an unknown task file raises
//! `FileNotFoundError`. Rust panics never abort the interpreter: they are caught and raised as
//! `RuntimeError`, after which the env refuses further use (its state may be inconsistent).
//!
//! Threads. `reset()` and `step()` release the GIL while Rust works. A `VecEnv` object is used
//! by one Python thread at a time; a concurrent call raises `RuntimeError` ("already borrowed").

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIndexError, PyRuntimeError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use slung_tasks::{ResetMode, Task};
use slung_vecenv::{EnvSnapshot, VecEnv as RustVecEnv, VecEnvConfig};

/// Message of a caught panic payload.
fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_owned()
    }
}

/// Runs `f`, turning a panic into `Err(message)`.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| panic_message(p.as_ref()))
}

/// Loads a task: a builtin name (`hover1`, ...) or the path of a `.toml` task file.
fn load_task(spec: &str) -> PyResult<Task> {
    slung_tasks::resolve_task(spec, &[]).map_err(|e| match &e {
        slung_tasks::TaskError::Io { source, .. }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            PyFileNotFoundError::new_err(format!("task file `{spec}` not found"))
        }
        _ => PyValueError::new_err(e.to_string()),
    })
}

/// Python-facing name of a Python object's type.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_owned())
}

/// A shape as Python writes it: `(3,)`, `(2, 4)`.
fn shape_str(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The values of a 1-D integer array of length `len` as u32; `name` names it in errors
/// (`{name}[i]` for an out-of-range value).
fn u32_vector(name: &str, array: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<u32>> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a 1-D integer numpy.ndarray of length {len}, got {}",
            type_name(array)
        )));
    };
    let kind = untyped.dtype().kind();
    if kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{name} must have an integer dtype, got {}",
            untyped.dtype()
        )));
    }
    if untyped.shape() != [len] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({len},), got {}",
            shape_str(untyped.shape())
        )));
    }
    let as_i64 = array.call_method1("astype", ("int64",))?;
    let as_i64 = as_i64.cast::<PyArray1<i64>>()?.try_readonly()?;
    as_i64
        .as_array()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            u32::try_from(v)
                .map_err(|_| PyValueError::new_err(format!("{name}[{i}] is out of range: {v}")))
        })
        .collect()
}

/// Rows of a float array of shape (K, 3), as f64.
fn float_rows3(name: &str, array: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a float numpy.ndarray of shape (K, 3), got {}",
            type_name(array)
        )));
    };
    let kind = untyped.dtype().kind();
    if kind != b'f' && kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{name} must have a numeric dtype, got {}",
            untyped.dtype()
        )));
    }
    let shape = untyped.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (K, 3), got {}",
            shape_str(shape)
        )));
    }
    let as_f64 = array.call_method1("astype", ("float64",))?;
    let as_f64 = as_f64.cast::<PyArray2<f64>>()?.try_readonly()?;
    Ok(as_f64
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect())
}

/// Makes a freshly created view read-only (Python code must not write into Rust's buffers).
fn make_readonly(array: &Bound<'_, PyAny>) -> PyResult<()> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(())
}

/// A 1-D read-only numpy view of `data`, owned by `owner`.
///
/// # Safety
/// `data` must live inside `owner` and must not be reallocated while `owner` lives.
unsafe fn view1<'py, T: Element>(
    data: &[T],
    owner: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let view = ArrayView1::from(data);
    // SAFETY: forwarded to the caller.
    let array = unsafe { PyArray1::borrow_from_array(&view, owner.clone()) };
    make_readonly(array.as_any())?;
    Ok(array)
}

/// The Rust vectorized environment: `num_envs` copies of one task, stepped in parallel.
///
/// `VecEnv(task, num_envs=100, seed=0, threads=0, mode="train", auto_reset=True)`: `task` is
/// a builtin name (`"hover1"`, `"hover3"`) or the path of a task `.toml` file; `threads=0`
/// uses all cores (results do not depend on it); `mode` is `"train"` or `"eval"` (the task's
/// two start distributions); with `auto_reset=False` finished envs freeze until `reset()`.
///
/// The arrays returned by `observations()`, `rewards()`, `terminated()`, `truncated()` and
/// `episode_lengths()` are read-only views of the Rust buffers: no copy is made, and their
/// contents are overwritten by the next `step()` or `reset()`.
#[pyclass(name = "VecEnv", module = "slung")]
pub struct PyVecEnv {
    env: RustVecEnv,
    /// Staging copy of the last actions (the GIL is released while Rust reads them).
    actions: Vec<f32>,
    num_envs: usize,
    num_obs: usize,
    num_actions: usize,
    max_episode_length: usize,
    control_dt: f64,
    total_mass: f64,
    max_quad_thrust: f64,
    gravity: f64,
    task_name: String,
    task_spec: String,
    track: Option<TrackInfo>,
    mode: &'static str,
    auto_reset: bool,
    /// Set when a Rust panic was caught: the env refuses further use.
    poisoned: Option<String>,
}

/// A race task's resolved track, kept for the `track` getter.
struct TrackInfo {
    name: String,
    start: [f64; 3],
    arena_min: [f64; 3],
    arena_max: [f64; 3],
    gates: Vec<GateInfo>,
}

/// One gate of [`TrackInfo`].
struct GateInfo {
    /// Centre of the opening [m, world].
    centre: [f64; 3],
    /// Gate axes as world unit vectors: x (passing direction), y, z.
    axes: [[f64; 3]; 3],
    /// Opening half size along the gate's y and z [m].
    half: [f64; 2],
    /// Frame border width [m].
    frame: f64,
}

impl TrackInfo {
    fn new(track: &slung_tasks::race::Track) -> Self {
        let spec = &track.spec;
        let gates = track
            .gates
            .iter()
            .map(|g| GateInfo {
                centre: g.centre.to_array(),
                axes: [0, 1, 2].map(|k| g.rotation.col(k).to_array()),
                half: g.half,
                frame: g.frame,
            })
            .collect();
        Self {
            name: spec.name.clone(),
            start: spec.start.position,
            arena_min: spec.arena.min,
            arena_max: spec.arena.max,
            gates,
        }
    }
}

impl PyVecEnv {
    fn check_usable(&self) -> PyResult<()> {
        match &self.poisoned {
            Some(msg) => Err(PyRuntimeError::new_err(format!(
                "this VecEnv is unusable after an internal error: {msg}"
            ))),
            None => Ok(()),
        }
    }

    /// Records a caught panic and returns the Python error to raise.
    fn poison(&mut self, what: &str, msg: String) -> PyErr {
        let full = format!("internal error (Rust panic) in {what}: {msg}");
        self.poisoned = Some(full.clone());
        PyRuntimeError::new_err(full)
    }

    /// Copies `actions` (a float32 ndarray of shape (N, A)) into the staging buffer.
    fn stage_actions(&mut self, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let (n, a) = (self.num_envs, self.num_actions);
        let Ok(untyped) = actions.cast::<PyUntypedArray>() else {
            return Err(PyTypeError::new_err(format!(
                "actions must be a numpy.ndarray of dtype float32 and shape ({n}, {a}), got {}",
                type_name(actions)
            )));
        };
        let dtype = untyped.dtype();
        if !dtype.is_equiv_to(&numpy::dtype::<f32>(actions.py())) {
            return Err(PyTypeError::new_err(format!(
                "actions must have dtype float32, got {dtype} (use actions.astype(np.float32))"
            )));
        }
        if untyped.shape() != [n, a] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {a}) = (num_envs, num_actions), got {}",
                shape_str(untyped.shape())
            )));
        }
        let typed = actions.cast::<PyArray2<f32>>()?;
        let readonly = typed
            .try_readonly()
            .map_err(|e| PyValueError::new_err(format!("actions cannot be read: {e}")))?;
        self.actions.clear();
        // `as_slice` also accepts Fortran order (column-major memory): only take the fast path
        // for C order, and copy anything else element by element in row-major order.
        match readonly.as_slice() {
            Ok(slice) if untyped.is_c_contiguous() => self.actions.extend_from_slice(slice),
            _ => self.actions.extend(readonly.as_array().iter().copied()),
        }
        Ok(())
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (task, num_envs = 100, seed = 0, threads = 0, mode = "train", auto_reset = true))]
    fn new(
        py: Python<'_>,
        task: &str,
        num_envs: usize,
        seed: u64,
        threads: usize,
        mode: &str,
        auto_reset: bool,
    ) -> PyResult<Self> {
        let (reset_mode, mode) = match mode {
            "train" => (ResetMode::Train, "train"),
            "eval" => (ResetMode::Eval, "eval"),
            other => {
                return Err(PyValueError::new_err(format!(
                    "mode must be \"train\" or \"eval\", got {other:?}"
                )))
            }
        };
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let task = load_task(task)?;
        let num_obs = task.obs_dim();
        let num_actions = task.act_dim();
        let max_episode_length = task.max_episode_steps() as usize;
        let control_dt = task.control_dt();
        let (total_mass, max_quad_thrust, gravity) = {
            let m = task.model();
            (m.total_mass(), m.max_collective_thrust(), m.gravity)
        };
        let task_name = task.name().to_owned();
        let task_spec = task.to_toml().to_owned();
        let track = task.track().map(TrackInfo::new);
        let cfg = VecEnvConfig {
            num_envs,
            seed,
            threads,
            mode: reset_mode,
            auto_reset,
        };
        let built = py
            .detach(|| guarded(|| RustVecEnv::new(task, cfg)))
            .map_err(|msg| {
                PyRuntimeError::new_err(format!(
                    "internal error (Rust panic) creating the env: {msg}"
                ))
            })?;
        let env = built.map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            env,
            actions: Vec::with_capacity(num_envs * num_actions),
            num_envs,
            num_obs,
            num_actions,
            max_episode_length,
            control_dt,
            total_mass,
            max_quad_thrust,
            gravity,
            task_name,
            task_spec,
            track,
            mode,
            auto_reset,
            poisoned: None,
        })
    }

    /// Number of parallel environments N.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Observation size per env.
    #[getter]
    fn num_obs(&self) -> usize {
        self.num_obs
    }

    /// Action size per env (4 per quadrotor).
    #[getter]
    fn num_actions(&self) -> usize {
        self.num_actions
    }

    /// Episode length limit in control steps (truncation).
    #[getter]
    fn max_episode_length(&self) -> usize {
        self.max_episode_length
    }

    /// Control period [s] (one `step()`).
    #[getter]
    fn control_dt(&self) -> f64 {
        self.control_dt
    }

    /// Total mass of the system, payload and quads [kg].
    #[getter]
    fn total_mass_kg(&self) -> f64 {
        self.total_mass
    }

    /// Largest collective thrust of one quad [N] (four motors at their limit).
    #[getter]
    fn max_quad_thrust_n(&self) -> f64 {
        self.max_quad_thrust
    }

    /// Gravitational acceleration [m/s²].
    #[getter]
    fn gravity_mps2(&self) -> f64 {
        self.gravity
    }

    /// The race task's track as resolved and validated by Rust, or `None` for a hover task: a
    /// dict with `name`, `start` (start position [m, world]), `arena_min` / `arena_max` [m],
    /// and `gates`, in passing order, each a dict with `centre` [m, world], `axes` (the gate's
    /// x = passing direction, y and z axes as world unit vectors; the opening spans y and z),
    /// `half_size` (opening half width along y and half height along z [m]) and `frame`
    /// (border width [m]).
    #[getter]
    fn track<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(t) = &self.track else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("name", &t.name)?;
        d.set_item("start", t.start.to_vec())?;
        d.set_item("arena_min", t.arena_min.to_vec())?;
        d.set_item("arena_max", t.arena_max.to_vec())?;
        let mut gates = Vec::with_capacity(t.gates.len());
        for gate in &t.gates {
            let g = PyDict::new(py);
            g.set_item("centre", gate.centre.to_vec())?;
            g.set_item(
                "axes",
                gate.axes.iter().map(|a| a.to_vec()).collect::<Vec<_>>(),
            )?;
            g.set_item("half_size", gate.half.to_vec())?;
            g.set_item("frame", gate.frame)?;
            gates.push(g);
        }
        d.set_item("gates", gates)?;
        Ok(Some(d))
    }

    /// The task's name.
    #[getter]
    fn task_name(&self) -> &str {
        &self.task_name
    }

    /// The full task as TOML text (what `VecEnv(path_to_that_text)` would rebuild).
    #[getter]
    fn task_spec(&self) -> &str {
        &self.task_spec
    }

    /// `"train"` or `"eval"`.
    #[getter]
    fn mode(&self) -> &str {
        self.mode
    }

    /// Whether finished envs are reset inside `step()` (default). Without auto-reset a
    /// finished env is frozen (reward 0, flags kept) until `reset()`.
    #[getter]
    fn auto_reset(&self) -> bool {
        self.auto_reset
    }

    /// Resets all envs (fresh random draws) and returns the observation view.
    fn reset<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        {
            let mut this = slf.borrow_mut();
            this.check_usable()?;
            let env = &mut this.env;
            if let Err(msg) = slf.py().detach(|| guarded(|| env.reset())) {
                return Err(this.poison("reset()", msg));
            }
        }
        Self::observations(slf)
    }

    /// Steps all envs with `actions`, a float32 array of shape (num_envs, num_actions).
    ///
    /// Values are clipped to [-1, 1]; a row holding NaN or inf terminates only that env.
    /// Finished envs (terminated or truncated) are reset inside: the observations of those
    /// rows are already the first of the next episode.
    fn step(slf: Bound<'_, Self>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut this = slf.borrow_mut();
        this.check_usable()?;
        this.stage_actions(actions)?;
        let this_ref = &mut *this;
        let (env, staged) = (&mut this_ref.env, &this_ref.actions);
        match slf.py().detach(|| guarded(|| env.step(staged))) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(PyValueError::new_err(e.to_string())),
            Err(msg) => Err(this.poison("step()", msg)),
        }
    }

    /// Observations, shape (num_envs, num_obs), float32: a read-only view of the Rust buffer.
    fn observations<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let this = slf.borrow();
        this.check_usable()?;
        let data = this.env.observations();
        let view = ArrayView2::from_shape((this.num_envs, this.num_obs), data).map_err(|e| {
            PyRuntimeError::new_err(format!("observation buffer has an unexpected size: {e}"))
        })?;
        // SAFETY: the buffer lives inside the VecEnv (the view's base object) and never
        // reallocates.
        let array = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        make_readonly(array.as_any())?;
        Ok(array)
    }

    /// Rewards of the last step, shape (num_envs,), float32: a read-only view.
    fn rewards<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let this = slf.borrow();
        this.check_usable()?;
        // SAFETY: as in `observations`.
        unsafe { view1(this.env.rewards(), slf.as_any()) }
    }

    /// 1 where the last step ended the episode by a terminal state (crash, invalid action),
    /// shape (num_envs,), uint8: a read-only view.
    fn terminated<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let this = slf.borrow();
        this.check_usable()?;
        // SAFETY: as in `observations`.
        unsafe { view1(this.env.terminated(), slf.as_any()) }
    }

    /// 1 where the last step ended the episode by the time limit, shape (num_envs,), uint8:
    /// a read-only view.
    fn truncated<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let this = slf.borrow();
        this.check_usable()?;
        // SAFETY: as in `observations`.
        unsafe { view1(this.env.truncated(), slf.as_any()) }
    }

    /// Steps taken in the current episode of each env, shape (num_envs,), uint32: a read-only
    /// view.
    fn episode_lengths<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let this = slf.borrow();
        this.check_usable()?;
        // SAFETY: as in `observations`.
        unsafe { view1(this.env.episode_lengths(), slf.as_any()) }
    }

    /// Sets the step counters of the current episodes (e.g. randomized starts so that
    /// truncations spread out): a 1-D integer array of length num_envs of values ≥ 0; values
    /// beyond `max_episode_length - 1` are clamped to it.
    fn set_episode_lengths(&mut self, lengths: &Bound<'_, PyAny>) -> PyResult<()> {
        self.check_usable()?;
        let n = self.num_envs;
        let values = u32_vector("episode lengths", lengths, n)?;
        match guarded(|| self.env.set_episode_lengths(&values)) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(PyValueError::new_err(e.to_string())),
            Err(msg) => Err(self.poison("set_episode_lengths()", msg)),
        }
    }

    /// Control steps each env has taken since construction (or since last set). It drives the
    /// race randomization curriculum: level `initial + (1 − initial) · steps_taken / ramp_steps`.
    /// Training saves it in checkpoints and sets it again on resume, so that the curriculum
    /// continues where it was. Setting it takes an integer ≥ 0.
    #[getter]
    fn steps_taken(&self) -> PyResult<u64> {
        self.check_usable()?;
        Ok(self.env.steps_taken())
    }

    #[setter]
    fn set_steps_taken(&mut self, steps: &Bound<'_, PyAny>) -> PyResult<()> {
        self.check_usable()?;
        let Ok(n) = steps.extract::<i64>() else {
            return Err(PyValueError::new_err(format!(
                "steps_taken must be an integer >= 0, got {}",
                steps
                    .repr()
                    .map_or_else(|_| "?".to_string(), |r| r.to_string())
            )));
        };
        let n = u64::try_from(n)
            .map_err(|_| PyValueError::new_err(format!("steps_taken must be >= 0, got {n}")))?;
        self.env.set_steps_taken(n);
        Ok(())
    }

    /// Sets the demonstration starts of training resets (race tasks; a reverse curriculum from
    /// a reference line): from the next step on, an auto-reset starts on a uniformly drawn
    /// demo with probability `fraction`. `positions` [m, world], `velocities` [m/s, world] and
    /// `thrust_dirs` [world, any non-zero length] are float arrays of shape (K, 3);
    /// `next_gates` an integer array of shape (K,) of 0-based gate indices. K = 0 with
    /// fraction 0 clears them. Each start's configuration: `slung_tasks::race::demo_start`.
    #[pyo3(signature = (positions, velocities, thrust_dirs, next_gates, fraction))]
    fn set_demo_starts(
        &mut self,
        positions: &Bound<'_, PyAny>,
        velocities: &Bound<'_, PyAny>,
        thrust_dirs: &Bound<'_, PyAny>,
        next_gates: &Bound<'_, PyAny>,
        fraction: f64,
    ) -> PyResult<()> {
        self.check_usable()?;
        let p = float_rows3("positions", positions)?;
        let k = p.len();
        let v = float_rows3("velocities", velocities)?;
        let d = float_rows3("thrust_dirs", thrust_dirs)?;
        for (name, len) in [("velocities", v.len()), ("thrust_dirs", d.len())] {
            if len != k {
                return Err(PyValueError::new_err(format!(
                    "{name} has {len} rows, positions has {k}"
                )));
            }
        }
        let gates = u32_vector("next_gates", next_gates, k)?;
        let Some(n_gates) = self.env.task().track().map(|t| t.len()) else {
            return Err(PyValueError::new_err(format!(
                "demo starts: task `{}` is not a race task",
                self.env.task().name()
            )));
        };
        let mut starts = Vec::with_capacity(k);
        for (i, &g) in gates.iter().enumerate() {
            let start = slung_tasks::race::DemoStart::new(
                p[i],
                v[i],
                d[i],
                g,
                n_gates,
                &format!("demo start {i}"),
            )
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
            starts.push(start);
        }
        match guarded(|| self.env.set_demo_starts(starts, fraction)) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(PyValueError::new_err(e.to_string())),
            Err(msg) => Err(self.poison("set_demo_starts()", msg)),
        }
    }

    /// A copy of env `i`'s whole simulation (dynamics state and episode bookkeeping) as a
    /// `slung.Snapshot`, for `restore`. Raises `IndexError` for an index out of range.
    fn snapshot(&self, i: usize) -> PyResult<PySnapshot> {
        self.check_usable()?;
        self.env
            .snapshot(i)
            .map(PySnapshot)
            .map_err(|e| PyIndexError::new_err(e.to_string()))
    }

    /// Puts `snapshot` (from `snapshot()` of this or another env of the same task) into each
    /// env of `envs` (an int or a sequence of ints): dynamics state, episode bookkeeping, the
    /// observation computed afresh, the env active again and its step flags cleared. Stepping
    /// a restored env goes on exactly as the original would. The random stream (resets only)
    /// stays the env's own. Checks every index and the snapshot before changing anything:
    /// `IndexError` for an index out of range, `ValueError` for a snapshot that does not fit
    /// (state length, a non-finite value, a next gate not on the track).
    fn restore(&mut self, envs: &Bound<'_, PyAny>, snapshot: &PySnapshot) -> PyResult<()> {
        self.check_usable()?;
        let list: Vec<usize> = if let Ok(i) = envs.extract::<usize>() {
            vec![i]
        } else if let Ok(v) = envs.extract::<Vec<usize>>() {
            v
        } else {
            return Err(PyTypeError::new_err(format!(
                "envs must be an int >= 0 or a sequence of them, got {}",
                type_name(envs)
            )));
        };
        if let Some(&bad) = list.iter().find(|&&i| i >= self.num_envs) {
            return Err(PyIndexError::new_err(format!(
                "env index {bad} out of range (num_envs = {})",
                self.num_envs
            )));
        }
        for i in list {
            match guarded(|| self.env.restore(i, &snapshot.0)) {
                Ok(Ok(())) => {}
                Ok(Err(e)) => return Err(PyValueError::new_err(e.to_string())),
                Err(msg) => return Err(self.poison("restore()", msg)),
            }
        }
        Ok(())
    }

    /// Episode statistics gathered since the last call (e.g. `episode/return`,
    /// `episode/crashes`, `env/invalid_actions`), as a dict of floats; then clears them.
    fn take_log<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.check_usable()?;
        let log = match guarded(|| self.env.take_log()) {
            Ok(log) => log,
            Err(msg) => return Err(self.poison("take_log()", msg)),
        };
        let dict = PyDict::new(py);
        for (key, value) in log {
            dict.set_item(PyString::new(py, &key), value)?;
        }
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "slung.VecEnv(task={:?}, num_envs={}, num_obs={}, num_actions={}, mode={:?})",
            self.task_name, self.num_envs, self.num_obs, self.num_actions, self.mode
        )
    }
}

/// One env's simulation at a control step, from `VecEnv.snapshot(i)`: the flat dynamics state
/// and the episode bookkeeping. Immutable; read its fields, or give it to `VecEnv.restore`.
#[pyclass(name = "Snapshot", module = "slung", frozen)]
pub struct PySnapshot(EnvSnapshot);

#[pymethods]
impl PySnapshot {
    /// Name of the task it was taken from.
    #[getter]
    fn task(&self) -> &str {
        &self.0.task
    }
    /// Flat dynamics state (float64 copy; SI units, world frame, layout of
    /// `slung_dynamics::StateLayout`: payload position, velocity, attitude quaternion and body
    /// rates; per link its unit direction and angular velocity; per quad its attitude
    /// quaternion and body rates; 13 + 13 n values).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.state)
    }
    /// Control steps taken in the episode.
    #[getter]
    fn steps(&self) -> u32 {
        self.0.episode.steps
    }
    /// Simulated time since the episode start [s].
    #[getter]
    fn time(&self) -> f64 {
        self.0.episode.time
    }
    /// Race: 0-based index of the next gate to pass.
    #[getter]
    fn next_gate(&self) -> u32 {
        self.0.episode.race.next_gate
    }
    /// Race: gates passed in the episode.
    #[getter]
    fn gates_passed(&self) -> u32 {
        self.0.episode.race.gates_passed
    }
    /// Race: laps completed.
    #[getter]
    fn laps(&self) -> u32 {
        self.0.episode.race.laps
    }
    /// Race: time at which the first lap from the start pose was completed [s]; NaN before.
    #[getter]
    fn first_lap_time(&self) -> f64 {
        self.0.episode.race.first_lap_time
    }
    /// Sum of rewards in the episode so far.
    #[getter]
    fn episode_return(&self) -> f64 {
        self.0.episode.ret
    }
    /// True when the episode counts as a training episode: the task's training-only settings
    /// (`train_gate_margin_m`: crashes on, and progress to, the shrunk openings) apply to it.
    #[getter]
    fn training(&self) -> bool {
        self.0.episode.training
    }
    /// The action of the latest control step as the env applied it (float32, clipped to
    /// [-1, 1], `num_actions` values; zeros at the episode's start). Observed when the task has
    /// `[observation] previous_action = true`.
    #[getter]
    fn previous_action<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let n = (self.0.state.len() - 13) / 13;
        PyArray1::from_slice(
            py,
            &self.0.episode.previous_action[..(4 * n).min(slung_tasks::PREVIOUS_ACTION_MAX)],
        )
    }
    /// A copy with `training` set as given, e.g. to plan an eval episode's continuation
    /// against the shrunk openings of a task with a training gate margin.
    fn with_training(&self, training: bool) -> PySnapshot {
        let mut s = self.0.clone();
        s.episode.training = training;
        PySnapshot(s)
    }

    fn __repr__(&self) -> String {
        format!(
            "slung.Snapshot(task={:?}, steps={}, time={:.3}, next_gate={}, laps={})",
            self.0.task,
            self.0.episode.steps,
            self.0.episode.time,
            self.0.episode.race.next_gate,
            self.0.episode.race.laps
        )
    }
}

/// slung: n quadrotors carrying a payload on rigid links, as a vectorized RL environment.
#[pymodule]
fn slung(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyVecEnv>()?;
    m.add_class::<PySnapshot>()?;
    Ok(())
}
