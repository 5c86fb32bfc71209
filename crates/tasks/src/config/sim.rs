//! `[sim]`: control period, integration and episode length.

use serde::{Deserialize, Serialize};
use slung_dynamics::Integrator;

use crate::TaskError;

/// Simulation timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Policy (control) period [s]. Default 0.02 (50 Hz).
    #[serde(default = "d_control_dt")]
    pub control_dt: f64,
    /// Integration steps per control step; the dynamics step is `control_dt / substeps`.
    /// Default 2 (10 ms RK4 steps).
    #[serde(default = "d_substeps")]
    pub substeps: u32,
    /// Integrator. Default RK4.
    #[serde(default)]
    pub integrator: Integrator,
    /// Episode length [s] (time limit → truncation). Default 8.
    #[serde(default = "d_episode")]
    pub episode_seconds: f64,
    /// Episode length of evaluation episodes [s]; default `episode_seconds`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_episode_seconds: Option<f64>,
}

fn d_control_dt() -> f64 {
    0.02
}
fn d_substeps() -> u32 {
    2
}
fn d_episode() -> f64 {
    8.0
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            control_dt: d_control_dt(),
            substeps: d_substeps(),
            integrator: Integrator::Rk4,
            episode_seconds: d_episode(),
            eval_episode_seconds: None,
        }
    }
}

impl SimConfig {
    /// Checks `control_dt > 0`, `substeps ≥ 1` and episodes at least one control step long;
    /// errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        let f = |n: &str| format!("{prefix}.{n}");
        if !(self.control_dt.is_finite() && self.control_dt > 0.0) {
            return Err(TaskError::invalid(
                f("control_dt"),
                format!("must be > 0, got {}", self.control_dt),
            ));
        }
        if self.substeps == 0 {
            return Err(TaskError::invalid(f("substeps"), "must be ≥ 1"));
        }
        if !(self.episode_seconds.is_finite() && self.episode_seconds >= self.control_dt) {
            return Err(TaskError::invalid(
                f("episode_seconds"),
                format!("must be ≥ control_dt, got {}", self.episode_seconds),
            ));
        }
        if let Some(e) = self.eval_episode_seconds {
            if !(e.is_finite() && e >= self.control_dt) {
                return Err(TaskError::invalid(
                    f("eval_episode_seconds"),
                    format!("must be ≥ control_dt, got {e}"),
                ));
            }
        }
        Ok(())
    }
}
