//! Race start states: the nominal start at the track's start pose, starts on a demonstration
//! line, and the random disturbance applied to both.

use glam::{DQuat, DVec3};
use slung_dynamics::{Model, State, StateMut};

use crate::race::{RaceStartConfig, Track};
use crate::Rng;

/// Amplitudes of an initial-state disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbance {
    /// Payload position, uniform in a cube of this half-width [m].
    pub position_m: f64,
    /// Payload velocity, uniform in a ball of this radius [m/s] (quads follow rigidly).
    pub velocity_mps: f64,
    /// Each link direction and quad attitude rotated by up to this angle [deg], random axis.
    pub angle_deg: f64,
}

impl Disturbance {
    /// Component-wise sum.
    pub fn plus(self, o: Disturbance) -> Disturbance {
        Disturbance {
            position_m: self.position_m + o.position_m,
            velocity_mps: self.velocity_mps + o.velocity_mps,
            angle_deg: self.angle_deg + o.angle_deg,
        }
    }
}

fn small_rotation(rng: &mut Rng, max_deg: f64) -> DQuat {
    if max_deg <= 0.0 {
        return DQuat::IDENTITY;
    }
    DQuat::from_axis_angle(rng.on_sphere(), rng.uniform(0.0, max_deg.to_radians()))
}

/// Perturbs a state in place (see [`Disturbance`]); keeps it on its manifolds.
pub fn disturb(model: &Model, d: Disturbance, rng: &mut Rng, state: &mut [f64]) {
    let mut s = StateMut::new(state, model.layout());
    let r = d.position_m;
    let dp = DVec3::new(rng.uniform(-r, r), rng.uniform(-r, r), rng.uniform(-r, r));
    s.set_payload_position(s.view().payload_position() + dp);
    let dv = rng.in_ball(d.velocity_mps);
    s.set_payload_velocity(s.view().payload_velocity() + dv);
    for i in 0..model.n() {
        let rot = small_rotation(rng, d.angle_deg);
        let q = rot * s.view().link_direction(i);
        let w = rot * s.view().link_angular_velocity(i);
        let q = q.normalize();
        let w = w - q.dot(w) * q;
        s.set_link_direction(i, q);
        s.set_link_angular_velocity(i, w);
        let att = small_rotation(rng, d.angle_deg) * s.view().quad_attitude(i);
        s.set_quad_attitude(i, att.normalize());
    }
}

/// The nominal start: payload at rest at the start position, quads in the hover configuration
/// (cone `cone_deg` for n > 1), rotated to the start yaw.
pub fn nominal_start(cfg: &RaceStartConfig, track: &Track, model: &Model, out: &mut [f64]) {
    let (st, _) =
        State::symmetric_hover(model, track.spec.start.position, cfg.cone_deg.to_radians());
    out.copy_from_slice(st.as_slice());
    let yaw = DQuat::from_rotation_z(track.spec.start.yaw_deg.to_radians());
    let mut s = StateMut::new(out, model.layout());
    for i in 0..model.n() {
        let q = yaw * s.view().link_direction(i);
        s.set_link_direction(i, q);
        let att = (yaw * s.view().quad_attitude(i)).normalize();
        s.set_quad_attitude(i, att);
    }
}

/// A demonstration start (reverse curriculum from a reference line, e.g. the point-mass
/// minimum-time lap in the `trajectory` of `python -m slung_train.pointmass --json`): the payload's position
/// and velocity on the line and the direction its thrust points there. Training resets built
/// from it put the system on the line mid-lap, so the policy sees states that its own rollouts
/// may never reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoStart {
    /// Payload position [m, world].
    pub position: DVec3,
    /// Payload velocity [m/s, world].
    pub velocity: DVec3,
    /// Direction of the net thrust [world, unit].
    pub thrust_dir: DVec3,
    /// The gate to pass next (0-based, in passing order).
    pub next_gate: u32,
}

impl DemoStart {
    /// Validates a demonstration start for a track of `gates` gates: finite values, a thrust
    /// direction of non-zero length (normalized here), `next_gate < gates`. `field` names the
    /// start in errors (e.g. `demo[12]`).
    pub fn new(
        position: [f64; 3],
        velocity: [f64; 3],
        thrust_dir: [f64; 3],
        next_gate: u32,
        gates: usize,
        field: &str,
    ) -> Result<Self, crate::TaskError> {
        let all = position.iter().chain(&velocity).chain(&thrust_dir);
        if all.clone().any(|v| !v.is_finite()) {
            return Err(crate::TaskError::invalid(
                field,
                "position, velocity and thrust direction must be finite",
            ));
        }
        let dir = DVec3::from_array(thrust_dir);
        if dir.length() < 1e-9 {
            return Err(crate::TaskError::invalid(
                field,
                "thrust direction must have non-zero length",
            ));
        }
        if next_gate as usize >= gates {
            return Err(crate::TaskError::invalid(
                field,
                format!("next gate {next_gate} is not a gate of a {gates}-gate track (0-based)"),
            ));
        }
        Ok(Self {
            position: DVec3::from_array(position),
            velocity: DVec3::from_array(velocity),
            thrust_dir: dir.normalize(),
            next_gate,
        })
    }
}

/// A demonstration start given as a whole state of the model (e.g. a node of a `slung plan`
/// full-model lap: payload, links and quads exactly as planned), and the gate to pass next.
/// Training resets built from it copy the state, then apply the start disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoState {
    /// The flat state (`13 + 13 n` values, the model's layout; world frame, SI units).
    pub state: Vec<f64>,
    /// The gate to pass next (0-based, in passing order).
    pub next_gate: u32,
}

impl DemoState {
    /// Validates a whole-state demonstration start for `model` and a track of `gates` gates:
    /// the layout's length, finite values, unit quaternions and link directions and link
    /// angular velocities perpendicular to their links (within 1e-6; then made exact by
    /// [`slung_dynamics::project`]), `next_gate < gates`. `field` names the start in errors.
    pub fn new(
        model: &Model,
        state: Vec<f64>,
        next_gate: u32,
        gates: usize,
        field: &str,
    ) -> Result<Self, crate::TaskError> {
        let mut s = slung_dynamics::State::from_flat(model, state)
            .map_err(|e| crate::TaskError::invalid(field, e.to_string()))?;
        let v = s.view();
        let off_unit = |x: f64| (x - 1.0).abs() > 1e-6;
        if off_unit(v.payload_attitude().length()) {
            return Err(crate::TaskError::invalid(
                field,
                "payload attitude is not a unit quaternion",
            ));
        }
        for i in 0..model.n() {
            let q = v.link_direction(i);
            if off_unit(q.length()) || q.dot(v.link_angular_velocity(i)).abs() > 1e-6 {
                return Err(crate::TaskError::invalid(
                    field,
                    format!(
                        "link {i}: direction not unit or angular velocity not perpendicular to it"
                    ),
                ));
            }
            if off_unit(v.quad_attitude(i).length()) {
                return Err(crate::TaskError::invalid(
                    field,
                    format!("quad {i}: attitude is not a unit quaternion"),
                ));
            }
        }
        if next_gate as usize >= gates {
            return Err(crate::TaskError::invalid(
                field,
                format!("next gate {next_gate} is not a gate of a {gates}-gate track (0-based)"),
            ));
        }
        slung_dynamics::project(model, s.as_mut_slice());
        Ok(Self {
            state: s.as_slice().to_vec(),
            next_gate,
        })
    }
}

/// A start on a demonstration line: the nominal start's configuration (links in the hover
/// cone, quads in their hover attitudes, start yaw) moved to the demo's payload position,
/// tilted by the shortest rotation from +z to its thrust direction, and translating rigidly
/// with the demo's payload velocity (links and quads not rotating). The payload attitude stays
/// the nominal one.
pub fn demo_start(
    cfg: &RaceStartConfig,
    track: &Track,
    model: &Model,
    demo: &DemoStart,
    out: &mut [f64],
) {
    nominal_start(cfg, track, model, out);
    let offset = demo.position - DVec3::from_array(track.spec.start.position);
    let tilt = DQuat::from_rotation_arc(DVec3::Z, demo.thrust_dir);
    let mut s = StateMut::new(out, model.layout());
    s.set_payload_position(s.view().payload_position() + offset);
    s.set_payload_velocity(demo.velocity);
    for i in 0..model.n() {
        let q = (tilt * s.view().link_direction(i)).normalize();
        s.set_link_direction(i, q);
        s.set_link_angular_velocity(i, DVec3::ZERO);
        let att = (tilt * s.view().quad_attitude(i)).normalize();
        s.set_quad_attitude(i, att);
        s.set_quad_angular_velocity(i, DVec3::ZERO);
    }
}
