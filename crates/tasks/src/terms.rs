//! Observation and reward terms shared by all tasks (hover, race, …).
//!
//! Each term reads the flat dynamics state through [`StateRef`] and writes `f32` values or
//! returns an `f64` reward contribution, so tasks are compositions of these functions.

use glam::{DVec3, EulerRot};
use slung_dynamics::{Model, StateRef};

use crate::arena::ArenaConfig;

/// Writes `v` as three `f32` at `out[..3]`.
#[inline]
pub fn put3(out: &mut [f32], v: DVec3) {
    out[0] = v.x as f32;
    out[1] = v.y as f32;
    out[2] = v.z as f32;
}

/// Quad i's rotation matrix R_i (body to world), row-major, 9 values.
#[inline]
pub fn put_rotation(out: &mut [f32], s: &StateRef<'_>, i: usize) {
    let r = s.quad_rotation(i);
    for row in 0..3 {
        for col in 0..3 {
            out[3 * row + col] = r.col(col)[row] as f32;
        }
    }
}

/// Per quad: position relative to `origin` [m, world] (3), rotation matrix (9, row-major),
/// velocity [m/s, world] (3) — 15 values per quad, the hover observation's quad block.
pub fn quad_pose_velocity_block(out: &mut [f32], model: &Model, s: &StateRef<'_>, origin: DVec3) {
    for i in 0..model.n() {
        let o = &mut out[15 * i..15 * i + 15];
        put3(&mut o[0..3], s.quad_position(model, i) - origin);
        put_rotation(&mut o[3..12], s, i);
        put3(&mut o[12..15], s.quad_velocity(model, i));
    }
}

/// Per quad: rotation matrix (9, row-major), velocity [m/s, world] (3), link direction q_i (3)
/// — 15 values per quad, the race observation's quad block.
pub fn quad_rotation_velocity_link_block(out: &mut [f32], model: &Model, s: &StateRef<'_>) {
    for i in 0..model.n() {
        let o = &mut out[15 * i..15 * i + 15];
        put_rotation(&mut o[0..9], s, i);
        put3(&mut o[9..12], s.quad_velocity(model, i));
        put3(&mut o[12..15], s.link_direction(i));
    }
}

/// `exp(−‖v‖)`, the seed's shaped reward kernel (1 at zero, → 0 far away).
#[inline]
pub fn exp_norm(v: DVec3) -> f64 {
    (-v.length()).exp()
}

/// Euler angles (roll, pitch, yaw) [rad] of quad i (ZYX convention).
#[inline]
pub fn quad_euler(s: &StateRef<'_>, i: usize) -> DVec3 {
    let (yaw, pitch, roll) = s.quad_attitude(i).to_euler(EulerRot::ZYX);
    DVec3::new(roll, pitch, yaw)
}

/// Mean over quads of `exp(−‖euler_i‖)`.
pub fn quad_attitude_reward(model: &Model, s: &StateRef<'_>) -> f64 {
    (0..model.n())
        .map(|i| exp_norm(quad_euler(s, i)))
        .sum::<f64>()
        / model.n() as f64
}

/// Mean over quads of `exp(−‖Ω_i‖)`.
pub fn quad_rate_reward(model: &Model, s: &StateRef<'_>) -> f64 {
    (0..model.n())
        .map(|i| exp_norm(s.quad_angular_velocity(i)))
        .sum::<f64>()
        / model.n() as f64
}

/// Mean over quads of `exp(−‖a_i − a_i⁻‖)`: how little each quad's command `[Ωx, Ωy, Ωz, f]`
/// (policy units, each clipped to [−1, 1]) changed from the previous control step's `previous`
/// (zeros at an episode's start); 1 when no command changed. `previous` and `action` hold 4 values
/// per quad.
///
/// ```
/// let same = slung_tasks::terms::action_change_reward(&[0.5, 0.0, 0.0, 0.2], &[0.5, 0.0, 0.0, 0.2]);
/// assert_eq!(same, 1.0);
/// // A full swing of one rate command (−1 to 1) on one of two quads.
/// let swing = slung_tasks::terms::action_change_reward(&[0.0; 8], &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
/// assert!((swing - 0.5 * (1.0 + (-1.0f64).exp())).abs() < 1e-12);
/// ```
pub fn action_change_reward(previous: &[f32], action: &[f32]) -> f64 {
    mean_over_quads(action.len() / 4, |i| {
        (-quad_action_change_sq(previous, action, i).sqrt()).exp()
    })
}

/// Mean over quads of `‖a_i − a_i⁻‖²`: the squared change of each quad's command
/// `[Ωx, Ωy, Ωz, f]` (policy units, each clipped to [−1, 1]) from `previous`, the smoothness
/// measure of [`crate::config::PhysicalReward::action_rate_penalty`]; 0 when nothing changed.
///
/// ```
/// let d = slung_tasks::terms::action_change_sq(&[0.0; 8], &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0]);
/// // Quad 0 changed by 0.5 (0.25 squared), quad 1 by 1 (3 clipped to 1).
/// assert!((d - 0.5 * (0.25 + 1.0)).abs() < 1e-12);
/// ```
pub fn action_change_sq(previous: &[f32], action: &[f32]) -> f64 {
    mean_over_quads(action.len() / 4, |i| {
        quad_action_change_sq(previous, action, i)
    })
}

/// `‖a_i − a_i⁻‖²` of quad `i`, the action clipped to [−1, 1].
#[inline]
fn quad_action_change_sq(previous: &[f32], action: &[f32], i: usize) -> f64 {
    (0..4)
        .map(|k| {
            let a = f64::from(action[4 * i + k].clamp(-1.0, 1.0));
            (a - f64::from(previous[4 * i + k])).powi(2)
        })
        .sum()
}

/// Mean of `f(i)` over `n` quads (0 for none).
#[inline]
fn mean_over_quads(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    (0..n).map(f).sum::<f64>() / n.max(1) as f64
}

/// Mean over quads of `exp(−‖v_i‖)`.
pub fn quad_velocity_reward(model: &Model, s: &StateRef<'_>) -> f64 {
    (0..model.n())
        .map(|i| exp_norm(s.quad_velocity(model, i)))
        .sum::<f64>()
        / model.n() as f64
}

/// What the payload hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrashKind {
    /// The ground (`arena.min.z`).
    Ground,
    /// An arena wall or the ceiling.
    Wall,
    /// A gate frame (race tasks).
    Gate,
}

impl CrashKind {
    /// Lower-case name, as written in reports.
    pub fn name(self) -> &'static str {
        match self {
            CrashKind::Ground => "ground",
            CrashKind::Wall => "wall",
            CrashKind::Gate => "gate",
        }
    }
}

/// A payload crash: what, where [m, world], impact speed [m/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crash {
    /// What was hit.
    pub kind: CrashKind,
    /// Payload position at the crash [m, world].
    pub position: DVec3,
    /// Payload speed at the crash [m/s].
    pub impact_speed: f64,
}

/// The payload crash against the arena (ground first, then walls), if any.
pub fn arena_crash(arena: &ArenaConfig, s: &StateRef<'_>) -> Option<Crash> {
    let p = s.payload_position();
    let kind = if p.z <= arena.min[2] {
        CrashKind::Ground
    } else if (0..3).any(|k| p[k] < arena.min[k] || p[k] > arena.max[k]) {
        CrashKind::Wall
    } else {
        return None;
    };
    Some(Crash {
        kind,
        position: p,
        impact_speed: s.payload_velocity().length(),
    })
}

/// Largest payload speed [m/s] or body rate [rad/s] before a state counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1.0e3;

/// True when the state is non-finite or has run away (speeds beyond [`DIVERGENCE_LIMIT`]).
pub fn diverged(model: &Model, s: &StateRef<'_>) -> bool {
    if !s.is_finite() {
        return true;
    }
    if s.payload_velocity().length() > DIVERGENCE_LIMIT
        || s.payload_angular_velocity().length() > DIVERGENCE_LIMIT
    {
        return true;
    }
    (0..model.n()).any(|i| {
        s.quad_angular_velocity(i).length() > DIVERGENCE_LIMIT
            || s.link_angular_velocity(i).length() > DIVERGENCE_LIMIT
    })
}
