"""Minimum-time laps of a race task with the full model (`slung_plan.model`), by CasADi and
IPOPT: the first lap from the nominal start at rest (`lap = "first"`) or the flying, periodic
lap (`lap = "flying"`).

Discretisation: K gate-to-gate phases (first lap: start → gate 1 → … → gate K; flying lap:
gate 1 → gate 2 → … → gate K → gate 1), each with its own free duration T_k and `intervals`
equal intervals; multiple shooting, each interval integrated by
`rk4_steps` classical RK4 steps with its per-motor thrusts held constant, each step followed by
the projection onto the state's manifolds, exactly as the Rust integrator steps (so the nodes
keep unit quaternions and link directions, and `slung sim` replays an interval).

Decision variables: T (K) [s], the node states X (M + 1 of 13 + 13 n, the Rust flat layout),
the motor thrusts U (M of 4 n) [N] in [0, f_max] (the X mixer of `model.mixer_matrix` makes the
quads' wrenches of them).

Constraints: X_0 = the task's nominal start (at rest, hover formation); continuity
X_{j+1} = RK4(X_j, U_j, T_k / intervals); every quad's body rates within ±max_body_rate at
every node; the payload inside the arena box at every node; at the end of phase k the payload
on gate k's plane, inside its opening shrunk by `margin` on each side, moving forward through
it. Options: `cables` (every link tension ≥ 0) and `max_tension` (every tension ≤ N), both at
every interval's start node with its thrusts, or (`tension_at = "steps"`) at the start of every
RK4 step of every interval. Objective: Σ T_k, plus `smoothing` times the
summed squared changes of the motor thrusts between intervals over f_max² (0 by default).

The flying lap (`periodic_residual`): X_0 is free but the payload is on gate 1's plane, inside
its opening shrunk by `margin`, moving forward; the phases end on gates 2, …, K, and the last
node X_M repeats X_0 in everything a lap repeats: payload position and velocity, every link's
direction q_i and angular velocity omega_i (so X_0's links are unit and omega_i ⟂ q_i), every
quad's attitude as a rotation (the vector part of conj(q_0) ⊗ q_M is zero and |q_0| = 1: the
same rotation, q and −q alike, no other; so its thrust axis R e3 and R e1 repeat) and body
rates. When every attachment is at the payload's centre (rho_i = 0) the payload's own attitude
decouples (it is torque-free and drives nothing); X_0 then holds the start's payload attitude
and rate (identity, at rest), which a lap repeats by itself; otherwise the payload's attitude
(as a rotation) and body rates are periodic too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from slung_plan.model import SystemParams, evaluate, link_offset, project, quad_offset, wrench_from_motors
from slung_plan.warm_start import Guess

#: Where `cables` and `max_tension` hold: at every node (each interval's start, with its
#: thrusts), or at the start of every RK4 step inside each interval too ("steps"; between the
#: nodes a lap bounded at nodes only can still push: docs/plan.md).
TENSION_AT = ("nodes", "steps")


@dataclass(frozen=True)
class Gate:
    """A gate's opening: centre [m, world], axes (3×3, columns x = passing direction, y, z, world
    unit vectors) and half sizes along y and z [m]."""

    centre: np.ndarray
    axes: np.ndarray
    half: np.ndarray


def track_of(dynamics: Any) -> dict:
    """The race track of a `slung.Dynamics` built from a race task (ValueError otherwise)."""
    track = dynamics.track
    if track is None:
        raise ValueError(f"{dynamics.task_name or 'the system'} is not a race task (no track)")
    return track


def gates_of(track: dict) -> list[Gate]:
    """The gates of a `slung.Dynamics(...).track` dict, in passing order."""
    return [Gate(np.array(g["centre"]), np.array(g["axes"]).T, np.array(g["half_size"])) for g in track["gates"]]


LAPS = ("first", "flying")


@dataclass
class Options:
    """Discretisation, constraint and IPOPT settings of a solve."""

    intervals: int = 10  # per gate-to-gate phase
    lap: str = "first"  # "first" (from the nominal start at rest) or "flying" (periodic)
    rk4_steps: int = 4  # per interval
    margin: float = 0.0  # opening shrunk on each side [m]
    cables: bool = False  # link tensions ≥ 0
    max_tension: float | None = None  # link tensions ≤ this [N]
    tension_at: str = "nodes"  # where the tension bounds hold: "nodes" or every RK4 "steps"' start
    clearance: float | None = None  # quads' radius [m] kept inside the openings (`slung_plan.clearance`)
    crossings: tuple = ()  # the crossing intervals it holds the quads and links to
    smoothing: float = 0.0  # weight of squared motor-thrust changes / f_max²
    min_phase: float = 0.05  # shortest phase [s]
    max_iter: int = 1000
    tol: float = 1e-6
    print_level: int = 0
    expand: bool = False  # one SX graph: ~2× faster for n = 1, but race3's needed > 18 GB
    jit: bool = False  # compile the NLP's functions to C with the system's `gcc` first
    print_time: bool = False  # CasADi's per-function timings
    ipopt: dict = field(default_factory=dict)  # extra IPOPT options
    max_turn_rate: float | None = None  # point mass only (`slung_plan.pointmass`) [rad/s]

    def __post_init__(self) -> None:
        if self.lap not in LAPS:
            raise ValueError(f"lap must be one of {LAPS}, got {self.lap!r}")
        if self.intervals < 1:
            raise ValueError(f"intervals must be at least 1, got {self.intervals}")
        if self.tension_at not in TENSION_AT:
            raise ValueError(f"tension_at must be one of {TENSION_AT}, got {self.tension_at!r}")


def rk4_function(p: SystemParams, steps: int) -> ca.Function:
    """`F(x, motors, dt) -> (x_next, tensions)`: `steps` RK4 steps of dt / steps with the motors
    held, each followed by the projection onto the manifolds: the Rust integrator's
    `Integrator::Rk4.step` (`slung sim` with `dt / steps` replays an interval); `tensions`
    (n × steps) [N] are the link tensions at each step's start state (column 0: at x)."""
    x = ca.SX.sym("x", p.state_dim)
    t = ca.SX.sym("motors", 4 * p.n)
    dt = ca.SX.sym("dt")
    w = wrench_from_motors(p, t)

    def f(y: Any) -> Any:
        return evaluate(p, y, w)[0]

    h = dt / steps
    y = x
    tensions = []
    for _ in range(steps):
        k1, tension = evaluate(p, y, w)
        tensions.append(tension)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = project(p, y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    return ca.Function("rk4", [x, t, dt], [y, ca.horzcat(*tensions)], ["x", "motors", "dt"], ["x_next", "tensions"])


def tension_function(p: SystemParams) -> ca.Function:
    """`G(x, motors) -> (tension[n] [N], payload acceleration[3] [m/s², world])`."""
    x = ca.SX.sym("x", p.state_dim)
    t = ca.SX.sym("motors", 4 * p.n)
    xdot, tension = evaluate(p, x, wrench_from_motors(p, t))
    return ca.Function("tension", [x, t], [tension, xdot[3:6]])


@dataclass
class Problem:
    """The NLP and its bounds; `unpack(w)` splits a solution vector into (T, X, U)."""

    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    shape: tuple[int, int, int, int]  # K, M, nx, nu

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k, m, nx, nu = self.shape
        w = np.asarray(w).ravel()
        t = w[:k]
        x = w[k : k + (m + 1) * nx].reshape(m + 1, nx)
        u = w[k + (m + 1) * nx :].reshape(m, nu)
        return t, x, u

    def pack(self, guess: Guess) -> np.ndarray:
        return np.concatenate([guess.durations, guess.states.ravel(), guess.motors.ravel()])


def _state_bounds(p: SystemParams, track: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per-node state bounds: payload position in the arena, quad body rates, the rest free."""
    lo, hi = np.full(p.state_dim, -np.inf), np.full(p.state_dim, np.inf)
    lo[0:3], hi[0:3] = track["arena_min"], track["arena_max"]
    for i in range(p.n):
        qo = quad_offset(p.n, i)
        lo[qo + 4 : qo + 7], hi[qo + 4 : qo + 7] = -p.max_body_rate, p.max_body_rate
    return lo, hi


def _gate_rows(gate: Gate, x_end: Any, margin: float) -> tuple[list, list, list]:
    """Gate constraints at a phase's end node: on the plane, inside the opening, moving forward."""
    local = ca.mtimes(ca.DM(gate.axes.T), x_end[0:3] - ca.DM(gate.centre))
    forward = ca.dot(ca.DM(gate.axes[:, 0]), x_end[3:6])
    half = gate.half - margin
    g = [local[0], local[1], local[2], forward]
    return g, [0.0, -half[0], -half[1], 0.0], [0.0, half[0], half[1], np.inf]


def quat_rotation_residual(q0: Any, q1: Any) -> Any:
    """The vector part of conj(q0) ⊗ q1 (3): zero exactly when q1 = c q0 for a scalar c, so for
    unit quaternions when both are the same rotation (q1 = ±q0), and for no other pair; its
    Jacobian has rank 3 there (with |q0| = 1 a regular system)."""
    w0, v0, w1, v1 = q0[0], q0[1:4], q1[0], q1[1:4]
    return w0 * v1 - w1 * v0 - ca.cross(v0, v1)


def payload_decouples(p: SystemParams) -> bool:
    """True when every link is attached at the payload's centre (rho_i = 0): the payload's
    attitude and body rates then drive nothing and are torque-free."""
    return all(not np.any(q.attachment) for q in p.quads)


def periodic_residual(p: SystemParams, x0: Any, xm: Any) -> Any:
    """Zero exactly when the state `xm` repeats `x0` as a lap must (see the module's
    docstring): payload position and velocity; per link q_i, omega_i; per quad |R_i q| = 1 at
    x0, the same rotation (q or −q) and body rates; the payload's attitude and rates too
    unless `payload_decouples(p)`."""
    rows = [xm[0:6] - x0[0:6]]
    if not payload_decouples(p):
        rows += [ca.sumsqr(x0[6:10]) - 1.0, quat_rotation_residual(x0[6:10], xm[6:10]), xm[10:13] - x0[10:13]]
    for i in range(p.n):
        lo = link_offset(i)
        rows.append(xm[lo : lo + 6] - x0[lo : lo + 6])
    for i in range(p.n):
        qo = quad_offset(p.n, i)
        rows += [
            ca.sumsqr(x0[qo : qo + 4]) - 1.0,
            quat_rotation_residual(x0[qo : qo + 4], xm[qo : qo + 4]),
            xm[qo + 4 : qo + 7] - x0[qo + 4 : qo + 7],
        ]
    return ca.vertcat(*rows)


def _flying_rows(p: SystemParams, gates: list[Gate], X: Any, n_i: int, margin: float) -> tuple[list, list, list]:
    """The flying lap's gate and seam constraints: gate 1 at X_0, gate j + 1 at the end of
    phase j (j = 1 … K − 1), and X_M repeating X_0 (`periodic_residual`)."""
    g: list[Any] = []
    lbg: list[Any] = []
    ubg: list[Any] = []
    for j, gate in enumerate(gates):
        rows, lo, hi = _gate_rows(gate, X[:, j * n_i], margin)
        g.append(ca.vertcat(*rows))
        lbg.append(lo)
        ubg.append(hi)
    seam = periodic_residual(p, X[:, 0], X[:, -1])
    g.append(seam)
    lbg.append(np.zeros(seam.shape[0]))
    ubg.append(np.zeros(seam.shape[0]))
    return g, lbg, ubg


def _first_node_bounds(p: SystemParams, start: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, k: int, lap: str) -> None:
    """First lap: X_0 is `start`. Flying lap: X_0 is free but, when the payload decouples, its
    attitude and rates are the start's."""
    nx = p.state_dim
    if lap == "first":
        lbx[k : k + nx] = ubx[k : k + nx] = start
    elif payload_decouples(p):
        lbx[k + 6 : k + 13] = ubx[k + 6 : k + 13] = start[6:13]


def build(p: SystemParams, track: dict, start: np.ndarray, opt: Options) -> Problem:
    """The minimum-time NLP of `opt.lap` (see the module's docstring)."""
    gates = gates_of(track)
    if opt.margin >= min(float(g.half.min()) for g in gates):
        raise ValueError(f"margin {opt.margin} m closes the smallest opening")
    k, n_i = len(gates), opt.intervals
    m, nx, nu = k * n_i, p.state_dim, 4 * p.n
    T = ca.MX.sym("T", k)
    X = ca.MX.sym("X", nx, m + 1)
    U = ca.MX.sym("U", nu, m)
    dt = ca.horzcat(*[ca.repmat(T[j] / n_i, 1, n_i) for j in range(k)])
    x_next, step_tensions = rk4_function(p, opt.rk4_steps).map(m)(X[:, :-1], U, dt)
    g: list[Any] = [ca.vec(x_next - X[:, 1:])]
    lbg: list[Any] = [np.zeros(m * nx)]
    ubg: list[Any] = [np.zeros(m * nx)]
    if opt.lap == "flying":
        for acc, new in zip((g, lbg, ubg), _flying_rows(p, gates, X, n_i, opt.margin)):
            acc += new
    else:
        for j, gate in enumerate(gates):
            rows, lo, hi = _gate_rows(gate, X[:, (j + 1) * n_i], opt.margin)
            g.append(ca.vertcat(*rows))
            lbg.append(lo)
            ubg.append(hi)
    if opt.clearance is not None:
        from slung_plan import clearance

        for acc, new in zip((g, lbg, ubg), clearance.rows(p, gates, X, list(opt.crossings), opt.clearance)):
            acc += new
    if opt.cables or opt.max_tension is not None:
        if opt.tension_at == "nodes":
            tension, _ = tension_function(p).map(m)(X[:, :-1], U)
        else:
            tension = step_tensions
        count = tension.numel()
        g.append(ca.vec(tension))
        lbg.append(np.full(count, 0.0 if opt.cables else -np.inf))
        ubg.append(np.full(count, np.inf if opt.max_tension is None else opt.max_tension))
    f = ca.sum1(T)
    if opt.smoothing > 0.0:
        f = f + opt.smoothing * ca.sumsqr(ca.diff(U, 1, 1)) / p.max_motor_thrust**2
    w = ca.vertcat(T, ca.vec(X), ca.vec(U))
    xlo, xhi = _state_bounds(p, track)
    lbx = np.concatenate([np.full(k, opt.min_phase), np.tile(xlo, m + 1), np.zeros(m * nu)])
    ubx = np.concatenate([np.full(k, 60.0), np.tile(xhi, m + 1), np.full(m * nu, p.max_motor_thrust)])
    _first_node_bounds(p, start, lbx, ubx, k, opt.lap)
    nlp = {"x": w, "f": f, "g": ca.vertcat(*g)}
    return Problem(nlp, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), (k, m, nx, nu))


@dataclass
class Solution:
    """A solve's outcome: IPOPT's status and counts, and the planned lap."""

    status: str
    success: bool
    iterations: int
    wall_time_s: float  # setup and iterations [s]
    setup_time_s: float  # of which the solver's setup (derivatives, C compilation) [s]
    max_violation: float  # largest violation of constraints and bounds
    durations: np.ndarray  # (K,) [s]
    states: np.ndarray  # (M + 1, nx)
    motors: np.ndarray  # (M, 4 n) [N]

    @property
    def lap_time_s(self) -> float:
        return float(self.durations.sum())

    def solver_summary(self) -> dict:
        """The result JSON's `solver` object: IPOPT's status and counts, violation, times."""
        return {
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "max_violation": self.max_violation,
            "wall_time_s": self.wall_time_s,
            "setup_time_s": self.setup_time_s,
        }


def violation(prob: Problem, w: np.ndarray, g: np.ndarray) -> float:
    """Largest violation of the constraint and variable bounds at (w, g)."""
    parts = [prob.lbg - g, g - prob.ubg, prob.lbx - w, w - prob.ubx]
    return float(max(0.0, *(np.max(np.nan_to_num(v, nan=np.inf, neginf=0.0)) for v in parts)))


def solve(prob: Problem, guess: Guess, opt: Options) -> Solution:
    """Runs IPOPT (MUMPS, exact Hessian) on `prob` from `guess`. The wall time counts the
    solver's setup (derivatives, and the C compilation with `jit`) and the iterations."""
    ipopt = {"max_iter": opt.max_iter, "tol": opt.tol, "print_level": opt.print_level, **opt.ipopt}
    settings: dict[str, Any] = {"ipopt": ipopt, "print_time": opt.print_time, "expand": opt.expand}
    if opt.jit:
        settings.update(jit=True, compiler="shell", jit_options={"flags": ["-O1"], "compiler": "gcc"})
    begin = time.perf_counter()
    solver = ca.nlpsol("plan", "ipopt", prob.nlp, settings)
    setup = time.perf_counter() - begin
    res = solver(x0=prob.pack(guess), lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg, ubg=prob.ubg)
    wall = time.perf_counter() - begin
    stats = solver.stats()
    w = np.array(res["x"]).ravel()
    t, x, u = prob.unpack(w)
    return Solution(
        status=stats["return_status"],
        success=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        wall_time_s=wall,
        setup_time_s=setup,
        max_violation=violation(prob, w, np.array(res["g"]).ravel()),
        durations=t,
        states=x,
        motors=u,
    )


def manifold_drift(p: SystemParams, states: np.ndarray) -> dict[str, float]:
    """Largest departures from the manifolds over the nodes: quaternion norms, link direction
    norms (the link-length drift over l_i), q_i · omega_i [rad/s]."""
    quat, link, ortho = [np.abs(np.linalg.norm(states[:, 6:10], axis=1) - 1)], [], []
    for i in range(p.n):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        quat.append(np.abs(np.linalg.norm(states[:, qo : qo + 4], axis=1) - 1))
        link.append(np.abs(np.linalg.norm(states[:, lo : lo + 3], axis=1) - 1))
        ortho.append(np.abs(np.sum(states[:, lo : lo + 3] * states[:, lo + 3 : lo + 6], axis=1)))
    return {k: float(np.max(v)) for k, v in (("quaternion", quat), ("link", link), ("q_dot_omega", ortho))}
