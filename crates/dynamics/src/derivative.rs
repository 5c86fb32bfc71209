//! The equations of motion (reference.md §1, gravity sign corrected for e3 up).
//!
//! With `y = x0dd + g e3`, `c_i = R0 (Omega0 × (Omega0 × rho_i))` and
//! `B_i = q_i (q_i·u_i) − m_i l_i |omega_i|² q_i − m_i q_i (q_i·c_i)`:
//!
//! ```text
//! [ M_q      A12 ] [ y        ]   [ Σ B_i                                   ]
//! [ A12ᵀ     A22 ] [ Omega0dot] = [ Σ rho_i × (R0ᵀ B_i) − Omega0 × J0 Omega0 ]
//! M_q = m0 I + Σ m_i q_i q_iᵀ,  s_i = (R0ᵀ q_i) × rho_i,
//! A12 = −Σ m_i q_i s_iᵀ,        A22 = J0 + Σ m_i s_i s_iᵀ
//! omega_i_dot = (1/l_i) q_i × (y − R0 (rho_i × Omega0dot) + c_i) − q_i × u_i / (m_i l_i)
//! Omega_i_dot = J_i⁻¹ (M_i − Omega_i × J_i Omega_i)
//! ```
//! The 6×6 block is symmetric positive definite and solved by Cholesky; when every
//! attachment is at the payload's centre it decouples into a 3×3 solve and Euler's equation.
//! Cost is linear in n.

use glam::{DMat3, DQuat, DVec3};

use crate::layout::{quat, set_quat, set_v3, v3};
use crate::{Input, InputMode, Model};

/// Per-thread work space: applied wrenches of the last evaluation and integrator stages.
///
/// Create one per thread (or per rayon task) with [`Scratch::new`]; it holds no env state.
#[derive(Debug, Clone)]
pub struct Scratch {
    /// Applied collective thrust of each quad at the last evaluation [N].
    pub thrust: Vec<f64>,
    /// Applied body moment of each quad at the last evaluation [N m, quad body].
    pub moment: Vec<DVec3>,
    pub(crate) u: Vec<DVec3>,
    pub(crate) c: Vec<DVec3>,
    pub(crate) stages: [Vec<f64>; 5],
}

impl Scratch {
    /// Work space sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.n();
        let len = model.layout().len();
        Self {
            thrust: vec![0.0; n],
            moment: vec![DVec3::ZERO; n],
            u: vec![DVec3::ZERO; n],
            c: vec![DVec3::ZERO; n],
            stages: std::array::from_fn(|_| vec![0.0; len]),
        }
    }
}

/// Extra quantities of one evaluation, for analysis and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// Payload acceleration x0dd [m/s², world].
    pub payload_acceleration: DVec3,
    /// Payload angular acceleration Omega0dot [rad/s², payload body].
    pub payload_angular_acceleration: DVec3,
}

#[inline]
fn quat_rate(q: DQuat, omega_body: DVec3) -> DQuat {
    // 0.5 q ⊗ (0, Ω)
    let v = DVec3::new(q.x, q.y, q.z);
    let w = -v.dot(omega_body);
    let xyz = q.w * omega_body + v.cross(omega_body);
    DQuat::from_xyzw(0.5 * xyz.x, 0.5 * xyz.y, 0.5 * xyz.z, 0.5 * w)
}

#[inline]
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Solves `A x = b` for a symmetric positive definite 6×6 `A` (Cholesky, lower triangle used).
#[inline]
fn solve_spd6(a: &mut [[f64; 6]; 6], b: &mut [f64; 6]) {
    for j in 0..6 {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        let d = d.sqrt();
        a[j][j] = d;
        let inv = 1.0 / d;
        for i in j + 1..6 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s * inv;
        }
    }
    for i in 0..6 {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..6).rev() {
        let mut s = b[i];
        for k in i + 1..6 {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
}

/// Evaluates the time derivative of `state` under `input` into `out` (same layout), and leaves
/// the applied wrench of each quad in `scratch.thrust` / `scratch.moment`.
///
/// `state`, `out` must have the model's layout length and `input.values` `4 n` entries (checked
/// in debug builds only: this is the hot path; validate inputs once at the boundary).
pub fn derivative(
    model: &Model,
    state: &[f64],
    input: &Input<'_>,
    out: &mut [f64],
    scratch: &mut Scratch,
) -> Derived {
    let layout = model.layout();
    let n = model.n();
    debug_assert_eq!(state.len(), layout.len());
    debug_assert_eq!(out.len(), layout.len());
    debug_assert_eq!(input.values.len(), 4 * n);
    let g = model.gravity;
    let q0 = quat(state, 6);
    let w0 = v3(state, 10);
    let r0 = DMat3::from_quat(q0);
    let centre = model.attachments_at_centre;

    let mut a11 = DMat3::from_diagonal(DVec3::splat(model.payload_mass));
    let mut sum_b = DVec3::ZERO;
    let mut a12 = DMat3::ZERO;
    let mut a22 = model.payload_inertia;
    let mut rhs2 = -w0.cross(model.payload_inertia * w0);

    for (i, qp) in model.quads.iter().enumerate() {
        let lo = layout.link(i);
        let qo = layout.quad(i);
        let q = v3(state, lo);
        let w = v3(state, lo + 3);
        let qi = quat(state, qo);
        let om = v3(state, qo + 4);
        let iv = &input.values[4 * i..4 * i + 4];
        let (f, m) = match input.mode {
            InputMode::Wrench => (iv[0], DVec3::new(iv[1], iv[2], iv[3])),
            InputMode::Rates => {
                model
                    .actuator
                    .rate_control(&qp.inertia, om, iv[0], DVec3::new(iv[1], iv[2], iv[3]))
            }
        };
        scratch.thrust[i] = f;
        scratch.moment[i] = m;
        let u = f * (qi * DVec3::Z);
        scratch.u[i] = u;
        let ml = qp.mass * qp.link_length;
        let mut b = q * (q.dot(u) - ml * w.length_squared());
        a11 += outer(q * qp.mass, q);
        if !centre {
            let rho = qp.attachment;
            let c = r0 * w0.cross(w0.cross(rho));
            scratch.c[i] = c;
            b -= q * (qp.mass * q.dot(c));
            let s = (r0.transpose() * q).cross(rho);
            a12 -= outer(q * qp.mass, s);
            a22 += outer(s * qp.mass, s);
            rhs2 += rho.cross(r0.transpose() * b);
        }
        sum_b += b;
        // Kinematics of link and quad.
        set_v3(out, lo, w.cross(q));
        set_quat(out, qo, quat_rate(qi, om));
        set_v3(
            out,
            qo + 4,
            qp.inertia_inv * (m - om.cross(qp.inertia * om)),
        );
    }

    let (y, w0dot) = if centre {
        (a11.inverse() * sum_b, model.payload_inertia_inv * rhs2)
    } else {
        let mut a = [[0.0; 6]; 6];
        for r in 0..3 {
            for c in 0..3 {
                a[r][c] = a11.col(c)[r];
                a[r][c + 3] = a12.col(c)[r];
                a[r + 3][c] = a12.col(r)[c];
                a[r + 3][c + 3] = a22.col(c)[r];
            }
        }
        let mut b = [sum_b.x, sum_b.y, sum_b.z, rhs2.x, rhs2.y, rhs2.z];
        solve_spd6(&mut a, &mut b);
        (DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5]))
    };

    for (i, qp) in model.quads.iter().enumerate() {
        let lo = layout.link(i);
        let q = v3(state, lo);
        let mut wv = y;
        if !centre {
            wv += scratch.c[i] - r0 * qp.attachment.cross(w0dot);
        }
        let wdot =
            q.cross(wv) / qp.link_length - q.cross(scratch.u[i]) / (qp.mass * qp.link_length);
        set_v3(out, lo + 3, wdot);
    }

    let a0 = y - g * DVec3::Z;
    set_v3(out, 0, v3(state, 3));
    set_v3(out, 3, a0);
    set_quat(out, 6, quat_rate(q0, w0));
    set_v3(out, 10, w0dot);
    Derived {
        payload_acceleration: a0,
        payload_angular_acceleration: w0dot,
    }
}

/// Link tensions T_i [N] (positive = taut) at `state` under `input`:
/// `T_i = m_i q_iᵀ(y − R0 (rho_i × Omega0dot) + c_i) + m_i l_i |omega_i|² − q_iᵀ u_i`.
/// Allocates its result; [`link_tensions_into`] is the same without allocating.
pub fn link_tensions(
    model: &Model,
    state: &[f64],
    input: &Input<'_>,
    scratch: &mut Scratch,
) -> Vec<f64> {
    let mut out = vec![0.0; model.n()];
    link_tensions_into(model, state, input, scratch, &mut out);
    out
}

/// [`link_tensions`] written into `out` (length n) without allocating: one derivative
/// evaluation, into the last integrator stage of `scratch` (free between steps).
///
/// ```
/// use slung_dynamics::{link_tensions_into, presets, Input, Model, Scratch, State};
/// let model = Model::new(&presets::hover1()).unwrap();
/// let state = State::hover(&model, [0.0, 0.0, 5.0]);
/// let values = Input::pack(&model.static_hover_thrusts(), &[[0.0; 3]]);
/// let mut out = [0.0];
/// link_tensions_into(&model, state.as_slice(), &Input::wrench(&values), &mut Scratch::new(&model), &mut out);
/// // At hover the link holds the payload's weight.
/// assert!((out[0] - model.payload_mass * model.gravity).abs() < 1e-9);
/// ```
pub fn link_tensions_into(
    model: &Model,
    state: &[f64],
    input: &Input<'_>,
    scratch: &mut Scratch,
    out: &mut [f64],
) {
    debug_assert_eq!(out.len(), model.n());
    let mut deriv = std::mem::take(&mut scratch.stages[4]);
    deriv.resize(state.len(), 0.0);
    let d = derivative(model, state, input, &mut deriv, scratch);
    scratch.stages[4] = deriv;
    let y = d.payload_acceleration + model.gravity * DVec3::Z;
    let layout = model.layout();
    let r0 = DMat3::from_quat(quat(state, 6));
    let w0 = v3(state, 10);
    for (i, qp) in model.quads.iter().enumerate() {
        let q = v3(state, layout.link(i));
        let w = v3(state, layout.link(i) + 3);
        let c = r0 * w0.cross(w0.cross(qp.attachment));
        let acc = y - r0 * qp.attachment.cross(d.payload_angular_acceleration) + c;
        out[i] = qp.mass * q.dot(acc) + qp.mass * qp.link_length * w.length_squared()
            - q.dot(scratch.u[i]);
    }
}
