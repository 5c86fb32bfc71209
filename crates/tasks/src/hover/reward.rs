//! The hover reward per control step: `w_pos exp(−‖x0 − goal‖) + w_vel exp(−‖v0‖) + w_att
//! mean_i exp(−‖euler_i‖) + w_rate mean_i exp(−‖Ω_i‖) + w_qvel mean_i exp(−‖v_i‖)` (weights:
//! [`HoverReward`]); a crash costs the shared crash penalty instead.

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::episode::TermSums;
use crate::hover::{HoverConfig, HoverReward};
use crate::terms;

/// Names of the hover reward terms, in the order of [`reward_terms`].
pub const TERM_NAMES: [&str; 5] = [
    "position",
    "velocity",
    "attitude",
    "body_rate",
    "quad_velocity",
];

/// The shaped reward terms (unweighted), in [`TERM_NAMES`] order.
pub fn reward_terms(cfg: &HoverConfig, model: &Model, s: &StateRef<'_>) -> [f64; 5] {
    let goal = DVec3::from_array(cfg.goal);
    [
        terms::exp_norm(s.payload_position() - goal),
        terms::exp_norm(s.payload_velocity()),
        terms::quad_attitude_reward(model, s),
        terms::quad_rate_reward(model, s),
        terms::quad_velocity_reward(model, s),
    ]
}

/// The reward of a step that ended in `s` without a crash; adds each unweighted term to `sums`.
pub fn reward(
    cfg: &HoverConfig,
    weights: &HoverReward,
    model: &Model,
    s: &StateRef<'_>,
    sums: &mut TermSums,
) -> f64 {
    let t = reward_terms(cfg, model, s);
    let w = weights.weights();
    for (k, v) in t.iter().enumerate() {
        sums.add(k, *v);
    }
    t.iter().zip(&w).map(|(a, b)| a * b).sum()
}
