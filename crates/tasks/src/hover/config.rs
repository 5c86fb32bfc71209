//! `[task.hover]`, the hover weights of `[reward]` and the start distributions `[reset.*]`.

use serde::{Deserialize, Serialize};

use crate::arena::ArenaConfig;
use crate::error::finite_nonneg;
use crate::TaskError;

/// Hover task parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoverConfig {
    /// Goal position of the payload [m, world]. Default [0, 0, 5] (the seed's).
    #[serde(default = "d_goal")]
    pub goal: [f64; 3],
}

fn d_goal() -> [f64; 3] {
    [0.0, 0.0, 5.0]
}

impl HoverConfig {
    /// Checks the goal finite and strictly inside `arena`; errors name `{prefix}.goal[k]`.
    pub fn validate(&self, prefix: &str, arena: &ArenaConfig) -> Result<(), TaskError> {
        for k in 0..3 {
            let g = self.goal[k];
            if !(g.is_finite() && g > arena.min[k] && g < arena.max[k]) {
                return Err(TaskError::invalid(
                    format!("{prefix}.goal[{k}]"),
                    format!("{g} is not inside the arena"),
                ));
            }
        }
        Ok(())
    }
}

/// The hover terms of `[reward]`: each shaped term is `weight · exp(−‖x‖)` (seed §2.2.1); quad
/// terms are averaged over quads so the scale does not grow with n; `precision` is the position
/// term again on the scale `precision_scale_m` (`exp(−‖x0 − goal‖ / scale)`, whose slope at the
/// goal is 1/scale per metre), off by default; `action_rate` rewards steady commands
/// ([`crate::terms::action_change_reward`]), off by default. (The crash terms are shared:
/// [`crate::config::CrashReward`].)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoverReward {
    /// Payload position error ‖x0 − goal‖ [m]. Default 1.0.
    pub position: f64,
    /// Payload speed ‖v0‖ [m/s]. Default 0.5.
    pub velocity: f64,
    /// Quad attitude as Euler angles ‖(roll, pitch, yaw)‖ [rad]. Default 0.25.
    pub attitude: f64,
    /// Quad body rates ‖Ω_i‖ [rad/s]. Default 0.1.
    pub body_rate: f64,
    /// Quad velocities ‖v_i‖ [m/s]. Default 0.25.
    pub quad_velocity: f64,
    /// Payload position error on the scale `precision_scale_m`. Default 0 (off; not written
    /// in a resolved task while 0, so tasks without it read as before).
    #[serde(skip_serializing_if = "is_zero")]
    pub precision: f64,
    /// Length scale of the `precision` term [m]. Default 0.1 (not written while default).
    #[serde(skip_serializing_if = "is_default_precision_scale")]
    pub precision_scale_m: f64,
    /// Change of each quad's command from the previous control step, ‖a_i − a_i⁻‖ [1, policy
    /// units]. Default 0 (off; not written in a resolved task while 0). A policy can hold the
    /// payload still while its quads rock at several hertz, which the other terms barely see.
    #[serde(skip_serializing_if = "is_zero")]
    pub action_rate: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_default_precision_scale(v: &f64) -> bool {
    *v == DEFAULT_PRECISION_SCALE_M
}

/// Default of [`HoverReward::precision_scale_m`] [m].
pub const DEFAULT_PRECISION_SCALE_M: f64 = 0.1;

impl Default for HoverReward {
    fn default() -> Self {
        Self {
            position: 1.0,
            velocity: 0.5,
            attitude: 0.25,
            body_rate: 0.1,
            quad_velocity: 0.25,
            precision: 0.0,
            precision_scale_m: DEFAULT_PRECISION_SCALE_M,
            action_rate: 0.0,
        }
    }
}

impl HoverReward {
    /// Names of the keys of `[reward]` this struct reads (refused in other kinds of task), in
    /// the order of [`crate::hover::TERM_NAMES`].
    pub const KEYS: [&'static str; 8] = [
        "position",
        "velocity",
        "attitude",
        "body_rate",
        "quad_velocity",
        "precision",
        "action_rate",
        "precision_scale_m",
    ];

    /// The weights in [`crate::hover::TERM_NAMES`] order.
    pub fn weights(&self) -> [f64; 7] {
        [
            self.position,
            self.velocity,
            self.attitude,
            self.body_rate,
            self.quad_velocity,
            self.precision,
            self.action_rate,
        ]
    }

    /// Checks every weight finite and ≥ 0 and `precision_scale_m` finite and > 0; errors name
    /// `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        for (n, v) in Self::KEYS.iter().zip(self.weights()) {
            finite_nonneg(&format!("{prefix}.{n}"), v)?;
        }
        if !(self.precision_scale_m.is_finite() && self.precision_scale_m > 0.0) {
            return Err(TaskError::invalid(
                format!("{prefix}.precision_scale_m"),
                format!("must be finite and > 0, got {}", self.precision_scale_m),
            ));
        }
        Ok(())
    }
}

/// Distribution of start states around the goal (hover).
///
/// Payload uniformly in a cube of half-width `position_range` around the goal, payload velocity
/// uniform in a ball of radius `max_speed`, each quad's velocity relative to the payload's
/// perpendicular to its link uniform in a ball of `max_speed` (so a quad may move at up to
/// √2 · `max_speed`). Links: for n = 1 within `single_link_tilt_deg` of hanging straight down
/// (uniform tilt, uniform azimuth); for n > 1 in a cone `cone_min_deg`…`cone_max_deg` from
/// vertical at evenly spaced azimuths (random common offset) each perturbed by up to
/// `azimuth_jitter_deg`. Quads tilted up to `quad_tilt_deg` about a random horizontal axis, yaw
/// within `±quad_yaw_deg`, body rates uniform in a ball of `quad_rate` [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// Half-width of the payload position cube around the goal [m]. Default 2.
    pub position_range: f64,
    /// Largest payload speed and relative quad speed [m/s]. Default 0.5.
    pub max_speed: f64,
    /// Largest link tilt from vertical for n = 1 [deg]. Default 20.
    pub single_link_tilt_deg: f64,
    /// Smallest cone angle for n > 1 [deg]. Default 20.
    pub cone_min_deg: f64,
    /// Largest cone angle for n > 1 [deg]. Default 40.
    pub cone_max_deg: f64,
    /// Azimuth perturbation for n > 1 [deg]. Default 10.
    pub azimuth_jitter_deg: f64,
    /// Largest quad tilt [deg]. Default 10.
    pub quad_tilt_deg: f64,
    /// Largest quad yaw [deg]. Default 30.
    pub quad_yaw_deg: f64,
    /// Largest quad body rate [rad/s]. Default 0.5.
    pub quad_rate: f64,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self {
            position_range: 2.0,
            max_speed: 0.5,
            single_link_tilt_deg: 20.0,
            cone_min_deg: 20.0,
            cone_max_deg: 40.0,
            azimuth_jitter_deg: 10.0,
            quad_tilt_deg: 10.0,
            quad_yaw_deg: 30.0,
            quad_rate: 0.5,
        }
    }
}

/// Start distributions for training and for evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ResetConfig {
    /// Used by `ResetMode::Train`.
    pub train: StartConfig,
    /// Used by `ResetMode::Eval` (what `slung eval` reports on).
    pub eval: StartConfig,
}

impl StartConfig {
    /// Checks every value finite and ≥ 0, `cone_min_deg ≤ cone_max_deg < 90` and
    /// `single_link_tilt_deg < 90`; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        let f = |n: &str| format!("{prefix}.{n}");
        finite_nonneg(&f("position_range"), self.position_range)?;
        finite_nonneg(&f("max_speed"), self.max_speed)?;
        finite_nonneg(&f("single_link_tilt_deg"), self.single_link_tilt_deg)?;
        finite_nonneg(&f("cone_min_deg"), self.cone_min_deg)?;
        finite_nonneg(&f("cone_max_deg"), self.cone_max_deg)?;
        finite_nonneg(&f("azimuth_jitter_deg"), self.azimuth_jitter_deg)?;
        finite_nonneg(&f("quad_tilt_deg"), self.quad_tilt_deg)?;
        finite_nonneg(&f("quad_yaw_deg"), self.quad_yaw_deg)?;
        finite_nonneg(&f("quad_rate"), self.quad_rate)?;
        if self.cone_min_deg > self.cone_max_deg
            || self.cone_max_deg >= 90.0
            || self.single_link_tilt_deg >= 90.0
        {
            return Err(TaskError::invalid(
                f("cone_max_deg"),
                "need cone_min_deg ≤ cone_max_deg < 90 and single_link_tilt_deg < 90",
            ));
        }
        Ok(())
    }
}

impl ResetConfig {
    /// Checks both distributions; errors name `{prefix}.train.field` / `{prefix}.eval.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        self.train.validate(&format!("{prefix}.train"))?;
        self.eval.validate(&format!("{prefix}.eval"))
    }
}

/// Everything a hover task reads besides the shared tables: `[task.hover]`, the hover weights
/// of `[reward]` and `[reset]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverTaskConfig {
    /// `[task.hover]`.
    pub hover: HoverConfig,
    /// The hover weights of `[reward]`.
    pub reward: HoverReward,
    /// `[reset]`.
    pub reset: ResetConfig,
}

impl HoverTaskConfig {
    /// Checks the three parts; `arena` bounds the goal.
    pub fn validate(&self, arena: &ArenaConfig) -> Result<(), TaskError> {
        self.reward.validate("reward")?;
        self.reset.validate("reset")?;
        self.hover.validate("task.hover", arena)
    }
}
