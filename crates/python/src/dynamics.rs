//! `slung.Dynamics`: the Rust model of `slung_dynamics` for one system, evaluated point-wise
//! from Python (derivative, link tensions, mixer), for planners and for tests that compare
//! other implementations of the equations with it.
//!
//! Every array argument is checked (float64-convertible, 1-D, its length, finite values) and a
//! bad one raises `ValueError` naming it; Rust panics are caught and raised as `RuntimeError`
//! (the object holds no mutable state, so it stays usable).

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use slung_dynamics::glam::{DMat3, DVec3};
use slung_dynamics::{
    derivative, link_tensions, presets, Input, InputMode, Model, Scratch, StateLayout, SystemSpec,
};
use slung_tasks::Task;

use crate::convert::type_name;
use crate::guard::guarded;
use crate::task::load_task;
use crate::track::TrackInfo;

/// One system's equations of motion (n quadrotors, n rigid links, one rigid payload), with the
/// task it came from when built from one.
///
/// `Dynamics(task, overrides=(), attachments=None)` takes the system of a task (a built-in
/// name or a task `.toml` path, resolved as `VecEnv` resolves it); `Dynamics.from_system(text,
/// attachments=None)` a preset name (`hover1`, `hover3`, `race1`, `race3`) or the TOML text of
/// a system spec (`[payload]`, `[[quads]]`, `[actuator]`, as in a task's inline `[system]`).
/// `attachments`, n points rho_i [m, payload frame], replaces the spec's attachment points.
#[pyclass(name = "Dynamics", module = "slung", frozen)]
pub struct PyDynamics {
    spec: SystemSpec,
    model: Model,
    task_name: Option<String>,
    track: Option<TrackInfo>,
    /// The race task's nominal first-lap start (flat state), when built from a race task.
    start: Option<Vec<f64>>,
}

/// `ValueError` with `msg`.
fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// The values of `obj` as a 1-D float64 array of length `len`; `name` names it in errors:
/// `TypeError` when numpy cannot read it as float64, `ValueError` for another shape or a
/// value that is not finite.
fn f64_vector(name: &str, obj: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
        PyTypeError::new_err(format!(
            "{name} must be a float64 array of shape ({len},), got {} ({e})",
            type_name(obj)
        ))
    })?;
    let arr = arr.cast::<PyArrayDyn<f64>>()?;
    if arr.shape() != [len] {
        return Err(value_error(format!(
            "{name} must have shape ({len},), got {:?}",
            arr.shape()
        )));
    }
    let values: Vec<f64> = arr.try_readonly()?.as_array().iter().copied().collect();
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!(
            "{name}[{k}] must be finite, got {}",
            values[k]
        )));
    }
    Ok(values)
}

/// The input mode named `mode` (`"wrench"` or `"rates"`).
fn input_mode(mode: &str) -> PyResult<InputMode> {
    match mode {
        "wrench" => Ok(InputMode::Wrench),
        "rates" => Ok(InputMode::Rates),
        other => Err(value_error(format!(
            "mode must be \"wrench\" or \"rates\", got {other:?}"
        ))),
    }
}

/// Replaces the attachment points of `spec` with `attachments`, n rows of 3 [m, payload].
fn set_attachments(spec: &mut SystemSpec, attachments: &Bound<'_, PyAny>) -> PyResult<()> {
    let n = spec.quads.len();
    let np = attachments.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (attachments, "float64"))
        .map_err(|e| PyTypeError::new_err(format!("attachments must be float64 (n, 3): {e}")))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape != [n, 3] {
        return Err(value_error(format!(
            "attachments must have shape ({n}, 3) (one point per quad), got {shape:?}"
        )));
    }
    let flat = f64_vector("attachments", &arr.call_method0("ravel")?, 3 * n)?;
    for (q, p) in spec.quads.iter_mut().zip(flat.chunks_exact(3)) {
        q.attachment = [p[0], p[1], p[2]];
    }
    Ok(())
}

/// A 3×3 matrix as rows (lists of floats).
fn rows(m: &DMat3) -> Vec<Vec<f64>> {
    (0..3).map(|r| m.row(r).to_array().to_vec()).collect()
}

impl PyDynamics {
    /// Validates `spec` into a model (`ValueError` naming a bad field).
    fn build(
        mut spec: SystemSpec,
        attachments: Option<&Bound<'_, PyAny>>,
        task: Option<&Task>,
    ) -> PyResult<Self> {
        if let Some(a) = attachments {
            set_attachments(&mut spec, a)?;
        }
        let model = Model::new(&spec).map_err(|e| value_error(e.to_string()))?;
        let start = match task.and_then(|t| t.race_config().zip(t.track())) {
            Some((cfg, track)) => {
                let mut s = vec![0.0; model.layout().len()];
                guarded(|| slung_tasks::race::nominal_start(&cfg.start, track, &model, &mut s))
                    .map_err(|m| PyRuntimeError::new_err(format!("internal error: {m}")))?;
                Some(s)
            }
            None => None,
        };
        Ok(Self {
            spec,
            model,
            task_name: task.map(|t| t.name().to_owned()),
            track: task.and_then(|t| t.track()).map(TrackInfo::new),
            start,
        })
    }

    fn layout(&self) -> StateLayout {
        self.model.layout()
    }

    /// Reads `(state, input, mode)`, runs `f` on them under the panic guard.
    fn with_args<T>(
        &self,
        state: &Bound<'_, PyAny>,
        input: &Bound<'_, PyAny>,
        mode: &str,
        f: impl FnOnce(&[f64], &Input<'_>, &mut Scratch) -> T,
    ) -> PyResult<T> {
        let mode = input_mode(mode)?;
        let state = f64_vector("state", state, self.layout().len())?;
        let values = f64_vector("input", input, 4 * self.model.n())?;
        let input = Input {
            mode,
            values: &values,
        };
        let mut scratch = Scratch::new(&self.model);
        guarded(|| f(&state, &input, &mut scratch))
            .map_err(|m| PyRuntimeError::new_err(format!("internal error (Rust panic): {m}")))
    }
}

#[pymethods]
impl PyDynamics {
    /// The system of a task: a built-in task name or a task `.toml` path, with `overrides`
    /// (`"key.path=value"`) applied, and optional `attachments` (n × 3) [m, payload frame].
    #[new]
    #[pyo3(signature = (task, overrides = Vec::new(), attachments = None))]
    fn new(
        task: &str,
        overrides: Vec<String>,
        attachments: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let task = load_task(task, &overrides)?;
        let spec = task
            .config()
            .system
            .spec()
            .map_err(|e| value_error(e.to_string()))?;
        Self::build(spec, attachments, Some(&task))
    }

    /// A system from a preset name or a system spec's TOML text, with optional `attachments`.
    #[staticmethod]
    #[pyo3(signature = (system, attachments = None))]
    fn from_system(system: &str, attachments: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let spec = match presets::by_name(system) {
            Ok(spec) => spec,
            Err(_) if !system.contains('[') && !system.contains('=') => {
                return Err(value_error(format!(
                    "unknown system preset {system:?} (known: {}; or give a system spec's TOML text)",
                    presets::NAMES.join(", ")
                )))
            }
            Err(_) => toml::from_str::<SystemSpec>(system)
                .map_err(|e| value_error(format!("invalid system spec: {e}")))?,
        };
        Self::build(spec, attachments, None)
    }

    /// Number of quadrotors n.
    #[getter]
    fn n(&self) -> usize {
        self.model.n()
    }

    /// Length of the flat state, 13 + 13 n.
    #[getter]
    fn state_dim(&self) -> usize {
        self.layout().len()
    }

    /// Name of the task it was built from, or `None`.
    #[getter]
    fn task_name(&self) -> Option<&str> {
        self.task_name.as_deref()
    }

    /// The race task's track (the dict of `VecEnv.track`), or `None`.
    #[getter]
    fn track<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.track.as_ref().map(|t| t.to_dict(py)).transpose()
    }

    /// The race task's nominal start (payload at rest at the track's start, quads in the
    /// hover formation, rotated to the start yaw) as a flat float64 state, or `None`.
    #[getter]
    fn nominal_start<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.start.as_ref().map(|s| PyArray1::from_slice(py, s))
    }

    /// A `slung sim` scenario's `state` object (JSON text: `payload`, `links`, `quads`; as a
    /// `slung plan` node's `state`) as the model's flat float64 state (`13 + 13 n` values).
    /// `ValueError` names a field that is missing, not finite or off its manifold.
    fn flat_state<'py>(&self, py: Python<'py>, spec: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let spec: slung_dynamics::StateSpec =
            serde_json::from_str(spec).map_err(|e| value_error(format!("state: {e}")))?;
        let state = spec
            .to_state(&self.model)
            .map_err(|e| value_error(format!("state: {e}")))?;
        Ok(PyArray1::from_slice(py, state.as_slice()))
    }

    /// The model's parameters, SI units: `gravity` [m/s², along −e3], `payload_mass` [kg],
    /// `payload_inertia` (3×3 rows, payload frame) [kg m²], `quads` (per quad `mass`,
    /// `inertia` (rows, quad body), `link_length` [m], `attachment` [m, payload frame]),
    /// `arm_length` [m], `mixer_d` (arm_length / √2 as the mixer uses it) [m],
    /// `torque_coefficient` [m], `max_motor_thrust` [N], `rate_gain` [1/s] and
    /// `max_body_rate` [rad/s] (body x, y, z).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.model;
        let a = &m.actuator;
        let d = PyDict::new(py);
        d.set_item("n", m.n())?;
        d.set_item("gravity", m.gravity)?;
        d.set_item("payload_mass", m.payload_mass)?;
        d.set_item("payload_inertia", rows(&m.payload_inertia))?;
        let mut quads = Vec::with_capacity(m.n());
        for q in &m.quads {
            let qd = PyDict::new(py);
            qd.set_item("mass", q.mass)?;
            qd.set_item("inertia", rows(&q.inertia))?;
            qd.set_item("link_length", q.link_length)?;
            qd.set_item("attachment", q.attachment.to_array().to_vec())?;
            quads.push(qd);
        }
        d.set_item("quads", quads)?;
        d.set_item("arm_length", self.spec.actuator.arm_length)?;
        d.set_item("mixer_d", a.mixer.d)?;
        d.set_item("torque_coefficient", a.mixer.kappa)?;
        d.set_item("max_motor_thrust", a.max_motor_thrust)?;
        d.set_item("rate_gain", a.rate_gain.to_array().to_vec())?;
        d.set_item("max_body_rate", a.max_body_rate.to_array().to_vec())?;
        Ok(d)
    }

    /// Time derivative of `state` (float64[state_dim]) under `input` (float64[4 n], per quad
    /// `[f, Mx, My, Mz]` [N, N m body] for `mode="wrench"`, `[f_cmd, wx, wy, wz]` [N, rad/s
    /// body] for `mode="rates"`), in the state's layout (quaternion slots hold quaternion
    /// derivatives).
    #[pyo3(signature = (state, input, mode = "wrench"))]
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        input: &Bound<'py, PyAny>,
        mode: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let out = self.with_args(state, input, mode, |s, inp, scratch| {
            let mut out = vec![0.0; s.len()];
            derivative(&self.model, s, inp, &mut out, scratch);
            out
        })?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// Link tensions T_i [N] (positive = taut), float64[n], at `state` under `input`.
    #[pyo3(signature = (state, input, mode = "wrench"))]
    fn link_tensions<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        input: &Bound<'py, PyAny>,
        mode: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let out = self.with_args(state, input, mode, |s, inp, scratch| {
            link_tensions(&self.model, s, inp, scratch)
        })?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// The wrench each quad actually gets, float64[4 n] (`[f, Mx, My, Mz]` [N, N m body]):
    /// `input` itself for `mode="wrench"`; for `"rates"` the rate controller's output after
    /// the motor limits.
    #[pyo3(signature = (state, input, mode = "wrench"))]
    fn applied_wrench<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        input: &Bound<'py, PyAny>,
        mode: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let out = self.with_args(state, input, mode, |s, inp, scratch| {
            let mut out = vec![0.0; s.len()];
            derivative(&self.model, s, inp, &mut out, scratch);
            let vectors: Vec<[f64; 3]> = scratch.moment.iter().map(|m| m.to_array()).collect();
            Input::pack(&scratch.thrust, &vectors)
        })?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// Collective thrust and body moment of motor thrusts: float64[4 n] motors (per quad
    /// motors 0–3 [N], X layout of `slung_dynamics::MotorMixer`) to float64[4 n] wrench
    /// (per quad `[f, Mx, My, Mz]` [N, N m body]). No limits applied.
    fn wrench_from_motors<'py>(
        &self,
        py: Python<'py>,
        motors: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = f64_vector("motors", motors, 4 * self.model.n())?;
        let mixer = self.model.actuator.mixer;
        let out: Vec<f64> = t
            .chunks_exact(4)
            .flat_map(|c| {
                let (f, m) = mixer.wrench_from_motors([c[0], c[1], c[2], c[3]]);
                [f, m.x, m.y, m.z]
            })
            .collect();
        Ok(PyArray1::from_vec(py, out))
    }

    /// Motor thrusts float64[4 n] [N] of a wrench float64[4 n] (per quad `[f, Mx, My, Mz]`):
    /// exact (may leave `[0, max_motor_thrust]`) with `saturate=False`; with `saturate=True`
    /// through the motor limits as the `rates` path applies them (`ActuatorModel::saturate`).
    #[pyo3(signature = (wrench, saturate = false))]
    fn motors_from_wrench<'py>(
        &self,
        py: Python<'py>,
        wrench: &Bound<'py, PyAny>,
        saturate: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = f64_vector("wrench", wrench, 4 * self.model.n())?;
        let act = self.model.actuator;
        let out: Vec<f64> = w
            .chunks_exact(4)
            .flat_map(|c| {
                let m = DVec3::new(c[1], c[2], c[3]);
                if saturate {
                    act.saturate(c[0], m)
                } else {
                    act.mixer.motors_from_wrench(c[0], m)
                }
            })
            .collect();
        Ok(PyArray1::from_vec(py, out))
    }

    fn __repr__(&self) -> String {
        match &self.task_name {
            Some(t) => format!("Dynamics(task={t:?}, n={})", self.model.n()),
            None => format!("Dynamics(n={})", self.model.n()),
        }
    }
}
