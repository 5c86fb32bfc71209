//! The race observation (15 + 15 n, `f32`): the four corners of the next gate's opening
//! relative to the payload [m, world] (4 × 3, corner order of [`crate::race::Gate::corners`]),
//! the payload velocity [m/s, world] (3), then per quad: rotation matrix R_i row-major (9),
//! velocity [m/s, world] (3), link direction q_i (3). With `observe_gates = k > 1` the corners
//! of the k − 1 gates after the next one follow, in passing order, 12 values each
//! (15 + 15 n + 12 (k − 1) in all); the seed's first 15 + 15 n values keep their places.

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::race::{Gate, Track};
use crate::terms;

/// Observation length for `n` quadrotors (the seed's layout): 15 + 15 n.
pub const fn obs_dim(n: usize) -> usize {
    15 + 15 * n
}

/// Observation length for `n` quadrotors observing `gates` gates ahead: 15 + 15 n + 12 (gates − 1).
pub const fn obs_dim_gates(n: usize, gates: usize) -> usize {
    obs_dim(n) + 12 * gates.saturating_sub(1)
}

fn put_corners(gate: &Gate, p: DVec3, out: &mut [f32]) {
    for (k, c) in gate.corners().iter().enumerate() {
        terms::put3(&mut out[3 * k..3 * k + 3], *c - p);
    }
}

/// Writes the race observation for the gate `next_gate`, observing `gates` gates ahead
/// (`out.len()` = [`obs_dim_gates`]`(n, gates)`).
pub fn observe(
    track: &Track,
    model: &Model,
    s: &StateRef<'_>,
    next_gate: usize,
    gates: usize,
    out: &mut [f32],
) {
    let p = s.payload_position();
    put_corners(&track.gates[next_gate % track.len()], p, &mut out[..12]);
    terms::put3(&mut out[12..15], s.payload_velocity());
    let quads = obs_dim(model.n());
    terms::quad_rotation_velocity_link_block(&mut out[15..quads], model, s);
    for j in 1..gates {
        let o = quads + 12 * (j - 1);
        put_corners(
            &track.gates[(next_gate + j) % track.len()],
            p,
            &mut out[o..o + 12],
        );
    }
}
