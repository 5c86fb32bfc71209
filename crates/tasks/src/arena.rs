//! The arena: the box the payload must stay in (shared by the task config and race tracks).

use serde::{Deserialize, Serialize};

use crate::TaskError;

/// Axis-aligned arena box [m, world]; the payload leaving it is a crash (walls, ground at `min.z`).
///
/// ```
/// let a = slung_tasks::arena::ArenaConfig::default();
/// assert!(a.contains([0.0, 0.0, 5.0]) && !a.contains([0.0, 0.0, 0.0]));
/// assert!(slung_tasks::arena::ArenaConfig { min: [0.0; 3], max: [1.0, 0.0, 1.0] }
///     .validate("arena").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaConfig {
    /// Lower corner [m]; `min[2]` is the ground height.
    pub min: [f64; 3],
    /// Upper corner [m].
    pub max: [f64; 3],
}

impl ArenaConfig {
    /// Checks finite bounds with `min < max` on every axis; errors name `{prefix}.min[k]`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        for k in 0..3 {
            let (lo, hi) = (self.min[k], self.max[k]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(TaskError::invalid(
                    format!("{prefix}.min[{k}]"),
                    format!("need finite min < max, got {lo} and {hi}"),
                ));
            }
        }
        Ok(())
    }

    /// True when `p` [m] is strictly inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| p[k] > self.min[k] && p[k] < self.max[k])
    }
}

impl Default for ArenaConfig {
    fn default() -> Self {
        Self {
            min: [-10.0, -10.0, 0.0],
            max: [10.0, 10.0, 12.0],
        }
    }
}
