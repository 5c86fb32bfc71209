//! Hover start states: drawn around the goal from a [`StartConfig`].

use glam::{DQuat, DVec3};
use slung_dynamics::{Model, State, StateMut};

use crate::hover::StartConfig;
use crate::Rng;

/// Draws a start state around `centre` [m, world] from `dist` (see [`StartConfig`]).
pub fn sample_start(
    dist: &StartConfig,
    model: &Model,
    centre: DVec3,
    rng: &mut Rng,
    out: &mut [f64],
) {
    let n = model.n();
    let deg = std::f64::consts::PI / 180.0;
    let r = dist.position_range;
    let x0 = centre + DVec3::new(rng.uniform(-r, r), rng.uniform(-r, r), rng.uniform(-r, r));
    let v0 = rng.in_ball(dist.max_speed);
    let hover = State::hover(model, x0.to_array());
    out.copy_from_slice(hover.as_slice());
    let mut s = StateMut::new(out, model.layout());
    s.set_payload_velocity(v0);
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
        s.set_link_direction(i, q);
        s.set_link_angular_velocity(i, w - q.dot(w) * q);
        let yaw = rng.uniform(-dist.quad_yaw_deg * deg, dist.quad_yaw_deg * deg);
        let alpha = rng.uniform(0.0, std::f64::consts::TAU);
        let tilt = rng.uniform(0.0, dist.quad_tilt_deg * deg);
        let att = DQuat::from_axis_angle(DVec3::new(alpha.cos(), alpha.sin(), 0.0), tilt)
            * DQuat::from_rotation_z(yaw);
        s.set_quad_attitude(i, att);
        s.set_quad_angular_velocity(i, rng.in_ball(dist.quad_rate));
    }
}
