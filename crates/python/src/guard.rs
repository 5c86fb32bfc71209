//! Panic guards: no Rust panic crosses into Python. A caught panic becomes a `RuntimeError`,
//! and the env it happened in refuses further use ([`Poison`]), since its buffers may be
//! half-written.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::PyRuntimeError;
use pyo3::PyErr;
use pyo3::PyResult;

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
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| panic_message(p.as_ref()))
}

/// Whether an object is still usable: set, with the message, once a panic was caught in it.
#[derive(Debug, Default)]
pub(crate) struct Poison(Option<String>);

impl Poison {
    /// `RuntimeError` once poisoned.
    pub fn check(&self) -> PyResult<()> {
        match &self.0 {
            Some(msg) => Err(PyRuntimeError::new_err(format!(
                "this VecEnv is unusable after an internal error: {msg}"
            ))),
            None => Ok(()),
        }
    }

    /// Records a panic caught in `what` (e.g. `"step()"`) and returns the error to raise.
    pub fn set(&mut self, what: &str, msg: String) -> PyErr {
        let full = format!("internal error (Rust panic) in {what}: {msg}");
        self.0 = Some(full.clone());
        PyRuntimeError::new_err(full)
    }
}
