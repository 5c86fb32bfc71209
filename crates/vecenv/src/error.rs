//! [`EnvError`]: what the vectorized env refuses, and why.

use thiserror::Error;

/// Errors of the vectorized env. Every variant names the offending input; an error leaves the
/// env unchanged.
#[derive(Debug, Error)]
pub enum EnvError {
    /// The action buffer has the wrong length.
    #[error("actions: expected {expected} values ({num_envs} envs × {act_dim}), got {got}")]
    ActionShape {
        /// Expected length.
        expected: usize,
        /// Number of envs.
        num_envs: usize,
        /// Actions per env.
        act_dim: usize,
        /// Length given.
        got: usize,
    },
    /// A buffer given to a setter has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// Bad configuration.
    #[error("vecenv config `{field}`: {reason}")]
    Config {
        /// Field name.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The rayon pool could not be built.
    #[error("thread pool: {0}")]
    Pool(String),
    /// An env index out of range.
    #[error("env index {index} out of range (num_envs = {num_envs})")]
    Index {
        /// Index given.
        index: usize,
        /// Number of envs.
        num_envs: usize,
    },
    /// A snapshot that does not fit this env.
    #[error("snapshot: {0}")]
    Snapshot(String),
}
