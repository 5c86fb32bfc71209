//! The errors of loading and running a policy.

use std::path::PathBuf;

/// Everything that can go wrong loading or running a [`Policy`](crate::Policy).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// The model file does not exist.
    #[error("policy file not found: {}", path.display())]
    MissingFile {
        /// The path that was looked up.
        path: PathBuf,
    },
    /// The model file exists but could not be read.
    #[error("could not read policy file {}: {source}", path.display())]
    Io {
        /// The path that was read.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a valid ONNX model, or tract could not make a graph of them.
    #[error("corrupt or unparsable ONNX policy: {message}")]
    Corrupt {
        /// What tract (or the checks here) said.
        message: String,
    },
    /// The model keeps its weights in an external data file that is missing, unreadable, or
    /// (with [`Policy::from_bytes`](crate::Policy::from_bytes)) cannot be looked for.
    #[error("ONNX policy with external data: {message}")]
    ExternalData {
        /// What went wrong.
        message: String,
    },
    /// The model does not have exactly one input and one output.
    #[error("policy must have exactly 1 input and 1 output, found {inputs} inputs and {outputs} outputs")]
    WrongIoCount {
        /// Number of model inputs found.
        inputs: usize,
        /// Number of model outputs found.
        outputs: usize,
    },
    /// The input or output is not an `f32` tensor of shape `[batch, n]` with a concrete `n`
    /// and a batch that is symbolic or 1.
    #[error("policy {which} {name:?} has unsupported type/shape {fact}: {reason}")]
    BadTensor {
        /// `"input"` or `"output"`.
        which: &'static str,
        /// The tensor's name in the model.
        name: String,
        /// The tensor's type and shape as tract reports it.
        fact: String,
        /// Why it is refused.
        reason: String,
    },
    /// The model's sizes are not the ones the caller expected (see [`Policy::expect_sizes`](crate::Policy::expect_sizes)).
    #[error(
        "policy size mismatch: expected obs_dim {expected_obs} / act_dim {expected_act}, \
         the model has obs_dim {found_obs} / act_dim {found_act}"
    )]
    SizeMismatch {
        /// Observation size the caller expected.
        expected_obs: usize,
        /// Action size the caller expected.
        expected_act: usize,
        /// Observation size of the model.
        found_obs: usize,
        /// Action size of the model.
        found_act: usize,
    },
    /// A slice passed to [`Policy::run`](crate::Policy::run) or [`Policy::run_one`](crate::Policy::run_one) has the wrong length.
    #[error("bad {what} slice length {len}: expected {expected}")]
    BadSliceLength {
        /// `"obs"` or `"actions"`.
        what: &'static str,
        /// The length passed.
        len: usize,
        /// What was expected, in words.
        expected: String,
    },
    /// tract could not optimize the model into a runnable plan.
    #[error("could not optimize the ONNX policy into a runnable plan: {message}")]
    Compile {
        /// What tract said.
        message: String,
    },
    /// The weights given to an [`ExactMlp`](crate::ExactMlp) do not make an MLP: sizes that do
    /// not chain, a normalizer of the wrong length, a non-positive or non-finite divisor.
    #[error("bad MLP weights: {message}")]
    BadWeights {
        /// What is wrong, naming the layer or array.
        message: String,
    },
    /// tract failed while running the model.
    #[error("policy evaluation failed: {message}")]
    Run {
        /// What tract said.
        message: String,
    },
}
