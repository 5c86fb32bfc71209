//! `slung.Snapshot`: one env's simulation, read-only from Python, for `VecEnv.restore`.

use numpy::PyArray1;
use pyo3::prelude::*;

use slung_vecenv::EnvSnapshot;

/// One env's simulation at a control step, from `VecEnv.snapshot(i)`: the flat dynamics state
/// and the episode bookkeeping. Immutable; read its fields, or give it to `VecEnv.restore`.
#[pyclass(name = "Snapshot", module = "slung", frozen)]
pub struct PySnapshot(pub(crate) EnvSnapshot);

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
    /// Race: the latest flying lap, first gate to first gate [s]; NaN before the first gate
    /// has been passed twice.
    #[getter]
    fn last_flying_lap(&self) -> f64 {
        self.0.episode.race.last_flying_lap
    }
    /// Race: flying laps completed (passages of the first gate after its first).
    #[getter]
    fn flying_laps(&self) -> u32 {
        self.0.episode.race.flying_laps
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
