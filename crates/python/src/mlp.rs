//! The `ExactMlp` class: `slung_policy_runtime::ExactMlp` (an exported policy's MLP in
//! fixed-order float32 arithmetic, the same bits on every CPU) for Python, with one set of
//! weights per member. `slung_train.policy` evaluates every policy through it, and the ES
//! population (`slung_train.es`) runs its perturbed copies on it.

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use slung_policy_runtime::{ExactMlp, MemberLayer};

use crate::convert::{f32_array, type_name};
use crate::guard::guarded;

/// An MLP (normalizer, linear layers, ELU between them) with one set of weights per member,
/// evaluated in fixed-order float32 arithmetic: the same bits on every CPU.
#[pyclass(name = "ExactMlp", module = "slung", frozen)]
pub(crate) struct PyExactMlp {
    mlp: ExactMlp,
}

fn list_of<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let Ok(list) = obj.cast::<PyList>() else {
        if let Ok(seq) = obj.try_iter() {
            return seq.collect();
        }
        return Err(PyTypeError::new_err(format!(
            "{name} must be a list of float32 arrays, got {}",
            type_name(obj)
        )));
    };
    Ok(list.iter().collect())
}

#[pymethods]
impl PyExactMlp {
    /// `ExactMlp(mean, denom, weights, biases)`: the normalizer `(obs - mean) / denom`
    /// ((obs_dim,) float32 each), then layer k with weights[k] (members, out, in) and
    /// biases[k] (members, out), float32. `ValueError` naming what does not fit.
    #[new]
    fn new(
        mean: &Bound<'_, PyAny>,
        denom: &Bound<'_, PyAny>,
        weights: &Bound<'_, PyAny>,
        biases: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let (_, mean) = f32_array("mean", mean, 1)?;
        let (_, denom) = f32_array("denom", denom, 1)?;
        let (weights, biases) = (list_of("weights", weights)?, list_of("biases", biases)?);
        if weights.len() != biases.len() {
            return Err(PyValueError::new_err(format!(
                "{} weight arrays and {} bias arrays: one of each per layer",
                weights.len(),
                biases.len()
            )));
        }
        let mut members = None;
        let mut layers = Vec::with_capacity(weights.len());
        for (k, (w, b)) in weights.iter().zip(&biases).enumerate() {
            let (ws, w) = f32_array(&format!("weights[{k}]"), w, 3)?;
            let (bs, b) = f32_array(&format!("biases[{k}]"), b, 2)?;
            if bs != [ws[0], ws[1]] {
                return Err(PyValueError::new_err(format!(
                    "biases[{k}] has shape {bs:?}, weights[{k}] {ws:?}: expected biases (members, out) = ({}, {})",
                    ws[0], ws[1]
                )));
            }
            if *members.get_or_insert(ws[0]) != ws[0] {
                return Err(PyValueError::new_err(format!(
                    "weights[{k}] has {} members, weights[0] {}",
                    ws[0],
                    members.unwrap_or(0)
                )));
            }
            layers.push(MemberLayer {
                inputs: ws[2],
                outputs: ws[1],
                weights: w,
                biases: b,
            });
        }
        let mlp = ExactMlp::new(mean, denom, members.unwrap_or(0), layers)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyExactMlp { mlp })
    }

    /// Outputs (members, rows, act_dim) float32 of observations (members, rows, obs_dim)
    /// float32: member p runs its own weights on obs[p]. The GIL is released meanwhile.
    fn forward<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let (shape, obs) = f32_array("obs", obs, 3)?;
        let (p, n_obs, n_act) = (self.mlp.members(), self.mlp.obs_dim(), self.mlp.act_dim());
        if shape[0] != p || shape[2] != n_obs {
            return Err(PyValueError::new_err(format!(
                "obs must have shape ({p}, rows, {n_obs}) = (members, rows, obs_dim), got {shape:?}"
            )));
        }
        let rows = shape[1];
        let mut out = vec![0.0_f32; p * rows * n_act];
        let mlp = &self.mlp;
        match py.detach(|| guarded(|| mlp.forward(&obs, rows, &mut out))) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(PyValueError::new_err(e.to_string())),
            Err(msg) => {
                return Err(PyRuntimeError::new_err(format!(
                    "internal error (Rust panic) in ExactMlp.forward(): {msg}"
                )))
            }
        }
        PyArray1::from_vec(py, out).reshape([p, rows, n_act])
    }

    /// Number of weight sets.
    #[getter]
    fn members(&self) -> usize {
        self.mlp.members()
    }

    /// Observation size.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.mlp.obs_dim()
    }

    /// Output size.
    #[getter]
    fn act_dim(&self) -> usize {
        self.mlp.act_dim()
    }
}
