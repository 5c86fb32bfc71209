//! Runs an exported ONNX policy (an MLP) with [tract](https://github.com/sonos/tract).
//!
//! The crate knows nothing of the simulator: a policy is a function from `obs_dim` floats to
//! `act_dim` floats per row, and those sizes are plain numbers read from the model file.
//!
//! The expected model has one input (named `obs` by the project's exporters) of shape
//! `[batch, obs_dim]` and one output (`actions`) of shape `[batch, act_dim]`, both `f32`.
//! The batch dimension may be
//!
//! * **symbolic** (e.g. `"batch"`, what `make_fixtures.py` and a dynamic-axis torch export
//!   write): the symbol is kept through optimization and [`Policy::run`] evaluates all rows in
//!   one tract call; or
//! * **fixed at 1** (what rsl-rl's `export_policy_to_onnx` writes): [`Policy::run`] then runs the
//!   rows one by one.
//!
//! A fixed batch other than 1 is refused.
//!
//! **External data** (`policy.onnx` + `policy.onnx.data`, as torch's dynamo exporter and
//! sometimes rsl-rl write) is supported by [`Policy::load`], which resolves the data file
//! relative to the model's directory (it must lie inside that directory). [`Policy::from_bytes`]
//! has no directory to look in and refuses such models with [`PolicyError::ExternalData`].
//!
//! The model is parsed, checked and optimized once, at load; the runnable plan is shared
//! behind an `Arc`, so a [`Policy`] is cheap to clone and is `Send + Sync`.
//!
//! **Exact evaluation.** [`ExactMlp`] runs the same function (normalizer, linear layers, ELU)
//! from its weights in plain `f32` arithmetic in one fixed order, so that it gives the same bits
//! on every CPU, where tract's kernels (chosen by CPU) differ in the last bit; it holds one set of
//! weights per member, for populations of perturbed copies (slung's evolution strategies).
//! It needs no tract: with `default-features = false` (no `onnx` feature) the crate is
//! `ExactMlp` alone.
//!
//! # Example
//!
//! ```
//! use slung_policy_runtime::Policy;
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/mlp48x12.onnx");
//! let policy = Policy::load(path)?;
//! policy.expect_sizes(48, 12)?;
//! assert_eq!(policy.metadata().get("slung.obs_dim").map(String::as_str), Some("48"));
//!
//! // Two rows of observations in, two rows of actions out, in one call.
//! let obs = vec![0.0_f32; 2 * policy.obs_dim()];
//! let mut actions = vec![0.0_f32; 2 * policy.act_dim()];
//! policy.run(&obs, &mut actions)?;
//! assert_eq!(actions[..12], actions[12..]); // equal inputs, equal rows
//! assert!(actions.iter().all(|a| a.abs() < 1.0)); // the fixture ends in a tanh
//! # Ok::<(), slung_policy_runtime::PolicyError>(())
//! ```

/// The crate README's examples, run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

mod error;
mod exact;
#[cfg(feature = "onnx")]
mod onnx;

pub use error::PolicyError;
pub use exact::{ExactMlp, MemberLayer};
#[cfg(feature = "onnx")]
pub use onnx::{BatchDim, Policy};
