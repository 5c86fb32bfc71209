use thiserror::Error;

/// Errors from loading or validating a task.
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
    /// A task file could not be read.
    #[error("cannot read task config {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No built-in task has this name.
    #[error("unknown task `{0}` (built in: {list})", list = crate::BUILTIN_NAMES.join(", "))]
    UnknownBuiltin(String),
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
}
