//! Which task a `VecEnv(task, ..., overrides=[...])` call means: the tasks crate's one resolver
//! (`slung_tasks::resolve_task`), as the CLI uses it.

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::PyResult;

use slung_tasks::{Override, Task, TaskError};

/// Loads a task: a built-in name (one of `slung_tasks::BUILTIN_NAMES`) or the path of a `.toml`
/// task file (which may `extends` another), with `overrides` (`"key.path=value"`, TOML values)
/// applied in order. A name that is neither a built-in nor an existing file: `FileNotFoundError`
/// when it looks like a file (ends in `.toml` or holds a path separator), else `ValueError`
/// listing the built-ins; a bad override or field: `ValueError` naming it.
pub(crate) fn load_task(spec: &str, overrides: &[String]) -> PyResult<Task> {
    let value_error = |e: TaskError| PyValueError::new_err(e.to_string());
    let overrides = overrides
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(value_error)?;
    slung_tasks::resolve_task(spec, &overrides).map_err(|e| match &e {
        TaskError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(format!("task file `{spec}` not found"))
        }
        _ => value_error(e),
    })
}
