//! The hover observation (3 + 15 n, all `f32`): payload position relative to the goal
//! [m, world] (3), then per quad: position relative to the goal [m, world] (3), rotation matrix
//! R_i row-major (9), velocity [m/s, world] (3).

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::hover::HoverConfig;
use crate::terms;

/// Observation length for `n` quadrotors: 3 + 15 n.
pub const fn obs_dim(n: usize) -> usize {
    3 + 15 * n
}

/// Writes the hover observation (`out.len()` = [`obs_dim`]`(n)`).
pub fn observe(cfg: &HoverConfig, model: &Model, s: &StateRef<'_>, out: &mut [f32]) {
    let goal = DVec3::from_array(cfg.goal);
    terms::put3(&mut out[0..3], s.payload_position() - goal);
    terms::quad_pose_velocity_block(&mut out[3..], model, s, goal);
}
