//! The hover reward per control step: `w_pos exp(−‖x0 − goal‖) + w_vel exp(−‖v0‖) + w_att
//! mean_i exp(−‖euler_i‖) + w_rate mean_i exp(−‖Ω_i‖) + w_qvel mean_i exp(−‖v_i‖)` (weights:
//! [`HoverReward`]) `+ w_prec exp(−‖x0 − goal‖ / precision_scale_m) + w_act mean_i exp(−‖a_i −
//! a_i⁻‖)` (the change of each quad's command since the previous step); a crash costs the shared
//! crash penalty instead.

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::episode::TermSums;
use crate::hover::{HoverConfig, HoverReward};
use crate::terms;

/// Names of the hover reward terms, in the order of [`reward_terms`].
pub const TERM_NAMES: [&str; 7] = [
    "position",
    "velocity",
    "attitude",
    "body_rate",
    "quad_velocity",
    "precision",
    "action_rate",
];

/// The shaped reward terms (unweighted), in [`TERM_NAMES`] order; `precision_scale_m` [m] is
/// the length scale of `precision` ([`HoverReward::precision_scale_m`]); `action_change` is the
/// step's [`terms::action_change_reward`], the last term.
pub fn reward_terms(
    cfg: &HoverConfig,
    precision_scale_m: f64,
    model: &Model,
    s: &StateRef<'_>,
    action_change: f64,
) -> [f64; 7] {
    let goal = DVec3::from_array(cfg.goal);
    let error = s.payload_position() - goal;
    [
        terms::exp_norm(error),
        terms::exp_norm(s.payload_velocity()),
        terms::quad_attitude_reward(model, s),
        terms::quad_rate_reward(model, s),
        terms::quad_velocity_reward(model, s),
        terms::exp_norm(error / precision_scale_m),
        action_change,
    ]
}

/// The reward of a step that ended in `s` without a crash (`action_change`: the step's
/// [`terms::action_change_reward`]); adds each unweighted term to `sums`.
pub fn reward(
    cfg: &HoverConfig,
    weights: &HoverReward,
    model: &Model,
    s: &StateRef<'_>,
    action_change: f64,
    sums: &mut TermSums,
) -> f64 {
    let t = reward_terms(cfg, weights.precision_scale_m, model, s, action_change);
    let w = weights.weights();
    for (k, v) in t.iter().enumerate() {
        sums.add(k, *v);
    }
    t.iter().zip(&w).map(|(a, b)| a * b).sum()
}
