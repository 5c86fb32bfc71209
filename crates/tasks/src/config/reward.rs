//! The crash terms of `[reward]`, shared by every kind of task. The kind's own weights live
//! with the kind ([`crate::hover::HoverReward`], [`crate::race::RaceReward`]); in the TOML all
//! of them are written in the one `[reward]` table.

use serde::{Deserialize, Serialize};

use crate::error::finite_nonneg;
use crate::TaskError;

/// Crash penalty: a payload crash costs `crash_per_mps · impact speed [m/s] + crash_base`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrashReward {
    /// Crash penalty per m/s of payload impact speed. Default 10.
    pub crash_per_mps: f64,
    /// Constant crash penalty. Default 0.
    pub crash_base: f64,
}

impl Default for CrashReward {
    fn default() -> Self {
        Self {
            crash_per_mps: 10.0,
            crash_base: 0.0,
        }
    }
}

impl CrashReward {
    /// Names of the keys of `[reward]` this struct reads.
    pub const KEYS: [&'static str; 2] = ["crash_per_mps", "crash_base"];

    /// Checks both weights finite and ≥ 0; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        finite_nonneg(&format!("{prefix}.crash_per_mps"), self.crash_per_mps)?;
        finite_nonneg(&format!("{prefix}.crash_base"), self.crash_base)
    }

    /// The penalty (a positive number, subtracted from the reward) of a crash at
    /// `impact_speed` [m/s].
    #[inline]
    pub fn penalty(&self, impact_speed: f64) -> f64 {
        self.crash_per_mps * impact_speed + self.crash_base
    }
}
