//! Inputs of all quadrotors for one integration step.

use serde::{Deserialize, Serialize};

use crate::DynamicsError;

/// Which meaning the four numbers per quadrotor of an [`Input`] have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputMode {
    /// `[f_i, Mx, My, Mz]`: thrust [N] along body z and body moment [N m], applied as given.
    Wrench,
    /// `[f_cmd, wx, wy, wz]`: collective thrust command [N] and body-rate command [rad/s],
    /// through the rate controller and the motor limits ([`crate::ActuatorModel`]).
    Rates,
}

/// Inputs of all quadrotors for one step: `4 n` numbers, per quad `[thrust, x, y, z]`,
/// interpreted by `mode`. Held constant over an integration step.
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    /// Meaning of the numbers.
    pub mode: InputMode,
    /// `4 n` values, quad-major.
    pub values: &'a [f64],
}

impl<'a> Input<'a> {
    /// Raw wrench input over `values` (`[f, Mx, My, Mz]` per quad).
    pub fn wrench(values: &'a [f64]) -> Self {
        Self {
            mode: InputMode::Wrench,
            values,
        }
    }
    /// Body-rate input over `values` (`[f_cmd, wx, wy, wz]` per quad).
    pub fn rates(values: &'a [f64]) -> Self {
        Self {
            mode: InputMode::Rates,
            values,
        }
    }
    /// Packs per-quad thrusts [N] and 3-vectors (moments or rates) into the flat layout.
    pub fn pack(thrust: &[f64], vectors: &[[f64; 3]]) -> Vec<f64> {
        thrust
            .iter()
            .zip(vectors)
            .flat_map(|(&f, v)| [f, v[0], v[1], v[2]])
            .collect()
    }
    /// Checks the length against `n` and that all values are finite.
    pub fn validate(&self, n: usize) -> Result<(), DynamicsError> {
        if self.values.len() != 4 * n {
            return Err(DynamicsError::input(
                "values",
                format!(
                    "expected 4·{n} = {} values, got {}",
                    4 * n,
                    self.values.len()
                ),
            ));
        }
        if let Some(k) = self.values.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::input(
                format!("values[{k}]"),
                "must be finite",
            ));
        }
        Ok(())
    }
}
