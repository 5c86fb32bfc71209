//! [`Policy`]: an exported ONNX policy loaded, checked and optimized by tract, and run (the
//! `onnx` feature, on by default).

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::sync::Arc;

use tract_onnx::model::ParseResult;
use tract_onnx::pb;
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::internal::DimLike;

use crate::PolicyError;

/// How the model declares its batch (first) dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BatchDim {
    /// A symbolic batch (the symbol's name as tract prints it): any number of rows per call,
    /// evaluated in one tract call.
    Symbolic(String),
    /// A batch fixed at 1: rows are evaluated one by one.
    One,
}

type Plan = Arc<TypedSimplePlan>;

/// A loaded, optimized ONNX policy, ready to run.
///
/// Cloning is cheap (the plan and metadata are shared); a `Policy` can be used from several
/// threads at once.
#[derive(Clone)]
pub struct Policy {
    plan: Plan,
    obs_dim: usize,
    act_dim: usize,
    batch: BatchDim,
    input_name: String,
    output_name: String,
    metadata: Arc<BTreeMap<String, String>>,
}

impl fmt::Debug for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Policy")
            .field("obs_dim", &self.obs_dim)
            .field("act_dim", &self.act_dim)
            .field("batch", &self.batch)
            .field("input_name", &self.input_name)
            .field("output_name", &self.output_name)
            .field("metadata", &self.metadata)
            .finish_non_exhaustive()
    }
}

fn tract_message(e: &TractError) -> String {
    format!("{e:#}")
}

fn corrupt(e: &TractError) -> PolicyError {
    PolicyError::Corrupt {
        message: tract_message(e),
    }
}

impl Policy {
    /// Loads, checks and optimizes the ONNX policy at `path`.
    ///
    /// External data files named by the model are read from the model's directory.
    ///
    /// # Errors
    ///
    /// [`PolicyError::MissingFile`] if there is no file at `path`, [`PolicyError::Io`] if it
    /// cannot be read, and otherwise as [`Policy::from_bytes`].
    pub fn load(path: impl AsRef<Path>) -> Result<Policy, PolicyError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                PolicyError::MissingFile {
                    path: path.to_path_buf(),
                }
            } else {
                PolicyError::Io {
                    path: path.to_path_buf(),
                    source,
                }
            }
        })?;
        let dir = path.parent().unwrap_or_else(|| Path::new(""));
        let dir = dir.to_str().ok_or_else(|| PolicyError::ExternalData {
            message: format!("model directory {} is not valid UTF-8", dir.display()),
        })?;
        Self::from_bytes_in(&bytes, Some(dir))
    }

    /// Loads, checks and optimizes an ONNX policy from the bytes of a `.onnx` file.
    ///
    /// # Errors
    ///
    /// [`PolicyError::Corrupt`] if the bytes are not an ONNX model tract can parse,
    /// [`PolicyError::ExternalData`] if the model keeps weights in an external file,
    /// [`PolicyError::WrongIoCount`] / [`PolicyError::BadTensor`] if it is not a
    /// `[batch, obs_dim] -> [batch, act_dim]` `f32` model, [`PolicyError::Compile`] if tract
    /// cannot optimize it.
    pub fn from_bytes(bytes: &[u8]) -> Result<Policy, PolicyError> {
        Self::from_bytes_in(bytes, None)
    }

    fn from_bytes_in(bytes: &[u8], model_dir: Option<&str>) -> Result<Policy, PolicyError> {
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|e| corrupt(&e))?;
        let graph = proto.graph.as_ref().ok_or_else(|| PolicyError::Corrupt {
            message: "the ONNX model contains no graph".into(),
        })?;
        if graph.node.is_empty() && graph.input.is_empty() && graph.output.is_empty() {
            return Err(PolicyError::Corrupt {
                message: "the ONNX graph is empty".into(),
            });
        }
        let external = graph.initializer.iter().any(|t| {
            t.data_location == Some(pb::tensor_proto::DataLocation::External as i32)
                || !t.external_data.is_empty()
        });
        if external && model_dir.is_none() {
            return Err(PolicyError::ExternalData {
                message: "the model keeps its weights in an external data file; \
                          load it from a path with Policy::load"
                    .into(),
            });
        }
        let metadata: BTreeMap<String, String> = proto
            .metadata_props
            .iter()
            .map(|e| (e.key.clone(), e.value.clone()))
            .collect();

        let ParseResult {
            model,
            unresolved_inputs,
            ..
        } = onnx.parse(&proto, model_dir).map_err(|e| {
            if external {
                PolicyError::ExternalData {
                    message: tract_message(&e),
                }
            } else {
                corrupt(&e)
            }
        })?;
        if !unresolved_inputs.is_empty() {
            return Err(PolicyError::Corrupt {
                message: format!("unresolved graph inputs: {unresolved_inputs:?}"),
            });
        }
        let (inputs, outputs) = (model.inputs.len(), model.outputs.len());
        if inputs != 1 || outputs != 1 {
            return Err(PolicyError::WrongIoCount { inputs, outputs });
        }
        let input_name = model.node(model.inputs[0].node).name.clone();
        let output_name = model.outlet_label(model.outputs[0]).map_or_else(
            || model.node(model.outputs[0].node).name.clone(),
            str::to_string,
        );

        let typed = model.into_typed().map_err(|e| corrupt(&e))?;
        let (obs_dim, in_batch) = check_fact("input", &input_name, typed.input_fact(0))?;
        let (act_dim, out_batch) = check_fact("output", &output_name, typed.output_fact(0))?;
        let batch = match (in_batch, out_batch) {
            (BatchDim::One, BatchDim::One) => BatchDim::One,
            (BatchDim::Symbolic(s), BatchDim::Symbolic(o)) if s == o => BatchDim::Symbolic(s),
            (i, o) => {
                return Err(PolicyError::BadTensor {
                    which: "output",
                    name: output_name,
                    fact: format!("{:?}", typed.output_fact(0).ok()),
                    reason: format!("output batch {o:?} does not follow the input batch {i:?}"),
                })
            }
        };

        let plan = typed
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| PolicyError::Compile {
                message: tract_message(&e),
            })?;

        Ok(Policy {
            plan,
            obs_dim,
            act_dim,
            batch,
            input_name,
            output_name,
            metadata: Arc::new(metadata),
        })
    }

    /// Number of observation floats per row (the model's input feature size).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Number of action floats per row (the model's output feature size).
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// How the model declares its batch dimension.
    pub fn batch(&self) -> &BatchDim {
        &self.batch
    }

    /// Name of the model's input node (`obs` for the project's exporters).
    pub fn input_name(&self) -> &str {
        &self.input_name
    }

    /// Name of the model's output (`actions` for the project's exporters).
    pub fn output_name(&self) -> &str {
        &self.output_name
    }

    /// The ONNX `metadata_props` of the model, as key/value strings.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// Checks that the model maps `obs_dim` observations to `act_dim` actions.
    ///
    /// # Errors
    ///
    /// [`PolicyError::SizeMismatch`], naming the expected and found sizes.
    ///
    /// ```
    /// use slung_policy_runtime::Policy;
    /// let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/mlp48x12.onnx")).unwrap();
    /// let policy = Policy::from_bytes(&bytes).unwrap();
    /// assert!(policy.expect_sizes(48, 12).is_ok());
    /// let err = policy.expect_sizes(18, 4).unwrap_err().to_string();
    /// assert!(err.contains("18") && err.contains("48"), "{err}");
    /// ```
    pub fn expect_sizes(&self, obs_dim: usize, act_dim: usize) -> Result<(), PolicyError> {
        if obs_dim == self.obs_dim && act_dim == self.act_dim {
            Ok(())
        } else {
            Err(PolicyError::SizeMismatch {
                expected_obs: obs_dim,
                expected_act: act_dim,
                found_obs: self.obs_dim,
                found_act: self.act_dim,
            })
        }
    }

    /// Evaluates the policy on a batch of rows.
    ///
    /// `obs` holds `batch` rows of [`obs_dim`](Self::obs_dim) floats (row-major), `actions`
    /// receives `batch` rows of [`act_dim`](Self::act_dim) floats. With a symbolic batch all
    /// rows go through tract in one call; with a batch fixed at 1, row by row. An empty `obs`
    /// (zero rows) with an empty `actions` is a no-op.
    ///
    /// # Errors
    ///
    /// [`PolicyError::BadSliceLength`] if `obs.len()` is not a multiple of `obs_dim` or
    /// `actions.len()` is not `batch * act_dim`; [`PolicyError::Run`] if tract fails.
    pub fn run(&self, obs: &[f32], actions: &mut [f32]) -> Result<(), PolicyError> {
        if obs.len() % self.obs_dim != 0 {
            return Err(PolicyError::BadSliceLength {
                what: "obs",
                len: obs.len(),
                expected: format!("a multiple of obs_dim {}", self.obs_dim),
            });
        }
        let batch = obs.len() / self.obs_dim;
        if actions.len() != batch * self.act_dim {
            return Err(PolicyError::BadSliceLength {
                what: "actions",
                len: actions.len(),
                expected: format!(
                    "{} ({batch} rows of act_dim {})",
                    batch * self.act_dim,
                    self.act_dim
                ),
            });
        }
        match self.batch {
            _ if batch == 0 => Ok(()),
            BatchDim::Symbolic(_) => self.eval(batch, obs, actions),
            BatchDim::One => obs
                .chunks_exact(self.obs_dim)
                .zip(actions.chunks_exact_mut(self.act_dim))
                .try_for_each(|(o, a)| self.eval(1, o, a)),
        }
    }

    /// Evaluates the policy on one row: `obs.len() == obs_dim`, `actions.len() == act_dim`.
    ///
    /// # Errors
    ///
    /// [`PolicyError::BadSliceLength`] on other lengths; [`PolicyError::Run`] if tract fails.
    ///
    /// ```
    /// use slung_policy_runtime::{Policy, PolicyError};
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/mlp48x12_batch1.onnx");
    /// let policy = Policy::load(path)?;
    /// let mut actions = [0.0_f32; 12];
    /// policy.run_one(&[0.1; 48], &mut actions)?;
    /// // A row of the wrong length is an error that says which slice and what was expected.
    /// let err = policy.run_one(&[0.1; 47], &mut actions).unwrap_err();
    /// assert!(matches!(err, PolicyError::BadSliceLength { what: "obs", len: 47, .. }));
    /// # Ok::<(), PolicyError>(())
    /// ```
    pub fn run_one(&self, obs: &[f32], actions: &mut [f32]) -> Result<(), PolicyError> {
        if obs.len() != self.obs_dim {
            return Err(PolicyError::BadSliceLength {
                what: "obs",
                len: obs.len(),
                expected: format!("obs_dim {}", self.obs_dim),
            });
        }
        if actions.len() != self.act_dim {
            return Err(PolicyError::BadSliceLength {
                what: "actions",
                len: actions.len(),
                expected: format!("act_dim {}", self.act_dim),
            });
        }
        self.eval(1, obs, actions)
    }

    /// One tract call on `batch` rows; lengths already checked.
    fn eval(&self, batch: usize, obs: &[f32], actions: &mut [f32]) -> Result<(), PolicyError> {
        let run_err = |e: TractError| PolicyError::Run {
            message: tract_message(&e),
        };
        let input = Tensor::from_shape(&[batch, self.obs_dim], obs).map_err(run_err)?;
        let outputs = self.plan.run(tvec![input.into()]).map_err(run_err)?;
        let out = outputs.first().ok_or_else(|| PolicyError::Run {
            message: "the model returned no output".into(),
        })?;
        let view = out.try_as_plain_ram().map_err(run_err)?;
        let values = view.as_slice::<f32>().map_err(run_err)?;
        if out.shape() != [batch, self.act_dim] {
            return Err(PolicyError::Run {
                message: format!(
                    "the model returned shape {:?}, expected [{batch}, {}]",
                    out.shape(),
                    self.act_dim
                ),
            });
        }
        actions.copy_from_slice(values);
        Ok(())
    }
}

/// Checks one input/output fact: `f32`, rank 2, concrete feature size, batch symbolic or 1.
fn check_fact(
    which: &'static str,
    name: &str,
    fact: TractResult<&TypedFact>,
) -> Result<(usize, BatchDim), PolicyError> {
    let fact = fact.map_err(|e| corrupt(&e))?;
    let bad = |reason: String| PolicyError::BadTensor {
        which,
        name: name.to_string(),
        fact: format!("{fact:?}"),
        reason,
    };
    if fact.datum_type != f32::datum_type() {
        return Err(bad(format!(
            "element type is {:?}, expected F32",
            fact.datum_type
        )));
    }
    let dims = fact.shape.dims();
    if dims.len() != 2 {
        return Err(bad(format!(
            "rank is {}, expected 2 ([batch, features])",
            dims.len()
        )));
    }
    let features = dims[1].to_usize().map_err(|_| {
        bad(format!(
            "feature dimension {} is not a concrete number",
            dims[1]
        ))
    })?;
    if features == 0 {
        return Err(bad("feature dimension is 0".into()));
    }
    let batch = match dims[0].to_usize() {
        Ok(1) => BatchDim::One,
        Ok(n) => {
            return Err(bad(format!(
                "batch is fixed at {n}; only a symbolic batch or a batch of 1 is supported"
            )))
        }
        Err(_) => BatchDim::Symbolic(dims[0].to_string()),
    };
    Ok((features, batch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_is_send_sync_clone() {
        fn assert_traits<T: Send + Sync + Clone + 'static>() {}
        assert_traits::<Policy>();
        assert_traits::<BatchDim>();
        fn assert_error<T: std::error::Error + Send + Sync + 'static>() {}
        assert_error::<PolicyError>();
    }
}
