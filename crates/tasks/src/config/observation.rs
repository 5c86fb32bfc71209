//! `[observation]`: extra observation terms appended after a task's own layout.

use serde::{Deserialize, Serialize};

/// Extra observation terms, appended after the task's own layout in the order of the fields
/// below. All are off by default, so a task without an `[observation]` table observes exactly
/// the seed's layout, and its TOML (and a policy's metadata) does not change.
///
/// ```
/// let t = slung_tasks::Task::from_toml_str(
///     &format!("{}\n[observation]\nprevious_action = true\n", slung_tasks::builtin_toml("race3").unwrap()),
///     "race3 + previous action",
/// ).unwrap();
/// assert_eq!(t.obs_dim(), 60 + 12);
/// let h = slung_tasks::Task::from_toml_str(
///     &format!("{}\n[observation]\nbody_rates = true\n", slung_tasks::builtin_toml("hover3").unwrap()),
///     "hover3 + body rates",
/// ).unwrap();
/// assert_eq!(h.obs_dim(), 48 + 9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Append the action of the previous control step as the env applied it (clipped to
    /// [−1, 1]; per quad `[Ωx, Ωy, Ωz, thrust]`, 4 n values), zeros at an episode's start.
    /// A sampling planner's or a smooth controller's command changes little from step to step,
    /// so this is what a policy needs to imitate one. At most
    /// [`crate::PREVIOUS_ACTION_MAX`]` / 4` quads. Default false.
    #[serde(default)]
    pub previous_action: bool,
    /// Append each quad's body rates Ω_i [rad/s, quad body] (3 n values, quad by quad), after
    /// the previous action when both are on. The hover layout has no rates: with the attitude
    /// alone a policy sees a rate only as a change of R_i from one step to the next, too late to
    /// damp the body-rate loop (the hover policies' 6.5 Hz rocking, policies/README.md).
    /// Default false, and not written into a task's TOML while false.
    #[serde(default, skip_serializing_if = "is_false")]
    pub body_rates: bool,
}

fn is_false(v: &bool) -> bool {
    !*v
}

impl ObservationConfig {
    /// True when every extra term is off (nothing is appended).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}
