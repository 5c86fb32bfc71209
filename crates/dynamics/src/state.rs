//! Per-env state: a flat `[f64]` with a fixed layout, plus its serde form and inputs.

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::{DynamicsError, Model};

/// Offsets into the flat state vector of a system with `n` quadrotors.
///
/// ```text
/// payload   [0..13)            x0 [m, world] (3), v0 [m/s, world] (3),
///                              attitude quaternion R0 [w,x,y,z] (4), Omega0 [rad/s, payload body] (3)
/// link i    [13+6i .. 19+6i)   q_i unit direction quad→payload [world] (3),
///                              omega_i [rad/s, world] (3), with q_i · omega_i = 0
/// quad i    [13+6n+7i .. +7)   attitude quaternion R_i [w,x,y,z] (4), Omega_i [rad/s, quad body] (3)
/// ```
/// Total length `13 + 13 n`. The time derivative uses the same layout (quaternion slots hold
/// quaternion derivatives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    n: usize,
}

impl StateLayout {
    /// Length of the payload block.
    pub const PAYLOAD: usize = 13;
    /// Length of one link block.
    pub const LINK: usize = 6;
    /// Length of one quad-attitude block.
    pub const QUAD: usize = 7;

    /// Layout for `n` quadrotors.
    pub const fn new(n: usize) -> Self {
        Self { n }
    }
    /// Number of quadrotors.
    pub const fn n(&self) -> usize {
        self.n
    }
    /// Length of the flat state vector, `13 + 13 n`.
    pub const fn len(&self) -> usize {
        Self::PAYLOAD + (Self::LINK + Self::QUAD) * self.n
    }
    /// Always false (a state has at least the payload block).
    pub const fn is_empty(&self) -> bool {
        false
    }
    /// Offset of link `i`'s block.
    pub const fn link(&self, i: usize) -> usize {
        Self::PAYLOAD + Self::LINK * i
    }
    /// Offset of quad `i`'s attitude block.
    pub const fn quad(&self, i: usize) -> usize {
        Self::PAYLOAD + Self::LINK * self.n + Self::QUAD * i
    }
}

#[inline]
pub(crate) fn v3(s: &[f64], o: usize) -> DVec3 {
    DVec3::new(s[o], s[o + 1], s[o + 2])
}
#[inline]
pub(crate) fn set_v3(s: &mut [f64], o: usize, v: DVec3) {
    s[o] = v.x;
    s[o + 1] = v.y;
    s[o + 2] = v.z;
}
/// Quaternion stored `[w, x, y, z]` at offset `o`.
#[inline]
pub(crate) fn quat(s: &[f64], o: usize) -> DQuat {
    DQuat::from_xyzw(s[o + 1], s[o + 2], s[o + 3], s[o])
}
#[inline]
pub(crate) fn set_quat(s: &mut [f64], o: usize, q: DQuat) {
    s[o] = q.w;
    s[o + 1] = q.x;
    s[o + 2] = q.y;
    s[o + 3] = q.z;
}

/// Read-only accessors over a flat state slice (no allocation).
#[derive(Debug, Clone, Copy)]
pub struct StateRef<'a> {
    /// The flat state.
    pub s: &'a [f64],
    /// Its layout.
    pub layout: StateLayout,
}

/// The state of one env: a flat vector in [`StateLayout`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    data: Vec<f64>,
    layout: StateLayout,
}

impl State {
    /// Wraps a flat vector; its length must be `13 + 13 n`.
    pub fn from_flat(model: &Model, data: Vec<f64>) -> Result<Self, DynamicsError> {
        let layout = model.layout();
        if data.len() != layout.len() {
            return Err(DynamicsError::state(
                "flat",
                format!(
                    "length {} does not match 13 + 13·{} = {}",
                    data.len(),
                    layout.n(),
                    layout.len()
                ),
            ));
        }
        if let Some(k) = data.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::state(format!("flat[{k}]"), "must be finite"));
        }
        Ok(Self { data, layout })
    }

    /// Vertical-stack hover: payload at rest at `position` [m, world], every link hanging
    /// straight down (quad i at `position + l_i e3`, with attachments added), everything level
    /// and at rest. Held by [`Model::static_hover_thrusts`] when all attachments are zero.
    pub fn hover(model: &Model, position: [f64; 3]) -> Self {
        let layout = model.layout();
        let mut s = vec![0.0; layout.len()];
        set_v3(&mut s, 0, DVec3::from_array(position));
        set_quat(&mut s, 6, DQuat::IDENTITY);
        for i in 0..layout.n() {
            set_v3(&mut s, layout.link(i), -DVec3::Z);
            set_quat(&mut s, layout.quad(i), DQuat::IDENTITY);
        }
        Self { data: s, layout }
    }

    /// Symmetric cone hover for attachments at the payload's centre: link i leans
    /// `cone_angle` [rad] from vertical at azimuth `2π i / n` (quad outward), all links share
    /// the payload's weight with equal tension `T = m0 g / (n cos θ)`, and each quad is tilted
    /// so that its thrust balances its weight and the link tension. Returns the state and the
    /// collective thrust of each quad [N] that hold it at equilibrium.
    /// For `n = 1` the cone angle is ignored (the link hangs straight down).
    pub fn symmetric_hover(model: &Model, position: [f64; 3], cone_angle: f64) -> (Self, Vec<f64>) {
        let n = model.n();
        let theta = if n == 1 { 0.0 } else { cone_angle };
        let mut st = Self::hover(model, position);
        let tension = model.payload_mass * model.gravity / (n as f64 * theta.cos());
        let mut thrusts = Vec::with_capacity(n);
        let layout = st.layout;
        for (i, qp) in model.quads.iter().enumerate() {
            let phi = std::f64::consts::TAU * i as f64 / n as f64;
            let q = DVec3::new(
                -theta.sin() * phi.cos(),
                -theta.sin() * phi.sin(),
                -theta.cos(),
            );
            set_v3(&mut st.data, layout.link(i), q);
            let u = qp.mass * model.gravity * DVec3::Z - tension * q;
            let att = DQuat::from_rotation_arc(DVec3::Z, u.normalize());
            set_quat(&mut st.data, layout.quad(i), att);
            thrusts.push(u.length());
        }
        (st, thrusts)
    }

    /// The layout.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }
    /// The flat vector.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
    /// The flat vector, mutable (integrators step it in place).
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
    /// Borrowed accessors.
    pub fn view(&self) -> StateRef<'_> {
        StateRef {
            s: &self.data,
            layout: self.layout,
        }
    }
    /// Payload position x0 [m, world].
    pub fn payload_position(&self) -> DVec3 {
        self.view().payload_position()
    }
}

impl<'a> StateRef<'a> {
    /// Wraps a flat slice (length must match the layout; checked in debug builds).
    pub fn new(s: &'a [f64], layout: StateLayout) -> Self {
        debug_assert_eq!(s.len(), layout.len());
        Self { s, layout }
    }
    /// Payload position x0 [m, world].
    pub fn payload_position(&self) -> DVec3 {
        v3(self.s, 0)
    }
    /// Payload velocity v0 [m/s, world].
    pub fn payload_velocity(&self) -> DVec3 {
        v3(self.s, 3)
    }
    /// Payload attitude R0 (body to world).
    pub fn payload_attitude(&self) -> DQuat {
        quat(self.s, 6)
    }
    /// Payload angular velocity Omega0 [rad/s, payload body].
    pub fn payload_angular_velocity(&self) -> DVec3 {
        v3(self.s, 10)
    }
    /// Link direction q_i (unit, from quad i toward the payload) [world].
    pub fn link_direction(&self, i: usize) -> DVec3 {
        v3(self.s, self.layout.link(i))
    }
    /// Link angular velocity omega_i [rad/s, world].
    pub fn link_angular_velocity(&self, i: usize) -> DVec3 {
        v3(self.s, self.layout.link(i) + 3)
    }
    /// Quad attitude R_i (body to world).
    pub fn quad_attitude(&self, i: usize) -> DQuat {
        quat(self.s, self.layout.quad(i))
    }
    /// Quad body rates Omega_i [rad/s, quad body].
    pub fn quad_angular_velocity(&self, i: usize) -> DVec3 {
        v3(self.s, self.layout.quad(i) + 4)
    }
    /// Quad position `x_i = x0 + R0 rho_i − l_i q_i` [m, world].
    pub fn quad_position(&self, model: &Model, i: usize) -> DVec3 {
        let qp = &model.quads[i];
        self.payload_position() + self.payload_attitude() * qp.attachment
            - qp.link_length * self.link_direction(i)
    }
    /// Quad velocity `v_i = v0 + R0 (Omega0 × rho_i) − l_i (omega_i × q_i)` [m/s, world].
    pub fn quad_velocity(&self, model: &Model, i: usize) -> DVec3 {
        let qp = &model.quads[i];
        self.payload_velocity()
            + self.payload_attitude() * self.payload_angular_velocity().cross(qp.attachment)
            - qp.link_length * self.link_angular_velocity(i).cross(self.link_direction(i))
    }
    /// Total mechanical energy [J]: kinetic (translation and rotation of payload and quads) plus
    /// gravitational potential, zero at z = 0.
    pub fn energy(&self, model: &Model) -> f64 {
        let g = model.gravity;
        let v0 = self.payload_velocity();
        let w0 = self.payload_angular_velocity();
        let mut e = 0.5 * model.payload_mass * v0.length_squared()
            + 0.5 * w0.dot(model.payload_inertia * w0)
            + model.payload_mass * g * self.payload_position().z;
        for (i, qp) in model.quads.iter().enumerate() {
            let v = self.quad_velocity(model, i);
            let w = self.quad_angular_velocity(i);
            e += 0.5 * qp.mass * v.length_squared()
                + 0.5 * w.dot(qp.inertia * w)
                + qp.mass * g * self.quad_position(model, i).z;
        }
        e
    }
    /// Rotation matrix of quad i (body to world).
    pub fn quad_rotation(&self, i: usize) -> DMat3 {
        DMat3::from_quat(self.quad_attitude(i))
    }
    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.s.iter().all(|v| v.is_finite())
    }
}

/// Which meaning the four numbers per quadrotor of an [`Input`] have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputMode {
    /// `[f_i, Mx, My, Mz]`: thrust [N] along body z and body moment [N m], applied as given.
    Wrench,
    /// `[f_cmd, wx, wy, wz]`: collective thrust command [N] and body-rate command [rad/s],
    /// through the rate controller and the motor limits ([`crate::ActuatorModel`]).
    Rates,
}

/// Inputs of all quadrotors for one step: `4 n` numbers, per quad `[thrust, x, y, z]`,
/// interpreted by `mode`. Held constant over an integration step.
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    /// Meaning of the numbers.
    pub mode: InputMode,
    /// `4 n` values, quad-major.
    pub values: &'a [f64],
}

impl<'a> Input<'a> {
    /// Raw wrench input over `values` (`[f, Mx, My, Mz]` per quad).
    pub fn wrench(values: &'a [f64]) -> Self {
        Self {
            mode: InputMode::Wrench,
            values,
        }
    }
    /// Body-rate input over `values` (`[f_cmd, wx, wy, wz]` per quad).
    pub fn rates(values: &'a [f64]) -> Self {
        Self {
            mode: InputMode::Rates,
            values,
        }
    }
    /// Packs per-quad thrusts [N] and 3-vectors (moments or rates) into the flat layout.
    pub fn pack(thrust: &[f64], vectors: &[[f64; 3]]) -> Vec<f64> {
        thrust
            .iter()
            .zip(vectors)
            .flat_map(|(&f, v)| [f, v[0], v[1], v[2]])
            .collect()
    }
    /// Checks the length against `n` and that all values are finite.
    pub fn validate(&self, n: usize) -> Result<(), DynamicsError> {
        if self.values.len() != 4 * n {
            return Err(DynamicsError::input(
                "values",
                format!(
                    "expected 4·{n} = {} values, got {}",
                    4 * n,
                    self.values.len()
                ),
            ));
        }
        if let Some(k) = self.values.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::input(
                format!("values[{k}]"),
                "must be finite",
            ));
        }
        Ok(())
    }
}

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
