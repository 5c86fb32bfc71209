//! The built-in tasks and tracks (TOML files owned by this crate, `configs/` and `tracks/`),
//! and the one resolver that the CLI, the vectorized env and the Python module use.
//!
//! Rule for a name or path, for tasks and tracks alike: a built-in name first, else an existing
//! file, else an error naming what was given and listing the built-ins (a missing file, when
//! the argument looks like a path — it ends in `.toml` or holds a `/` — is reported as such).
//! Task files may say `extends = "race3"` and override only what they name, and overrides
//! `key.path=value` apply after that (see [`crate::overlay`]).
//!
//! ```
//! use slung_tasks::{resolve_task, Override};
//! let t = resolve_task("race3", &[Override::parse("sim.substeps=4").unwrap()]).unwrap();
//! assert_eq!(t.config().sim.substeps, 4);
//! let e = resolve_task("race9", &[]).unwrap_err().to_string();
//! assert!(e.contains("race9") && e.contains("hover1, hover3, race1, race3"));
//! assert_eq!(slung_tasks::resolve_track("circle").unwrap().spec.name, "circle");
//! ```

use std::path::{Path, PathBuf};

pub use crate::builtins::{
    builtin_toml, builtin_track_toml, Source, BUILTIN_NAMES, BUILTIN_TRACKS,
};
use crate::overlay::{self, Override};
use crate::race::Track;
use crate::{Task, TaskConfig, TaskError};

fn looks_like_path(s: &str) -> bool {
    s.ends_with(".toml") || s.contains('/') || s.contains(std::path::MAIN_SEPARATOR)
}

fn not_found(s: &str) -> TaskError {
    TaskError::Io {
        path: s.to_string(),
        source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
    }
}

/// Finds a task: a built-in name, else an existing file; errors list the built-ins.
pub fn locate_task(name_or_path: &str) -> Result<Source, TaskError> {
    if let Some(name) = BUILTIN_NAMES.iter().find(|n| **n == name_or_path) {
        Ok(Source::Builtin(name))
    } else if Path::new(name_or_path).is_file() {
        Ok(Source::File(PathBuf::from(name_or_path)))
    } else if looks_like_path(name_or_path) {
        Err(not_found(name_or_path))
    } else {
        Err(TaskError::UnknownBuiltin(name_or_path.to_string()))
    }
}

/// The task config named by a built-in name or a file path, with `extends` chains merged and
/// `overrides` applied in order (not yet validated: [`Task::new`] does that).
pub fn resolve_task_config(
    name_or_path: &str,
    overrides: &[Override],
) -> Result<TaskConfig, TaskError> {
    let source = locate_task(name_or_path)?;
    let label = source.label();
    let mut table = overlay::load(&source)?;
    for o in overrides {
        o.apply(&mut table)?;
    }
    TaskConfig::from_table(table, &label)
}

/// The validated task named by a built-in name or a file path, with overrides (see
/// [`resolve_task_config`]).
pub fn resolve_task(name_or_path: &str, overrides: &[Override]) -> Result<Task, TaskError> {
    Task::new(resolve_task_config(name_or_path, overrides)?)
}

/// The validated task of TOML `text` not read from a file (an exported policy's `slung.task`
/// metadata, say; `label` names it in errors), with `overrides` applied in order: what
/// `slung eval --set` and `slung_train` use on a policy's own task.
///
/// ```
/// use slung_tasks::{registry::resolve_task_text, Override, Task};
/// let text = Task::builtin("race1").unwrap().to_toml().to_string();
/// let finer = resolve_task_text(&text, "race1", &[Override::parse("sim.substeps=8").unwrap()]).unwrap();
/// assert_eq!(finer.config().sim.substeps, 8);
/// assert!(resolve_task_text(&text, "race1", &[Override::parse("sim.substepz=8").unwrap()])
///     .unwrap_err().to_string().contains("substepz"));
/// ```
pub fn resolve_task_text(
    text: &str,
    label: &str,
    overrides: &[Override],
) -> Result<Task, TaskError> {
    let mut table = overlay::load_text(text, label)?;
    for o in overrides {
        o.apply(&mut table)?;
    }
    Task::new(TaskConfig::from_table(table, label)?)
}

/// The validated track named by a built-in track name or a path to a track TOML file.
pub fn resolve_track(name_or_path: &str) -> Result<Track, TaskError> {
    if let Some(text) = builtin_track_toml(name_or_path) {
        return Track::from_toml_str(text, &format!("<builtin track {name_or_path}>"));
    }
    if !Path::new(name_or_path).is_file() {
        return Err(if looks_like_path(name_or_path) {
            not_found(name_or_path)
        } else {
            TaskError::UnknownTrack(name_or_path.to_string())
        });
    }
    let text = std::fs::read_to_string(name_or_path).map_err(|source| TaskError::Io {
        path: name_or_path.to_string(),
        source,
    })?;
    Track::from_toml_str(&text, name_or_path)
}
