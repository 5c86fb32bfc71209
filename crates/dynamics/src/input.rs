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
    /// Body-rate input over `values` (`[f_cmd, wx, wy, wz]` per quad: collective thrust [N],
    /// commanded body rates [rad/s, body frame]), tracked by the model's rate controller within
    /// its motor limits.
    ///
    /// ```
    /// use slung_dynamics::{presets, Input, Integrator, Model, Scratch, State};
    /// let model = Model::new(&presets::hover1()).unwrap();
    /// let mut state = State::hover(&model, [0.0, 0.0, 5.0]);
    /// let mut scratch = Scratch::new(&model);
    /// // A yaw-rate command at the hover thrust: the quad turns about its thrust axis.
    /// let values = Input::pack(&model.static_hover_thrusts(), &[[0.0, 0.0, 1.0]]);
    /// for _ in 0..200 {
    ///     Integrator::Rk4.step(&model, state.as_mut_slice(), &Input::rates(&values), 5e-3, &mut scratch);
    /// }
    /// let w = state.view().quad_angular_velocity(0);
    /// assert!((w.z - 1.0).abs() < 0.05 && w.x.abs() < 1e-6, "{w}");
    /// ```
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
