//! The physical-flight terms of `[reward]`, shared by every kind of task: penalties on what no
//! real system survives or follows — rigid links pushing, links pulling beyond what a cable or
//! airframe holds, commands that jump from one control step to the next. All are off by
//! default (the seed's rewards have none of them) and then cost nothing at run time.

use serde::{Deserialize, Serialize};

use crate::error::finite_nonneg;
use crate::TaskError;

/// Penalties on unphysical flight, per control step (subtracted from the reward):
///
/// - `link_compression · C`, with `C = mean over the step's substeps of Σ_i max(0, F − T_i)` [N]
///   and `F = link_tension_floor_n` (default 0): the links' compression (a rigid link pushing;
///   a cable cannot), or with `F > 0` their tension below a floor, so that links stay taut with
///   a margin (a slack cable is no longer a rigid link);
/// - `link_tension_excess · E`, with `E = mean over substeps of Σ_i max(0, T_i − link_tension_bound_n)`
///   [N]: tension beyond the bound;
/// - `action_rate_penalty · D`, with `D = mean over quads of ‖a_i − a_i⁻‖²` [1] (policy units,
///   each clipped to [−1, 1]; the first step of an episode is not charged): command jumps
///   ([`crate::terms::action_change_sq`]).
///
/// `T_i` is link i's tension [N] (positive pulls) at the end of each substep under the input
/// held over the step ([`slung_dynamics::link_tensions_into`]).
///
/// ```
/// let t = slung_tasks::Task::from_toml_str(
///     "extends = 'race3'\n[reward]\nlink_compression = 0.01\nlink_tension_bound_n = 90.0\n",
///     "mine",
/// ).unwrap();
/// let p = &t.config().physical;
/// assert_eq!((p.link_compression, p.link_tension_bound_n, p.link_tension_excess), (0.01, 90.0, 0.0));
/// assert!(p.needs_tensions() && !p.is_off());
/// assert!(slung_tasks::Task::builtin("race3").unwrap().config().physical.is_off());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicalReward {
    /// Penalty per N of link compression (summed over links, mean over substeps) per step.
    /// Default 0 (off).
    #[serde(skip_serializing_if = "is_zero")]
    pub link_compression: f64,
    /// Penalty per N of link tension above `link_tension_bound_n` (summed over links, mean over
    /// substeps) per step. Default 0 (off).
    #[serde(skip_serializing_if = "is_zero")]
    pub link_tension_excess: f64,
    /// The tension bound of `link_tension_excess` [N]. Default 100 (3 × one quad's 33.2 N
    /// thrust at the seed's motors).
    #[serde(skip_serializing_if = "is_default_bound")]
    pub link_tension_bound_n: f64,
    /// The floor [N] below which `link_compression` charges tension: 0 (default) charges only
    /// pushing links.
    #[serde(skip_serializing_if = "is_zero")]
    pub link_tension_floor_n: f64,
    /// Penalty per unit of mean-over-quads squared command change ‖a − a⁻‖² per step. Default 0
    /// (off).
    #[serde(skip_serializing_if = "is_zero")]
    pub action_rate_penalty: f64,
}

const DEFAULT_BOUND_N: f64 = 100.0;

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_default_bound(v: &f64) -> bool {
    *v == DEFAULT_BOUND_N
}

impl Default for PhysicalReward {
    fn default() -> Self {
        Self {
            link_compression: 0.0,
            link_tension_excess: 0.0,
            link_tension_bound_n: DEFAULT_BOUND_N,
            link_tension_floor_n: 0.0,
            action_rate_penalty: 0.0,
        }
    }
}

impl PhysicalReward {
    /// Names of the keys of `[reward]` this struct reads.
    pub const KEYS: [&'static str; 5] = [
        "link_compression",
        "link_tension_excess",
        "link_tension_bound_n",
        "link_tension_floor_n",
        "action_rate_penalty",
    ];

    /// Checks every weight and the floor finite and ≥ 0 and the bound finite, > 0 and above
    /// the floor; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        for (n, v) in [
            ("link_compression", self.link_compression),
            ("link_tension_excess", self.link_tension_excess),
            ("link_tension_floor_n", self.link_tension_floor_n),
            ("action_rate_penalty", self.action_rate_penalty),
        ] {
            finite_nonneg(&format!("{prefix}.{n}"), v)?;
        }
        if !(self.link_tension_bound_n.is_finite() && self.link_tension_bound_n > 0.0) {
            return Err(TaskError::invalid(
                format!("{prefix}.link_tension_bound_n"),
                format!("must be finite and > 0, got {}", self.link_tension_bound_n),
            ));
        }
        if self.link_tension_floor_n >= self.link_tension_bound_n {
            return Err(TaskError::invalid(
                format!("{prefix}.link_tension_floor_n"),
                format!(
                    "must be below link_tension_bound_n ({} N), got {}",
                    self.link_tension_bound_n, self.link_tension_floor_n
                ),
            ));
        }
        Ok(())
    }

    /// True when a step must measure the link tensions (a link weight is on).
    pub fn needs_tensions(&self) -> bool {
        self.link_compression > 0.0 || self.link_tension_excess > 0.0
    }

    /// True when every term is off (the task's rewards are the kind's alone).
    pub fn is_off(&self) -> bool {
        !self.needs_tensions() && self.action_rate_penalty == 0.0
    }

    /// The names of the terms that are on, in the order their unweighted sums are logged
    /// (`link_compression` [N], `link_tension_excess` [N], `action_change_sq` [1], each per step).
    pub fn term_names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.link_compression > 0.0 {
            v.push("link_compression");
        }
        if self.link_tension_excess > 0.0 {
            v.push("link_tension_excess");
        }
        if self.action_rate_penalty > 0.0 {
            v.push("action_change_sq");
        }
        v
    }
}

/// What one control step measured for the [`PhysicalReward`] terms, before weighting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhysicalMeasure {
    /// Σ over substeps of Σ_i max(0, floor − T_i) [N].
    pub compression_sum: f64,
    /// Σ over substeps of Σ_i max(0, T_i − bound) [N].
    pub excess_sum: f64,
    /// Substeps measured.
    pub substeps: u32,
    /// Mean over quads of ‖a_i − a_i⁻‖² [1] (0 on an episode's first step).
    pub action_change: f64,
}

impl PhysicalMeasure {
    /// Adds one substep's tensions `t` [N] against `floor` and `bound` [N].
    pub fn add_tensions(&mut self, t: &[f64], floor: f64, bound: f64) {
        for &ti in t {
            self.compression_sum += (floor - ti).max(0.0);
            self.excess_sum += (ti - bound).max(0.0);
        }
        self.substeps += 1;
    }

    /// Mean compression per substep [N] (0 when nothing was measured).
    pub fn compression(&self) -> f64 {
        self.compression_sum / f64::from(self.substeps.max(1))
    }

    /// Mean excess tension per substep [N] (0 when nothing was measured).
    pub fn excess(&self) -> f64 {
        self.excess_sum / f64::from(self.substeps.max(1))
    }
}

impl PhysicalReward {
    /// The step's penalty (positive, subtracted from the reward) for what `m` measured, and the
    /// unweighted values of the terms that are on, in [`PhysicalReward::term_names`] order,
    /// passed to `log(k, value)`.
    ///
    /// ```
    /// use slung_tasks::config::{PhysicalMeasure, PhysicalReward};
    /// let p = PhysicalReward { link_compression: 0.5, ..PhysicalReward::default() };
    /// let mut m = PhysicalMeasure::default();
    /// m.add_tensions(&[-4.0, 20.0], 0.0, 100.0); // one link pushing 4 N
    /// m.add_tensions(&[0.0, 20.0], 0.0, 100.0);
    /// let mut logged = Vec::new();
    /// assert_eq!(p.penalty(&m, |k, v| logged.push((k, v))), 0.5 * 2.0);
    /// assert_eq!(logged, [(0, 2.0)]);
    /// ```
    pub fn penalty(&self, m: &PhysicalMeasure, mut log: impl FnMut(usize, f64)) -> f64 {
        let mut k = 0;
        let mut total = 0.0;
        for (w, v) in [
            (self.link_compression, m.compression()),
            (self.link_tension_excess, m.excess()),
            (self.action_rate_penalty, m.action_change),
        ] {
            if w > 0.0 {
                log(k, v);
                total += w * v;
                k += 1;
            }
        }
        total
    }
}
