//! Quad contacts counted for reports (not penalized): quad crossings of gate frames and
//! quad–quad proximity.

use glam::DVec3;
use slung_dynamics::{Model, StateRef};

use crate::race::{Crossing, Track};

/// Counts quads whose path segment `a_i → b_i` crosses a gate's frame border.
pub fn quad_gate_contacts(track: &Track, a: &[DVec3], b: &[DVec3]) -> u32 {
    a.iter()
        .zip(b)
        .filter(|(a, b)| {
            track
                .gates
                .iter()
                .any(|g| matches!(g.crossing(**a, **b), Crossing::Frame(_)))
        })
        .count() as u32
}

/// True when two quads are closer than `dist` [m].
pub fn quads_too_close(model: &Model, s: &StateRef<'_>, dist: f64) -> bool {
    let n = model.n();
    for i in 0..n {
        let pi = s.quad_position(model, i);
        for j in i + 1..n {
            if (pi - s.quad_position(model, j)).length() < dist {
                return true;
            }
        }
    }
    false
}
