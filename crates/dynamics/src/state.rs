//! Per-env state: a flat `[f64]` in [`StateLayout`] order, with read-only ([`StateRef`]) and
//! mutable ([`StateMut`]) views that name every block, so no other crate indexes raw offsets.

use glam::{DMat3, DQuat, DVec3};

use crate::layout::{quat, set_quat, set_v3, v3};
use crate::{DynamicsError, Model, StateLayout};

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
    pub(crate) data: Vec<f64>,
    pub(crate) layout: StateLayout,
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
    /// Mutable named accessors.
    pub fn view_mut(&mut self) -> StateMut<'_> {
        StateMut {
            s: &mut self.data,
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

/// Mutable accessors over a flat state slice: setters for every block, so code outside this
/// crate writes states without knowing offsets or the `[w, x, y, z]` quaternion order. Setters
/// store exactly what they are given (no normalization, no projection): keeping quaternions
/// unit and `q_i · omega_i = 0` is the caller's job, as [`crate::project`] does after a step.
///
/// ```
/// use glam::{DQuat, DVec3};
/// use slung_dynamics::{presets, Model, State, StateMut};
/// let model = Model::new(&presets::hover3()).unwrap();
/// let mut state = State::hover(&model, [0.0, 0.0, 5.0]);
/// let yaw = DQuat::from_rotation_z(0.3);
/// let mut s = StateMut::new(state.as_mut_slice(), model.layout());
/// s.set_payload_velocity(DVec3::new(1.0, 0.0, 0.0));
/// s.set_quad_attitude(2, yaw);
/// s.set_link_direction(1, -DVec3::X);
/// let v = state.view();
/// assert_eq!(v.payload_velocity(), DVec3::X);
/// assert_eq!(v.quad_attitude(2), yaw);
/// assert_eq!(v.link_direction(1), -DVec3::X);
/// // The other blocks are untouched.
/// assert_eq!(v.quad_attitude(0), DQuat::IDENTITY);
/// assert_eq!(v.payload_position(), DVec3::new(0.0, 0.0, 5.0));
/// ```
#[derive(Debug)]
pub struct StateMut<'a> {
    /// The flat state.
    pub s: &'a mut [f64],
    /// Its layout.
    pub layout: StateLayout,
}

impl<'a> StateMut<'a> {
    /// Wraps a flat slice (length must match the layout; checked in debug builds).
    pub fn new(s: &'a mut [f64], layout: StateLayout) -> Self {
        debug_assert_eq!(s.len(), layout.len());
        Self { s, layout }
    }
    /// The read-only view of the same state.
    pub fn view(&self) -> StateRef<'_> {
        StateRef {
            s: self.s,
            layout: self.layout,
        }
    }
    /// Sets the payload position x0 [m, world].
    pub fn set_payload_position(&mut self, p: DVec3) {
        set_v3(self.s, 0, p);
    }
    /// Sets the payload velocity v0 [m/s, world].
    pub fn set_payload_velocity(&mut self, v: DVec3) {
        set_v3(self.s, 3, v);
    }
    /// Sets the payload attitude R0 (body to world).
    pub fn set_payload_attitude(&mut self, q: DQuat) {
        set_quat(self.s, 6, q);
    }
    /// Sets the payload angular velocity Omega0 [rad/s, payload body].
    pub fn set_payload_angular_velocity(&mut self, w: DVec3) {
        set_v3(self.s, 10, w);
    }
    /// Sets link i's direction q_i (unit, from quad i toward the payload) [world].
    pub fn set_link_direction(&mut self, i: usize, q: DVec3) {
        set_v3(self.s, self.layout.link(i), q);
    }
    /// Sets link i's angular velocity omega_i [rad/s, world] (perpendicular to q_i).
    pub fn set_link_angular_velocity(&mut self, i: usize, w: DVec3) {
        set_v3(self.s, self.layout.link(i) + 3, w);
    }
    /// Sets quad i's attitude R_i (body to world).
    pub fn set_quad_attitude(&mut self, i: usize, q: DQuat) {
        set_quat(self.s, self.layout.quad(i), q);
    }
    /// Sets quad i's body rates Omega_i [rad/s, quad body].
    pub fn set_quad_angular_velocity(&mut self, i: usize, w: DVec3) {
        set_v3(self.s, self.layout.quad(i) + 4, w);
    }
}
