//! Serde form of a state (what a `slung sim` scenario writes), validated into a flat [`State`].

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::layout::{set_quat, set_v3};
use crate::{DynamicsError, Model, State};

/// Serde form of the payload's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadState {
    /// x0 [m, world].
    pub position: [f64; 3],
    /// v0 [m/s, world].
    pub velocity: [f64; 3],
    /// R0 as a unit quaternion `[w, x, y, z]`, body to world.
    pub attitude: [f64; 4],
    /// Omega0 [rad/s, payload body].
    pub angular_velocity: [f64; 3],
}

/// Serde form of a link's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkState {
    /// q_i, unit vector from the quad toward the payload [world].
    pub direction: [f64; 3],
    /// omega_i [rad/s, world], perpendicular to `direction`.
    pub angular_velocity: [f64; 3],
}

/// Serde form of a quad's attitude state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadAttitudeState {
    /// R_i as a unit quaternion `[w, x, y, z]`, body to world.
    pub attitude: [f64; 4],
    /// Omega_i [rad/s, quad body].
    pub angular_velocity: [f64; 3],
}

/// Serde form of a whole state (the `state` object of a `slung sim` scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateSpec {
    /// Payload.
    pub payload: PayloadState,
    /// One per quadrotor, in order.
    pub links: Vec<LinkState>,
    /// One per quadrotor, in order.
    pub quads: Vec<QuadAttitudeState>,
}

/// Tolerance on unit norms (quaternions, link directions) and on `q·omega` when reading states.
pub const UNIT_TOLERANCE: f64 = 1e-6;

fn finite(field: &str, v: &[f64]) -> Result<(), DynamicsError> {
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(DynamicsError::state(
            format!("{field}[{k}]"),
            "must be finite",
        ));
    }
    Ok(())
}

fn unit_quat(field: &str, q: [f64; 4]) -> Result<DQuat, DynamicsError> {
    finite(field, &q)?;
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(DynamicsError::state(
            field,
            format!("quaternion norm {norm} differs from 1 by more than {UNIT_TOLERANCE}"),
        ));
    }
    Ok(DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize())
}

impl StateSpec {
    /// Validates against `model` and converts to a flat [`State`]. Quaternions and link
    /// directions within [`UNIT_TOLERANCE`] of unit norm are normalised, link angular velocities
    /// with `|q·omega|` within the tolerance are projected; anything further off is refused
    /// with an error naming the field.
    pub fn to_state(&self, model: &Model) -> Result<State, DynamicsError> {
        let n = model.n();
        if self.links.len() != n {
            return Err(DynamicsError::state(
                "links",
                format!(
                    "expected {n} links (one per quad), got {}",
                    self.links.len()
                ),
            ));
        }
        if self.quads.len() != n {
            return Err(DynamicsError::state(
                "quads",
                format!("expected {n} quads, got {}", self.quads.len()),
            ));
        }
        let layout = model.layout();
        let mut s = vec![0.0; layout.len()];
        let p = &self.payload;
        finite("payload.position", &p.position)?;
        finite("payload.velocity", &p.velocity)?;
        finite("payload.angular_velocity", &p.angular_velocity)?;
        set_v3(&mut s, 0, DVec3::from_array(p.position));
        set_v3(&mut s, 3, DVec3::from_array(p.velocity));
        set_quat(&mut s, 6, unit_quat("payload.attitude", p.attitude)?);
        set_v3(&mut s, 10, DVec3::from_array(p.angular_velocity));
        for (i, l) in self.links.iter().enumerate() {
            let f = format!("links[{i}].direction");
            finite(&f, &l.direction)?;
            finite(&format!("links[{i}].angular_velocity"), &l.angular_velocity)?;
            let q = DVec3::from_array(l.direction);
            if (q.length() - 1.0).abs() > UNIT_TOLERANCE {
                return Err(DynamicsError::state(
                    f,
                    format!(
                        "norm {} differs from 1 by more than {UNIT_TOLERANCE}",
                        q.length()
                    ),
                ));
            }
            let q = q.normalize();
            let w = DVec3::from_array(l.angular_velocity);
            let along = q.dot(w);
            if along.abs() > UNIT_TOLERANCE * w.length().max(1.0) {
                return Err(DynamicsError::state(
                    format!("links[{i}].angular_velocity"),
                    format!("must be perpendicular to the direction, but q·omega = {along}"),
                ));
            }
            set_v3(&mut s, layout.link(i), q);
            set_v3(&mut s, layout.link(i) + 3, w - along * q);
        }
        for (i, qd) in self.quads.iter().enumerate() {
            finite(
                &format!("quads[{i}].angular_velocity"),
                &qd.angular_velocity,
            )?;
            set_quat(
                &mut s,
                layout.quad(i),
                unit_quat(&format!("quads[{i}].attitude"), qd.attitude)?,
            );
            set_v3(
                &mut s,
                layout.quad(i) + 4,
                DVec3::from_array(qd.angular_velocity),
            );
        }
        Ok(State { data: s, layout })
    }

    /// The serde form of a flat state.
    pub fn from_state(state: &State) -> Self {
        let v = state.view();
        let arr4 = |q: DQuat| [q.w, q.x, q.y, q.z];
        Self {
            payload: PayloadState {
                position: v.payload_position().to_array(),
                velocity: v.payload_velocity().to_array(),
                attitude: arr4(v.payload_attitude()),
                angular_velocity: v.payload_angular_velocity().to_array(),
            },
            links: (0..state.layout.n())
                .map(|i| LinkState {
                    direction: v.link_direction(i).to_array(),
                    angular_velocity: v.link_angular_velocity(i).to_array(),
                })
                .collect(),
            quads: (0..state.layout.n())
                .map(|i| QuadAttitudeState {
                    attitude: arr4(v.quad_attitude(i)),
                    angular_velocity: v.quad_angular_velocity(i).to_array(),
                })
                .collect(),
        }
    }
}
