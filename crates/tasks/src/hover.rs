//! The hover task (seed §2.2.1): bring the payload to a goal and hold it there.
//!
//! Observation (3 + 15 n, all `f32`): payload position relative to the goal [m, world] (3),
//! then per quad: position relative to the goal [m, world] (3), rotation matrix R_i row-major
//! (9), velocity [m/s, world] (3).
//!
//! Reward per control step: `w_pos exp(−‖x0 − goal‖) + w_vel exp(−‖v0‖) + w_att mean_i
//! exp(−‖euler_i‖) + w_rate mean_i exp(−‖Ω_i‖) + w_qvel mean_i exp(−‖v_i‖)`, and on a crash
//! `−(crash_per_mps · impact speed + crash_base)`.

use glam::{DQuat, DVec3};
use slung_dynamics::{Model, State, StateLayout, StateRef};

use crate::config::{HoverConfig, RewardConfig, StartConfig};
use crate::terms;
use crate::Rng;

/// Names of the hover reward terms, in the order of [`reward_terms`].
pub const TERM_NAMES: [&str; 5] = [
    "position",
    "velocity",
    "attitude",
    "body_rate",
    "quad_velocity",
];

/// Observation length for `n` quadrotors: 3 + 15 n.
pub const fn obs_dim(n: usize) -> usize {
    3 + 15 * n
}

/// Writes the hover observation.
pub fn observe(cfg: &HoverConfig, model: &Model, s: &StateRef<'_>, out: &mut [f32]) {
    let goal = DVec3::from_array(cfg.goal);
    terms::put3(&mut out[0..3], s.payload_position() - goal);
    terms::quad_pose_velocity_block(&mut out[3..], model, s, goal);
}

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

/// Weights of [`reward_terms`] from the reward config.
pub fn weights(r: &RewardConfig) -> [f64; 5] {
    [
        r.position,
        r.velocity,
        r.attitude,
        r.body_rate,
        r.quad_velocity,
    ]
}

/// Draws a start state around `centre` [m, world] from `dist` (see [`StartConfig`]).
pub fn sample_start(
    dist: &StartConfig,
    model: &Model,
    centre: DVec3,
    rng: &mut Rng,
    out: &mut [f64],
) {
    let n = model.n();
    let layout: StateLayout = model.layout();
    let deg = std::f64::consts::PI / 180.0;
    let r = dist.position_range;
    let x0 = centre + DVec3::new(rng.uniform(-r, r), rng.uniform(-r, r), rng.uniform(-r, r));
    let v0 = rng.in_ball(dist.max_speed);
    let hover = State::hover(model, x0.to_array());
    out.copy_from_slice(hover.as_slice());
    out[3..6].copy_from_slice(&v0.to_array());
    let phi0 = rng.uniform(0.0, std::f64::consts::TAU);
    for (i, qp) in model.quads.iter().enumerate() {
        let (theta, phi) = if n == 1 {
            (
                rng.uniform(0.0, dist.single_link_tilt_deg * deg),
                rng.uniform(0.0, std::f64::consts::TAU),
            )
        } else {
            let jitter = dist.azimuth_jitter_deg * deg;
            (
                rng.uniform(dist.cone_min_deg * deg, dist.cone_max_deg * deg),
                phi0 + std::f64::consts::TAU * i as f64 / n as f64 + rng.uniform(-jitter, jitter),
            )
        };
        // q points from the quad (above, outward) down to the payload.
        let q = -DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        let v_rel = rng.in_ball(dist.max_speed);
        let w = v_rel.cross(q) / qp.link_length;
        let lo = layout.link(i);
        out[lo..lo + 3].copy_from_slice(&q.to_array());
        out[lo + 3..lo + 6].copy_from_slice(&(w - q.dot(w) * q).to_array());
        let yaw = rng.uniform(-dist.quad_yaw_deg * deg, dist.quad_yaw_deg * deg);
        let alpha = rng.uniform(0.0, std::f64::consts::TAU);
        let tilt = rng.uniform(0.0, dist.quad_tilt_deg * deg);
        let att = DQuat::from_axis_angle(DVec3::new(alpha.cos(), alpha.sin(), 0.0), tilt)
            * DQuat::from_rotation_z(yaw);
        let qo = layout.quad(i);
        out[qo..qo + 4].copy_from_slice(&[att.w, att.x, att.y, att.z]);
        out[qo + 4..qo + 7].copy_from_slice(&rng.in_ball(dist.quad_rate).to_array());
    }
}
