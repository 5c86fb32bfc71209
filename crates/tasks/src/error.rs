//! The one error type of task loading and validation.

use thiserror::Error;

/// Errors from resolving, loading or validating a task or a track.
#[derive(Debug, Error)]
pub enum TaskError {
    /// A configuration value is out of range.
    #[error("invalid task config `{field}`: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `sim.substeps`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The TOML text does not parse or has unknown / mistyped fields.
    #[error("task config {source_name}: {message}")]
    Parse {
        /// File name or `<builtin NAME>`.
        source_name: String,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A field that exists for another kind of task, e.g. `reward.lap_bonus` in a hover task.
    #[error("task config {source_name}: {field}: means nothing for a {kind} task")]
    NotForKind {
        /// File name or `<builtin NAME>`.
        source_name: String,
        /// Dotted path of the field, e.g. `reward.lap_bonus`.
        field: String,
        /// The task's kind, `hover` or `race`.
        kind: &'static str,
    },
    /// A task or track file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Neither a built-in task nor an existing file.
    #[error("unknown task `{0}`: not a built-in task (built in: {list}) and not a file", list = crate::BUILTIN_NAMES.join(", "))]
    UnknownBuiltin(String),
    /// Neither a built-in track nor an existing file.
    #[error("unknown track `{0}`: not a built-in track (built in: {list}) and not a file", list = crate::registry::BUILTIN_TRACKS.join(", "))]
    UnknownTrack(String),
    /// A chain of `extends` that comes back to a file it started from.
    #[error("task config: `extends` cycle: {chain}")]
    ExtendsCycle {
        /// The chain, e.g. `a.toml → b.toml → a.toml`.
        chain: String,
    },
    /// A `key.path=value` override that cannot be parsed or applied.
    #[error("override `{text}`: {reason}")]
    Override {
        /// The override as given.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// The system does not validate.
    #[error("task system: {0}")]
    System(#[from] slung_dynamics::DynamicsError),
}

impl TaskError {
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn parse(source_name: &str, message: impl std::fmt::Display) -> Self {
        Self::Parse {
            source_name: source_name.to_string(),
            message: message.to_string(),
        }
    }
}

/// Checks `v` finite and ≥ 0; the error names `field`.
pub(crate) fn finite_nonneg(field: &str, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(TaskError::invalid(
            field,
            format!("must be finite and ≥ 0, got {v}"),
        ))
    }
}

/// Checks every entry of `v` finite; the error names `field[k]`.
pub(crate) fn finite(field: &str, v: &[f64]) -> Result<(), TaskError> {
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(TaskError::invalid(
            format!("{field}[{k}]"),
            "must be finite",
        ));
    }
    Ok(())
}
