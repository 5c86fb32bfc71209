//! `[task.race]` and the race terms of `[reward]`: track, start states, training-start
//! strategies, gate margin, progress measure, gates observed, reference line.

use serde::{Deserialize, Serialize};

use crate::config::NameOr;
use crate::error::finite_nonneg;
use crate::race::{ReferenceConfig, TrackSpec};
use crate::TaskError;

/// The track raced: a built-in name (`"split_s"`, `"circle"`, `"figure8"`), a path to a track
/// TOML file, or an inline track table. [`crate::Task::new`] (through [`crate::resolve_track`]) resolves names and paths into the
/// inline form, so a task's TOML (and an exported policy's metadata) is self-contained.
pub type TrackChoice = NameOr<TrackSpec>;

/// Start states of race episodes: the payload at rest at the track's start, the quads in the
/// hover configuration (links hanging straight down for n = 1; for n > 1 a symmetric cone of
/// `cone_deg`), rotated to the start yaw; then perturbed by up to `position_m` (uniform cube),
/// `velocity_mps` (ball) and `angle_deg` (each link direction and quad attitude, random axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RaceStartConfig {
    /// Cone angle of the hover configuration for n > 1 [deg]. Default 30.
    pub cone_deg: f64,
    /// Position perturbation [m]. Default 0.1.
    pub position_m: f64,
    /// Velocity perturbation [m/s]. Default 0.1.
    pub velocity_mps: f64,
    /// Angle perturbation of links and quads [deg]. Default 3.
    pub angle_deg: f64,
}

impl Default for RaceStartConfig {
    fn default() -> Self {
        Self {
            cone_deg: 30.0,
            position_m: 0.1,
            velocity_mps: 0.1,
            angle_deg: 3.0,
        }
    }
}

/// Distributed initialization (seed §2.2.3): during training, valid states reached along the
/// track are kept per segment (segment k = flying toward gate k); a reset starts from a saved
/// state of the segment where the agent last crashed with probability `1 − start_fraction`, else
/// from the start pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistributedInitConfig {
    /// Switch. Default off.
    pub enabled: bool,
    /// Share of resets from the start pose. Default 0.3.
    pub start_fraction: f64,
    /// States kept per segment (ring buffer). Default 128.
    pub states_per_segment: u32,
    /// Save a state every this many control steps of an env. Default 10.
    pub save_every: u32,
}

impl Default for DistributedInitConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            start_fraction: 0.3,
            states_per_segment: 128,
            save_every: 10,
        }
    }
}

/// Randomization curriculum (seed §2.2.3): at training resets an extra initial-state
/// disturbance of amplitude `level · (position_m, velocity_mps, angle_deg)` is applied, with
/// `level` growing linearly from `initial` to 1 over `ramp_steps` control steps per env.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// Switch. Default off.
    pub enabled: bool,
    /// Level at the start of training, in [0, 1]. Default 0.
    pub initial: f64,
    /// Control steps per env over which the level reaches 1. Default 20000 (≈ 830 PPO
    /// iterations of 24 steps).
    pub ramp_steps: u64,
    /// Full-level position disturbance [m]. Default 1.
    pub position_m: f64,
    /// Full-level velocity disturbance [m/s]. Default 1.5.
    pub velocity_mps: f64,
    /// Full-level angle disturbance [deg]. Default 15.
    pub angle_deg: f64,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            initial: 0.0,
            ramp_steps: 20_000,
            position_m: 1.0,
            velocity_mps: 1.5,
            angle_deg: 15.0,
        }
    }
}

/// Race task parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RaceConfig {
    /// The track.
    pub track: TrackChoice,
    /// Start states.
    #[serde(default)]
    pub start: RaceStartConfig,
    /// Distributed initialization (training only).
    #[serde(default)]
    pub distributed_init: DistributedInitConfig,
    /// Randomization curriculum (training only).
    #[serde(default)]
    pub curriculum: CurriculumConfig,
    /// Quad–quad distance counted as a proximity event [m] (reported, not penalized). Default 0.4.
    #[serde(default = "d_proximity")]
    pub proximity_m: f64,
    /// Training only: gate openings count as this much smaller on every side [m] (crossing the
    /// band is a gate crash), so policies learn to keep clear of the frames. Eval always uses
    /// the real openings. Default 0.
    #[serde(default)]
    pub train_gate_margin_m: f64,
    /// What the progress reward measures the distance to: the next gate's centre (the seed's
    /// reward, default) or the nearest point of its opening.
    #[serde(default)]
    pub progress_to: ProgressTarget,
    /// What a gate passage credits: nothing beyond the distances on either side (the seed's
    /// reward, default), or the change of target, so that a lap is worth the same progress
    /// whatever the line (see [`ProgressAtPassage`]).
    #[serde(default)]
    pub progress_at_passage: ProgressAtPassage,
    /// How many gates ahead the observation shows, 1 to 4: the next gate (the seed's
    /// observation, default) and the gates after it, appended (see [`crate::race::observe`]).
    #[serde(default = "d_observe_gates")]
    pub observe_gates: usize,
    /// A reference line to stay near (off by default; see [`crate::race::ReferenceConfig`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceConfig>,
}

fn d_observe_gates() -> usize {
    1
}

/// The point of the next gate that the race progress reward measures the payload's distance to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProgressTarget {
    /// The centre of the opening (seed §2.2.2). Rewards heading for the centre.
    #[default]
    Centre,
    /// The nearest point of the opening rectangle in the gate plane, shrunk by the training
    /// margin in training episodes. Progress is zero for moving within the opening, so the
    /// reward does not pull the line towards the centre and a policy may cut corners.
    Opening,
}

/// How the race progress reward treats the switch of target when a gate is passed.
///
/// With `Restart` the distance is measured anew to the next gate: the step's progress is
/// `d_k(a) − d_k(x) + d_{k+1}(x) − d_{k+1}(b)` for a passage at `x` between the substep states
/// `a` and `b`. Summed over a lap this is `Σ_k d_{k+1}(x_k)`, the distance from each crossing point
/// to the next gate's target, so a line that crosses each gate far from the next one earns more
/// (for instance the split-S crossed high then low). With `Continuous` the step's progress is
/// `d_k(a) + ℓ_k − d_{k+1}(b)` with the fixed length `ℓ_k = d_{k+1}(c_k)` from gate k's centre
/// `c_k` to the next target: progress is then the difference of the potential
/// `Φ = −d_next(p) − Σ ℓ over the gates left`, every lap is worth `Σ_k ℓ_k` whatever the line, and
/// crossing a gate nearer the next one is credited at the passage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProgressAtPassage {
    /// Measure anew from the crossing point (seed §2.2.2, default).
    #[default]
    Restart,
    /// Credit the change of target against the fixed centre-to-target length: a potential.
    Continuous,
}

fn d_proximity() -> f64 {
    0.4
}

impl RaceStartConfig {
    /// Checks the amplitudes finite and ≥ 0 and `cone_deg < 80`; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        for (n, v) in [
            ("cone_deg", self.cone_deg),
            ("position_m", self.position_m),
            ("velocity_mps", self.velocity_mps),
            ("angle_deg", self.angle_deg),
        ] {
            finite_nonneg(&format!("{prefix}.{n}"), v)?;
        }
        if self.cone_deg >= 80.0 {
            return Err(TaskError::invalid(
                format!("{prefix}.cone_deg"),
                "must be < 80",
            ));
        }
        Ok(())
    }
}

impl DistributedInitConfig {
    /// Checks `start_fraction` in [0, 1] and positive counts; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        if !(0.0..=1.0).contains(&self.start_fraction) {
            return Err(TaskError::invalid(
                format!("{prefix}.start_fraction"),
                "must be in [0, 1]",
            ));
        }
        if self.states_per_segment == 0 || self.save_every == 0 {
            return Err(TaskError::invalid(
                format!("{prefix}.states_per_segment"),
                "states_per_segment and save_every must be ≥ 1",
            ));
        }
        Ok(())
    }
}

impl CurriculumConfig {
    /// Checks `initial` in [0, 1], `ramp_steps ≥ 1` and finite amplitudes ≥ 0; errors name
    /// `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        if !(0.0..=1.0).contains(&self.initial) {
            return Err(TaskError::invalid(
                format!("{prefix}.initial"),
                "must be in [0, 1]",
            ));
        }
        if self.ramp_steps == 0 {
            return Err(TaskError::invalid(
                format!("{prefix}.ramp_steps"),
                "must be ≥ 1",
            ));
        }
        for (n, v) in [
            ("position_m", self.position_m),
            ("velocity_mps", self.velocity_mps),
            ("angle_deg", self.angle_deg),
        ] {
            finite_nonneg(&format!("{prefix}.{n}"), v)?;
        }
        Ok(())
    }
}

impl RaceConfig {
    /// Checks every table and value (the track itself is validated by
    /// [`crate::race::Track::new`]); errors name `{prefix}.field`, e.g. `task.race.observe_gates`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        self.start.validate(&format!("{prefix}.start"))?;
        self.distributed_init
            .validate(&format!("{prefix}.distributed_init"))?;
        self.curriculum.validate(&format!("{prefix}.curriculum"))?;
        finite_nonneg(&format!("{prefix}.proximity_m"), self.proximity_m)?;
        finite_nonneg(
            &format!("{prefix}.train_gate_margin_m"),
            self.train_gate_margin_m,
        )?;
        if !(1..=4).contains(&self.observe_gates) {
            return Err(TaskError::invalid(
                format!("{prefix}.observe_gates"),
                format!("must be 1 to 4, got {}", self.observe_gates),
            ));
        }
        if let Some(rf) = &self.reference {
            rf.validate(&format!("{prefix}.reference"))?;
        }
        Ok(())
    }
}

/// The race terms of `[reward]`: `progress` per metre of gate progress, `gate_bonus` per gate
/// passed, `lap_bonus` per lap, `body_rate_penalty` per (rad/s) of mean quad body rate per
/// step, `gate_safety` per unit of gate-safety violation per step ([`crate::race::safety`]).
/// (The crash and physical-flight terms are shared: [`crate::config::CrashReward`],
/// [`crate::config::PhysicalReward`].)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RaceReward {
    /// Reward per metre of progress toward the next gate (its centre, or its opening: see
    /// [`RaceConfig::progress_to`]). Default 1.
    pub progress: f64,
    /// Bonus per gate passed. Default 0.
    pub gate_bonus: f64,
    /// Bonus per completed lap. Default 10.
    pub lap_bonus: f64,
    /// Penalty per (rad/s) of quad body rate, mean over quads, per step. Default 0.
    pub body_rate_penalty: f64,
    /// Penalty per unit of gate-safety violation (of the gate ahead and the gate passed last)
    /// per step: the payload nearer than `gate_safety_margin_m` to a frame within
    /// `gate_safety_distance_m` of its plane ([`crate::race::safety`]). Default 0 (off).
    #[serde(skip_serializing_if = "is_zero")]
    pub gate_safety: f64,
    /// The margin to the frame the gate-safety term asks for [m]. Default 0.2.
    #[serde(skip_serializing_if = "is_default_safety_margin")]
    pub gate_safety_margin_m: f64,
    /// How far from a gate's plane the gate-safety term reaches [m]. Default 1.
    #[serde(skip_serializing_if = "is_default_safety_distance")]
    pub gate_safety_distance_m: f64,
}

const SAFETY_MARGIN_M: f64 = 0.2;
const SAFETY_DISTANCE_M: f64 = 1.0;

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn is_default_safety_margin(v: &f64) -> bool {
    *v == SAFETY_MARGIN_M
}
fn is_default_safety_distance(v: &f64) -> bool {
    *v == SAFETY_DISTANCE_M
}

impl Default for RaceReward {
    fn default() -> Self {
        Self {
            progress: 1.0,
            gate_bonus: 0.0,
            lap_bonus: 10.0,
            body_rate_penalty: 0.0,
            gate_safety: 0.0,
            gate_safety_margin_m: SAFETY_MARGIN_M,
            gate_safety_distance_m: SAFETY_DISTANCE_M,
        }
    }
}

impl RaceReward {
    /// Names of the keys of `[reward]` this struct reads (refused in other kinds of task).
    pub const KEYS: [&'static str; 7] = [
        "progress",
        "gate_bonus",
        "lap_bonus",
        "body_rate_penalty",
        "gate_safety",
        "gate_safety_margin_m",
        "gate_safety_distance_m",
    ];

    /// Checks every weight finite and ≥ 0 and the gate-safety margin and distance finite and
    /// > 0; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        for (n, v) in [
            ("progress", self.progress),
            ("gate_bonus", self.gate_bonus),
            ("lap_bonus", self.lap_bonus),
            ("body_rate_penalty", self.body_rate_penalty),
            ("gate_safety", self.gate_safety),
        ] {
            finite_nonneg(&format!("{prefix}.{n}"), v)?;
        }
        for (n, v) in [
            ("gate_safety_margin_m", self.gate_safety_margin_m),
            ("gate_safety_distance_m", self.gate_safety_distance_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TaskError::invalid(
                    format!("{prefix}.{n}"),
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Everything a race task reads besides the shared tables: `[task.race]` and the race terms
/// of `[reward]`.
#[derive(Debug, Clone, PartialEq)]
pub struct RaceTaskConfig {
    /// `[task.race]`.
    pub race: RaceConfig,
    /// The race terms of `[reward]`.
    pub reward: RaceReward,
}

impl RaceTaskConfig {
    /// Checks both parts.
    pub fn validate(&self) -> Result<(), TaskError> {
        self.reward.validate("reward")?;
        self.race.validate("task.race")
    }
}
