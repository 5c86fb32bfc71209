//! Which task a `VecEnv(task, ...)` call means.

use std::path::Path;

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::PyResult;

use slung_tasks::{builtin_toml, Task};

/// Loads a task: a built-in name (one of `slung_tasks::BUILTIN_NAMES`) or the path of a `.toml`
/// task file. A name that is neither a built-in nor an existing file: `FileNotFoundError` when it
/// looks like a file (ends in `.toml` or holds a path separator), else `ValueError` listing the
/// built-ins.
pub(crate) fn load_task(spec: &str) -> PyResult<Task> {
    let path = Path::new(spec);
    let looks_like_file = spec.ends_with(".toml") || spec.contains(std::path::MAIN_SEPARATOR);
    if builtin_toml(spec).is_some() {
        Task::builtin(spec).map_err(|e| PyValueError::new_err(e.to_string()))
    } else if path.is_file() {
        Task::from_toml_file(path)
            .map_err(|e| PyValueError::new_err(format!("task file `{spec}`: {e}")))
    } else if looks_like_file {
        Err(PyFileNotFoundError::new_err(format!(
            "task file `{spec}` not found"
        )))
    } else {
        Task::builtin(spec).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}
