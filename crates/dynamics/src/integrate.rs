//! Time integration on the state's manifolds.

use serde::{Deserialize, Serialize};

use crate::derivative::derivative;
use crate::layout::{quat, set_quat, set_v3, v3};
use crate::{Input, Model, Scratch};

/// Fixed-step integrator. After each step quaternions are renormalised, link directions are
/// put back on the unit sphere and link angular velocities made perpendicular to them, so the
/// state stays on its manifolds (`|R| = 1`, `|q_i| = 1`, `q_i·omega_i = 0`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Forward Euler, first order (the seed's integrator).
    Euler,
    /// Classical fourth-order Runge–Kutta.
    #[default]
    Rk4,
}

impl Integrator {
    /// Advances `state` by `dt` [s] with `input` held constant over the step.
    ///
    /// `scratch` must have been made for `model`; `state` must have the model's layout.
    pub fn step(
        self,
        model: &Model,
        state: &mut [f64],
        input: &Input<'_>,
        dt: f64,
        scratch: &mut Scratch,
    ) {
        let mut stages = std::mem::take(&mut scratch.stages);
        match self {
            Integrator::Euler => {
                let k = &mut stages[0];
                derivative(model, state, input, k, scratch);
                for (s, d) in state.iter_mut().zip(k.iter()) {
                    *s += dt * d;
                }
            }
            Integrator::Rk4 => {
                let [k1, k2, k3, k4, tmp] = &mut stages;
                derivative(model, state, input, k1, scratch);
                for j in 0..state.len() {
                    tmp[j] = state[j] + 0.5 * dt * k1[j];
                }
                derivative(model, tmp, input, k2, scratch);
                for j in 0..state.len() {
                    tmp[j] = state[j] + 0.5 * dt * k2[j];
                }
                derivative(model, tmp, input, k3, scratch);
                for j in 0..state.len() {
                    tmp[j] = state[j] + dt * k3[j];
                }
                derivative(model, tmp, input, k4, scratch);
                let h = dt / 6.0;
                for j in 0..state.len() {
                    state[j] += h * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
                }
            }
        }
        scratch.stages = stages;
        project(model, state);
    }
}

/// Puts a state back on its manifolds: unit quaternions, unit link directions, link angular
/// velocities perpendicular to their directions.
pub fn project(model: &Model, state: &mut [f64]) {
    let layout = model.layout();
    set_quat(state, 6, quat(state, 6).normalize());
    for i in 0..layout.n() {
        let lo = layout.link(i);
        let q = v3(state, lo).normalize();
        let w = v3(state, lo + 3);
        set_v3(state, lo, q);
        set_v3(state, lo + 3, w - q.dot(w) * q);
        let qo = layout.quad(i);
        set_quat(state, qo, quat(state, qo).normalize());
    }
}
