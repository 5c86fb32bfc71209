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
//!
//! Modules: `vecenv` (the `VecEnv` class), `snapshot` (the `Snapshot` class), `track` (the
//! `VecEnv.track` dict), `task` (which task a name or path means), `convert` (numpy arrays in
//! and zero-copy views out), `guard` (panics caught, a poisoned env refusing use), `mlp` (the `ExactMlp` class: policies'
//! MLPs in fixed-order float32, the same bits on every CPU), `dynamics` (the `Dynamics` class:
//! one system's equations of motion, link tensions and mixer, evaluated point-wise). The Python
//! signatures are in `python/train/slung/slung.pyi`.

mod convert;
mod dynamics;
mod guard;
mod mlp;
mod snapshot;
mod task;
mod track;
mod vecenv;

use pyo3::prelude::*;

/// slung: n quadrotors carrying a payload on rigid links, as a vectorized RL environment.
#[pymodule]
fn slung(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<vecenv::PyVecEnv>()?;
    m.add_class::<snapshot::PySnapshot>()?;
    m.add_class::<mlp::PyExactMlp>()?;
    m.add_class::<dynamics::PyDynamics>()?;
    Ok(())
}
