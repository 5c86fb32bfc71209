//! `slung.VecEnv`: the Rust [`slung_vecenv::VecEnv`] behind a Python class, its buffers
//! handed out as read-only zero-copy numpy views, every call into Rust panic-guarded.

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use slung_tasks::race::DemoState;
use slung_tasks::ResetMode;
use slung_vecenv::{VecEnv as RustVecEnv, VecEnvConfig};

use crate::convert::{
    f32_actions_into, float_rows, float_rows3, type_name, u32_vector, view1, view2,
};
use crate::guard::{guarded, Poison};
use crate::snapshot::PySnapshot;
use crate::task::load_task;
use crate::track::TrackInfo;

/// The Rust vectorized environment: `num_envs` copies of one task, stepped in parallel.
///
/// `VecEnv(task, num_envs=100, seed=0, threads=0, mode="train", auto_reset=True, overrides=())`:
/// `task` is a built-in task name (those of `slung_tasks::BUILTIN_NAMES`; an unknown name's
/// error lists them) or the path of a task `.toml` file (which may `extends` another);
/// `overrides` are `"key.path=value"` strings applied to it in order, as `slung eval --set`
/// does (e.g. `"sim.substeps=8"`); `threads=0` uses all cores (results do not depend
/// on it); `mode` is `"train"` or `"eval"` (the task's two start distributions); with
/// `auto_reset=False` finished envs freeze until `reset()`.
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
    poisoned: Poison,
}

impl PyVecEnv {
    fn check_usable(&self) -> PyResult<()> {
        self.poisoned.check()
    }

    /// Records a caught panic and returns the Python error to raise.
    fn poison(&mut self, what: &str, msg: String) -> PyErr {
        self.poisoned.set(what, msg)
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (task, num_envs = 100, seed = 0, threads = 0, mode = "train", auto_reset = true, overrides = Vec::new()))]
    fn new(
        py: Python<'_>,
        task: &str,
        num_envs: usize,
        seed: u64,
        threads: usize,
        mode: &str,
        auto_reset: bool,
        overrides: Vec<String>,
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
        let task = load_task(task, &overrides)?;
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
            poisoned: Poison::default(),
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
        self.track.as_ref().map(|t| t.to_dict(py)).transpose()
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
        let (n, a) = (this.num_envs, this.num_actions);
        f32_actions_into(actions, n, a, &mut this.actions)?;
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
        let shape = (this.num_envs, this.num_obs);
        // SAFETY: the buffer lives inside the VecEnv (the view's base object) and never
        // reallocates.
        unsafe { view2("observation", this.env.observations(), shape, slf.as_any()) }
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

    /// Sets whole-state demonstration starts of training resets (race tasks), replacing any
    /// set before: from the next step on, an auto-reset starts on a uniformly drawn one with
    /// probability `fraction`, the state copied and then disturbed as every start is.
    /// `states` is a float array of shape (K, state_dim) in the model's flat layout (e.g. the
    /// nodes of a `slung plan` full-model lap, `slung.Dynamics.flat_state`), `next_gates` an
    /// integer array of shape (K,) of 0-based gate indices. K = 0 with fraction 0 clears them.
    /// `ValueError` names a state of the wrong length, not finite or off its manifolds.
    #[pyo3(signature = (states, next_gates, fraction))]
    fn set_demo_states(
        &mut self,
        states: &Bound<'_, PyAny>,
        next_gates: &Bound<'_, PyAny>,
        fraction: f64,
    ) -> PyResult<()> {
        self.check_usable()?;
        let rows = float_rows("states", states, self.env.task().state_dim())?;
        let gates = u32_vector("next_gates", next_gates, rows.len())?;
        let demos = rows
            .into_iter()
            .zip(gates)
            .map(|(state, next_gate)| DemoState { state, next_gate })
            .collect();
        match guarded(|| self.env.set_demo_states(demos, fraction)) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(PyValueError::new_err(e.to_string())),
            Err(msg) => Err(self.poison("set_demo_states()", msg)),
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
    /// `episode/crash_ground`, `env/invalid_actions`), as a dict of floats; then clears them.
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
