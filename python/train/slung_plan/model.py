"""The equations of motion of slung's system in CasADi: a second implementation of
crates/dynamics (reference.md §1), for planning.

n quadrotors carry one rigid payload on n rigid, massless links (Lee, Sreenath, Kumar 2013).

Units and frames. SI throughout (m, s, kg, N, rad). World frame with e3 = [0, 0, 1] **up**;
gravity is -g e3. Rotations map body to world; Hamilton quaternions stored [w, x, y, z];
angular velocities of the payload and of the quads are in their body frames, those of the
links in the world frame. q_i is the unit vector from quad i toward the payload (≈ -e3 at
hover); rho_i the attachment point of link i [m, payload frame]; quad i sits at
x_i = x0 + R0 rho_i - l_i q_i.

State: the flat layout of `slung_dynamics::StateLayout` (13 + 13 n values)::

    payload  [0:13)              x0 (3), v0 (3), R0 quaternion (4), Omega0 [body] (3)
    link i   [13+6i : 19+6i)     q_i (3), omega_i [world] (3), q_i · omega_i = 0
    quad i   [13+6n+7i : +7)     R_i quaternion (4), Omega_i [body] (3)

Input: the wrench per quad, 4 n values [f_i, Mx, My, Mz]: thrust [N] along the quad's body z,
moment [N m, quad body]. `wrench_from_motors` maps the per-motor thrusts of the X mixer onto it.

Equations, with y = x0dd + g e3 and B_i = u_i∥ - m_i l_i |omega_i|² q_i
- m_i q_i q_iᵀ R0 hat(Omega0)² rho_i, u_i = f_i R_i e3 (the 6×6 block is solved for y and
Omega0dot, then the link and quad rows follow explicitly)::

    M_q y - Σ m_i q_i q_iᵀ R0 hat(rho_i) Omega0dot = Σ B_i,      M_q = m0 I + Σ m_i q_i q_iᵀ
    (J0 - Σ m_i hat(rho_i) R0ᵀ q_i q_iᵀ R0 hat(rho_i)) Omega0dot
        + Σ m_i hat(rho_i) R0ᵀ q_i q_iᵀ y + Omega0 × J0 Omega0 = Σ hat(rho_i) R0ᵀ B_i
    omega_i_dot = hat(q_i) (a_i / l_i - u_i / (m_i l_i)),
        a_i = y - R0 hat(rho_i) Omega0dot + R0 hat(Omega0)² rho_i
    J_i Omega_i_dot + Omega_i × J_i Omega_i = M_i
    T_i = m_i q_iᵀ a_i + m_i l_i |omega_i|² - q_iᵀ u_i      (link tension [N], positive = taut)

The functions accept CasADi SX or MX (or numpy, through DM) expressions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

PAYLOAD_BLOCK = 13
LINK_BLOCK = 6
QUAD_BLOCK = 7


@dataclass(frozen=True)
class QuadParams:
    """One quadrotor and its link."""

    mass: float  # m_i [kg]
    inertia: np.ndarray  # J_i, 3×3 [kg m², quad body]
    link_length: float  # l_i [m]
    attachment: np.ndarray  # rho_i (3,) [m, payload frame]


@dataclass(frozen=True)
class SystemParams:
    """A system's parameters (the dict of `slung.Dynamics.params`, as numpy values)."""

    gravity: float  # g [m/s²]
    payload_mass: float  # m0 [kg]
    payload_inertia: np.ndarray  # J0, 3×3 [kg m², payload frame]
    quads: tuple[QuadParams, ...]
    mixer_d: float  # arm_length / √2 [m]
    torque_coefficient: float  # kappa [m]
    max_motor_thrust: float  # per motor [N]
    max_body_rate: np.ndarray  # (3,) [rad/s, body x, y, z]

    @classmethod
    def from_dict(cls, params: Mapping[str, Any]) -> SystemParams:
        """From `slung.Dynamics(...).params`."""
        quads = tuple(
            QuadParams(
                mass=float(q["mass"]),
                inertia=np.array(q["inertia"], dtype=float),
                link_length=float(q["link_length"]),
                attachment=np.array(q["attachment"], dtype=float),
            )
            for q in params["quads"]
        )
        return cls(
            gravity=float(params["gravity"]),
            payload_mass=float(params["payload_mass"]),
            payload_inertia=np.array(params["payload_inertia"], dtype=float),
            quads=quads,
            mixer_d=float(params["mixer_d"]),
            torque_coefficient=float(params["torque_coefficient"]),
            max_motor_thrust=float(params["max_motor_thrust"]),
            max_body_rate=np.array(params["max_body_rate"], dtype=float),
        )

    @property
    def n(self) -> int:
        """Number of quadrotors."""
        return len(self.quads)

    @property
    def state_dim(self) -> int:
        """13 + 13 n."""
        return PAYLOAD_BLOCK + (LINK_BLOCK + QUAD_BLOCK) * self.n

    @property
    def total_mass(self) -> float:
        """m0 + Σ m_i [kg]."""
        return self.payload_mass + sum(q.mass for q in self.quads)


def link_offset(i: int) -> int:
    """Offset of link i's block [q_i, omega_i] in the flat state."""
    return PAYLOAD_BLOCK + LINK_BLOCK * i


def quad_offset(n: int, i: int) -> int:
    """Offset of quad i's block [R_i quaternion, Omega_i] in the flat state."""
    return PAYLOAD_BLOCK + LINK_BLOCK * n + QUAD_BLOCK * i


def hat(v: Any) -> Any:
    """The skew matrix of a 3-vector: hat(a) b = a × b."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def rotation(q: Any) -> Any:
    """Rotation matrix (body to world) of a unit quaternion [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def thrust_axis(q: Any) -> Any:
    """The body z axis in the world of a quaternion [w, x, y, z]: q ⊗ e3 ⊗ q*, which for a
    unit q is the third column of `rotation(q)`. Written as the rotation of a vector, so that
    off the unit sphere (inside an RK4 step) it scales with |q|² exactly as the Rust model's
    `q * DVec3::Z` does."""
    w, b = q[0], q[1:4]
    e3 = ca.DM([0.0, 0.0, 1.0])
    return (w * w - ca.dot(b, b)) * e3 + 2.0 * b[2] * b + 2.0 * w * ca.cross(b, e3)


def quaternion_rate(q: Any, omega: Any) -> Any:
    """qdot = ½ q ⊗ [0, Omega] for body rates Omega [rad/s, body]."""
    w, v = q[0], q[1:4]
    return 0.5 * ca.vertcat(-ca.dot(v, omega), w * omega + ca.cross(v, omega))


def mixer_matrix(p: SystemParams) -> np.ndarray:
    """The 4×4 matrix A of one quad's X mixer: [f, Mx, My, Mz] = A @ [t0, t1, t2, t3].

    Motors (body x forward, y left): 0 front-right, 1 rear-left, 2 front-left, 3 rear-right,
    at (±d, ±d) with d = arm_length / √2; motors 0 and 1 add +kappa t_k to the yaw moment.
    """
    d, k = p.mixer_d, p.torque_coefficient
    return np.array(
        [
            [1.0, 1.0, 1.0, 1.0],
            [-d, d, d, -d],
            [-d, d, -d, d],
            [k, k, -k, -k],
        ]
    )


def wrench_from_motors(p: SystemParams, motors: Any) -> Any:
    """Per-quad wrenches [f, Mx, My, Mz] (4 n) of per-quad motor thrusts (4 n) [N]."""
    a = ca.DM(mixer_matrix(p))
    return ca.vertcat(*[ca.mtimes(a, motors[4 * i : 4 * i + 4]) for i in range(p.n)])


def quad_positions(p: SystemParams, x: Any) -> list[Any]:
    """Quad positions x_i = x0 + R0 rho_i - l_i q_i [m, world]."""
    r0 = rotation(x[6:10])
    out = []
    for i, qp in enumerate(p.quads):
        q = x[link_offset(i) : link_offset(i) + 3]
        out.append(x[0:3] + ca.mtimes(r0, ca.DM(qp.attachment)) - qp.link_length * q)
    return out


@dataclass
class _Links:
    """Per-link terms of one evaluation."""

    q: list  # q_i
    omega: list  # omega_i
    u: list  # thrust vectors u_i [N, world]
    centripetal: list  # R0 hat(Omega0)² rho_i [m/s²]


def _link_terms(p: SystemParams, x: Any, wrench: Any, r0: Any, w0: Any) -> _Links:
    terms = _Links([], [], [], [])
    for i, qp in enumerate(p.quads):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        terms.q.append(x[lo : lo + 3])
        terms.omega.append(x[lo + 3 : lo + 6])
        terms.u.append(wrench[4 * i] * thrust_axis(x[qo : qo + 4]))
        w0hat = hat(w0)
        terms.centripetal.append(ca.mtimes([r0, w0hat, w0hat, ca.DM(qp.attachment)]))
    return terms


def _payload_accelerations(p: SystemParams, r0: Any, w0: Any, links: _Links) -> tuple[Any, Any]:
    """Solves the 6×6 block for y = x0dd + g e3 and Omega0dot."""
    j0 = ca.DM(p.payload_inertia)
    m_q = p.payload_mass * ca.DM.eye(3)
    a12 = ca.DM.zeros(3, 3)
    a21 = ca.DM.zeros(3, 3)
    a22 = j0
    rhs1 = ca.DM.zeros(3, 1)
    rhs2 = -ca.cross(w0, ca.mtimes(j0, w0))
    for i, qp in enumerate(p.quads):
        q, m, l = links.q[i], qp.mass, qp.link_length
        qq = ca.mtimes(q, q.T)
        rho_hat = hat(ca.DM(qp.attachment))
        b = ca.mtimes(qq, links.u[i]) - m * l * ca.sumsqr(links.omega[i]) * q - m * ca.mtimes(qq, links.centripetal[i])
        m_q = m_q + m * qq
        a12 = a12 - m * ca.mtimes([qq, r0, rho_hat])
        a21 = a21 + m * ca.mtimes([rho_hat, r0.T, qq])
        a22 = a22 - m * ca.mtimes([rho_hat, r0.T, qq, r0, rho_hat])
        rhs1 = rhs1 + b
        rhs2 = rhs2 + ca.mtimes([rho_hat, r0.T, b])
    a = ca.vertcat(ca.horzcat(m_q, a12), ca.horzcat(a21, a22))
    sol = ca.solve(a, ca.vertcat(rhs1, rhs2))
    return sol[0:3], sol[3:6]


def _link_accelerations(p: SystemParams, y: Any, w0dot: Any, r0: Any, links: _Links) -> list[Any]:
    """a_i = y - R0 hat(rho_i) Omega0dot + R0 hat(Omega0)² rho_i: the attachment point's
    acceleration plus g e3 [m/s², world]."""
    return [
        y - ca.mtimes([r0, hat(ca.DM(qp.attachment)), w0dot]) + links.centripetal[i] for i, qp in enumerate(p.quads)
    ]


def evaluate(p: SystemParams, x: Any, wrench: Any) -> tuple[Any, Any]:
    """The state derivative (13 + 13 n, the state's layout) and the link tensions (n) [N] of
    state `x` under the per-quad wrench input `wrench` (4 n)."""
    r0, w0 = rotation(x[6:10]), x[10:13]
    links = _link_terms(p, x, wrench, r0, w0)
    y, w0dot = _payload_accelerations(p, r0, w0, links)
    acc = _link_accelerations(p, y, w0dot, r0, links)
    link_rates, quad_rates, tensions = [], [], []
    for i, qp in enumerate(p.quads):
        q, om, u = links.q[i], links.omega[i], links.u[i]
        m, l = qp.mass, qp.link_length
        link_rates += [ca.cross(om, q), ca.mtimes(hat(q), acc[i] / l - u / (m * l))]
        tensions.append(ca.dot(q, m * acc[i] - u) + m * l * ca.sumsqr(om))
        qo = quad_offset(p.n, i)
        omega = x[qo + 4 : qo + 7]
        moment = wrench[4 * i + 1 : 4 * i + 4]
        j = ca.DM(qp.inertia)
        omega_dot = ca.solve(j, moment - ca.cross(omega, ca.mtimes(j, omega)))
        quad_rates += [quaternion_rate(x[qo : qo + 4], omega), omega_dot]
    payload_rates = [
        x[3:6],
        y - ca.DM([0.0, 0.0, p.gravity]),
        quaternion_rate(x[6:10], w0),
        w0dot,
    ]
    return ca.vertcat(*payload_rates, *link_rates, *quad_rates), ca.vertcat(*tensions)


def project(p: SystemParams, x: Any) -> Any:
    """The state put back on its manifolds as the Rust integrator does after every step
    (`slung_dynamics::project`): unit quaternions, unit link directions, omega_i made
    perpendicular to q_i (after q_i's normalisation)."""
    parts = [x[0:6], _normalized(x[6:10]), x[10:13]]
    links, quads = [], []
    for i in range(p.n):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        q = _normalized(x[lo : lo + 3])
        w = x[lo + 3 : lo + 6]
        links += [q, w - ca.dot(q, w) * q]
        quads += [_normalized(x[qo : qo + 4]), x[qo + 4 : qo + 7]]
    return ca.vertcat(*parts, *links, *quads)


def _normalized(v: Any) -> Any:
    return v / ca.sqrt(ca.sumsqr(v))


def model_function(p: SystemParams, name: str = "slung") -> ca.Function:
    """`f(x[13+13n], wrench[4n]) -> (xdot[13+13n], tension[n])` as an SX CasADi Function."""
    x = ca.SX.sym("x", p.state_dim)
    w = ca.SX.sym("wrench", 4 * p.n)
    xdot, tension = evaluate(p, x, w)
    return ca.Function(name, [x, w], [xdot, tension], ["x", "wrench"], ["xdot", "tension"])


def motor_model_function(p: SystemParams, name: str = "slung_motors") -> ca.Function:
    """`f(x, motors[4n]) -> (xdot, tension)`: the model driven by per-motor thrusts [N]."""
    x = ca.SX.sym("x", p.state_dim)
    t = ca.SX.sym("motors", 4 * p.n)
    xdot, tension = evaluate(p, x, wrench_from_motors(p, t))
    return ca.Function(name, [x, t], [xdot, tension], ["x", "motors"], ["xdot", "tension"])


def params_of(dynamics: Any) -> SystemParams:
    """The parameters of a `slung.Dynamics`."""
    return SystemParams.from_dict(dynamics.params)


__all__: Sequence[str] = (
    "QuadParams",
    "SystemParams",
    "evaluate",
    "hat",
    "link_offset",
    "mixer_matrix",
    "model_function",
    "motor_model_function",
    "params_of",
    "project",
    "quad_offset",
    "quad_positions",
    "quaternion_rate",
    "rotation",
    "thrust_axis",
    "wrench_from_motors",
)
