//! The race task (seed §2.2.2): fly the payload through the gates of a track, in order, fast.
//!
//! Observation (15 + 15 n, `f32`): the four corners of the next gate's opening relative to the
//! payload [m, world] (4 × 3, corner order of [`crate::track::Gate::corners`]), the payload
//! velocity [m/s, world] (3), then per quad: rotation matrix R_i row-major (9), velocity
//! [m/s, world] (3), link direction q_i (3). With `observe_gates = k > 1` the corners of the
//! k − 1 gates after the next one follow, in passing order, 12 values each (15 + 15 n + 12 (k − 1)
//! in all); the seed's first 15 + 15 n values keep their places.
//!
//! Reward per control step: `progress · (d_prev − d_now)` (distance of the payload to the next
//! gate's centre, or with `progress_to = "opening"` to the nearest point of its opening; across a
//! gate passage the two halves are measured to the old and the new gate, and with
//! `progress_at_passage = "continuous"` the change of target is credited too, so that every lap
//! is worth the same progress whatever the line: see [`crate::config::ProgressAtPassage`]),
//! `+ gate_bonus` per gate, `+ lap_bonus` per lap, `− body_rate_penalty · mean ‖Ω_i‖`, with a
//! `[task.race.reference]` line `− weight · max(0, distance to the line − tube_m)`, and on a
//! crash (ground, walls, gate frame) `−(crash_per_mps · impact speed + crash_base)`. Only the
//! payload's contacts are penalized; quad–quad proximity and quad–gate-frame crossings are
//! counted in [`crate::EpisodeState`] for reports.

use glam::{DQuat, DVec3};
use slung_dynamics::{Model, State, StateRef};

use crate::config::RaceStartConfig;
use crate::terms;
use crate::track::{Crossing, Gate, Track};
use crate::Rng;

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
    let layout = model.layout();
    let r = d.position_m;
    for k in 0..3 {
        state[k] += rng.uniform(-r, r);
    }
    let dv = rng.in_ball(d.velocity_mps);
    for k in 0..3 {
        state[3 + k] += dv[k];
    }
    for i in 0..model.n() {
        let lo = layout.link(i);
        let rot = small_rotation(rng, d.angle_deg);
        let q = rot * DVec3::new(state[lo], state[lo + 1], state[lo + 2]);
        let w = rot * DVec3::new(state[lo + 3], state[lo + 4], state[lo + 5]);
        let q = q.normalize();
        let w = w - q.dot(w) * q;
        state[lo..lo + 3].copy_from_slice(&q.to_array());
        state[lo + 3..lo + 6].copy_from_slice(&w.to_array());
        let qo = layout.quad(i);
        let att = small_rotation(rng, d.angle_deg)
            * DQuat::from_xyzw(state[qo + 1], state[qo + 2], state[qo + 3], state[qo]);
        let att = att.normalize();
        state[qo..qo + 4].copy_from_slice(&[att.w, att.x, att.y, att.z]);
    }
}

/// The nominal start: payload at rest at the start position, quads in the hover configuration
/// (cone `cone_deg` for n > 1), rotated to the start yaw.
pub fn nominal_start(cfg: &RaceStartConfig, track: &Track, model: &Model, out: &mut [f64]) {
    let (st, _) =
        State::symmetric_hover(model, track.spec.start.position, cfg.cone_deg.to_radians());
    out.copy_from_slice(st.as_slice());
    let yaw = DQuat::from_rotation_z(track.spec.start.yaw_deg.to_radians());
    let layout = model.layout();
    for i in 0..model.n() {
        let lo = layout.link(i);
        let q = yaw * DVec3::new(out[lo], out[lo + 1], out[lo + 2]);
        out[lo..lo + 3].copy_from_slice(&q.to_array());
        let qo = layout.quad(i);
        let att =
            (yaw * DQuat::from_xyzw(out[qo + 1], out[qo + 2], out[qo + 3], out[qo])).normalize();
        out[qo..qo + 4].copy_from_slice(&[att.w, att.x, att.y, att.z]);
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
    for k in 0..3 {
        out[k] += offset[k];
        out[3 + k] = demo.velocity[k];
    }
    let layout = model.layout();
    for i in 0..model.n() {
        let lo = layout.link(i);
        let q = (tilt * DVec3::new(out[lo], out[lo + 1], out[lo + 2])).normalize();
        out[lo..lo + 3].copy_from_slice(&q.to_array());
        out[lo + 3..lo + 6].copy_from_slice(&[0.0; 3]);
        let qo = layout.quad(i);
        let att =
            (tilt * DQuat::from_xyzw(out[qo + 1], out[qo + 2], out[qo + 3], out[qo])).normalize();
        out[qo..qo + 4].copy_from_slice(&[att.w, att.x, att.y, att.z]);
        out[qo + 4..qo + 7].copy_from_slice(&[0.0; 3]);
    }
}

/// A [`crate::config::ReferenceConfig`]'s lines prepared for fast distance queries: segments
/// with their inverse squared lengths, grouped in runs of [`ReferenceIndex::CHUNK`] with a
/// bounding sphere each, so a query skips every run that cannot hold a nearer point. Gives
/// the same distance as [`crate::config::ReferenceConfig::distance`] (up to rounding).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceIndex {
    /// Segment start [m, world], direction (end − start) [m], 1 / |direction|² (0 if degenerate).
    segments: Vec<(DVec3, DVec3, f64)>,
    /// Per run of segments: bounding-sphere centre [m, world] and radius [m].
    chunks: Vec<(DVec3, f64)>,
    tube_m: f64,
}

impl ReferenceIndex {
    /// Segments per bounding sphere.
    pub const CHUNK: usize = 16;

    /// Prepares the lines of `rf`.
    pub fn new(rf: &crate::config::ReferenceConfig) -> Self {
        let mut segments = Vec::new();
        for line in &rf.lines {
            for w in line.windows(2) {
                let a = DVec3::from_array(w[0]);
                let d = DVec3::from_array(w[1]) - a;
                let l2 = d.length_squared();
                segments.push((a, d, if l2 > 0.0 { 1.0 / l2 } else { 0.0 }));
            }
        }
        let chunks = segments
            .chunks(Self::CHUNK)
            .map(|run| {
                let (lo, hi) = run.iter().fold(
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                    |(lo, hi), (a, d, _)| (lo.min(*a).min(*a + *d), hi.max(*a).max(*a + *d)),
                );
                let c = 0.5 * (lo + hi);
                (c, 0.5 * (hi - lo).length())
            })
            .collect();
        Self {
            segments,
            chunks,
            tube_m: rf.tube_m,
        }
    }

    /// Distance [m] from `p` [m, world] to the nearest point of the lines.
    pub fn distance(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for (k, (c, r)) in self.chunks.iter().enumerate() {
            let lower = ((p - *c).length() - r).max(0.0);
            if lower * lower >= best {
                continue;
            }
            let end = (k * Self::CHUNK + Self::CHUNK).min(self.segments.len());
            for (a, d, inv) in &self.segments[k * Self::CHUNK..end] {
                let t = ((p - *a).dot(*d) * inv).clamp(0.0, 1.0);
                best = best.min((p - *a - t * *d).length_squared());
            }
        }
        best.sqrt()
    }

    /// Metres beyond the tube: `max(0, distance − tube_m)`.
    pub fn excess(&self, p: DVec3) -> f64 {
        (self.distance(p) - self.tube_m).max(0.0)
    }
}

/// What happened to the payload's path segment with respect to the gates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateEvent {
    /// Nothing.
    None,
    /// The target gate was passed at this fraction of the segment.
    Passed(f64),
    /// A gate frame was hit at this point [m, world].
    Frame(DVec3),
}

/// Checks the segment `a → b` against the target gate (passing) and every gate (frames).
pub fn gate_event(track: &Track, target: usize, a: DVec3, b: DVec3) -> GateEvent {
    gate_event_with_margin(track, target, a, b, 0.0)
}

/// As [`gate_event`] with openings shrunk by `margin` [m] (training safety margin).
pub fn gate_event_with_margin(
    track: &Track,
    target: usize,
    a: DVec3,
    b: DVec3,
    margin: f64,
) -> GateEvent {
    for (k, g) in track.gates.iter().enumerate() {
        match g.crossing_with_margin(a, b, margin) {
            Crossing::Frame(p) => return GateEvent::Frame(p),
            Crossing::Passed(t) if k == target => return GateEvent::Passed(t),
            _ => {}
        }
    }
    GateEvent::None
}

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
