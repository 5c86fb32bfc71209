"""Minimum-time laps of the point mass (as the retired hand-written solver had it,
`experiments/tools/pointmass_lbfgs`), by CasADi and IPOPT on the
same grid and gate constraints as the full model (`slung_plan.ocp`).

The point mass: the task's total mass m = m0 + Σ m_i [kg], the sum of its quads' thrust limits
(n × 4 f_max [N]) as the bound on the norm of its thrust vector, gravity −g e3; world frame,
e3 up, SI units. No attitude, no payload swing, no drag. State per node: position [m] and
velocity [m/s], world (6). Control per interval: the thrust acceleration a [m/s², world] held
constant, |a| ≤ a_max = n 4 f_max / m, integrated exactly (p += v h + ½ (a − g e3) h²,
v += (a − g e3) h).

With `max_turn_rate` W [rad/s] the control is instead the thrust acceleration's magnitude
s ∈ [0, a_max] and its direction d (|d| = 1), and the direction turns by at most W h between
consecutive intervals (h the later interval's length): d_j · d_{j−1} ≥ cos(W h_j), with d_{−1}
= e3 on the first lap (the thrust starts pointing up, as the hand-written solver had it) and
d_{−1} = d_{M−1} on the flying lap (periodic); phases are then at most `intervals` π / W long
so that W h ≤ π. A turn-rate solve starts from the free solve's solution.

Laps: `first`, from the track's start at rest through gates 1 … K; `flying`, periodic from
gate 1 back to gate 1 (node 0 on gate 1's plane, inside its opening, moving forward; the last
node's position and velocity equal node 0's). Every phase ends on its gate's plane inside the
opening shrunk by `margin`, moving forward through it; the position stays in the arena box at
every node. Objective: the lap time.

The JSON's nodes carry only the point mass's position, velocity and thrust (acceleration
[m/s²] and force [N]); `laps` repeats the lap in the format of the hand-written solver's `--json`
(passages, trajectory samples), so the file can warm-start the full model (`--pointmass`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from slung_plan.model import SystemParams
from slung_plan.ocp import Gate, Options, Problem, Solution, _gate_rows, gates_of, solve
from slung_plan.warm_start import Guess, node_times

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PointMass:
    """The point mass of a system: mass [kg], thrust acceleration bound [m/s²], gravity [m/s²]."""

    mass: float
    a_max: float
    gravity: float

    @classmethod
    def of(cls, p: SystemParams, thrust_scale: float = 1.0) -> PointMass:
        """The point mass of system `p`, its thrust bound `thrust_scale` times the quads' sum."""
        return cls(p.total_mass, thrust_scale * 4 * p.n * p.max_motor_thrust / p.total_mass, p.gravity)

    @property
    def thrust_to_weight(self) -> float:
        return self.a_max / self.gravity


def step_function(pm: PointMass) -> ca.Function:
    """`F(x[6], a[3], h) -> x_next`: the exact step of constant thrust acceleration a over h [s]."""
    x, a, h = ca.SX.sym("x", 6), ca.SX.sym("a", 3), ca.SX.sym("h")
    acc = a - ca.DM([0.0, 0.0, pm.gravity])
    nxt = ca.vertcat(x[0:3] + x[3:6] * h + 0.5 * acc * h * h, x[3:6] + acc * h)
    return ca.Function("pm_step", [x, a, h], [nxt], ["x", "a", "h"], ["x_next"])


def thrust_of(U: Any, turn: bool) -> Any:
    """Thrust accelerations (3 × M) of the controls: a itself, or s d with a turn-rate bound."""
    if not turn:
        return U
    return ca.repmat(U[0, :], 3, 1) * U[1:4, :]


def _thrust_rows(pm: PointMass, U: Any, dt: Any, opt: Options) -> tuple[list, list, list]:
    """|a| ≤ a_max (free), or |d| = 1 and d_j · d_{j−1} ≥ cos(W h_j) (turn-rate bound)."""
    m = U.shape[1]
    if opt.max_turn_rate is None:
        return [ca.sum1(U * U).T], [np.full(m, -np.inf)], [np.full(m, pm.a_max**2)]
    d = U[1:4, :]
    prev = ca.DM(UP) if opt.lap == "first" else d[:, -1]
    prev = ca.horzcat(prev, d[:, :-1])
    turn = (ca.sum1(d * prev) - ca.cos(opt.max_turn_rate * dt)).T
    return [ca.sum1(d * d).T, turn], [np.ones(m), np.zeros(m)], [np.ones(m), np.full(m, np.inf)]


def _gate_and_seam_rows(gates: list[Gate], X: Any, n_i: int, opt: Options) -> tuple[list, list, list]:
    """Gate k at the end of its phase (first lap), or gate 1 at node 0, gates 2 … K at the
    phase ends and the last node repeating node 0 (flying lap)."""
    g: list[Any] = []
    lbg: list[Any] = []
    ubg: list[Any] = []
    if opt.lap == "first":
        ends = [(gate, X[:, (j + 1) * n_i]) for j, gate in enumerate(gates)]
    else:
        ends = [(gate, X[:, j * n_i]) for j, gate in enumerate(gates)]
    for gate, x in ends:
        rows, lo, hi = _gate_rows(gate, x, opt.margin)
        g.append(ca.vertcat(*rows))
        lbg.append(lo)
        ubg.append(hi)
    if opt.lap == "flying":
        g.append(X[:, -1] - X[:, 0])
        lbg.append(np.zeros(6))
        ubg.append(np.zeros(6))
    return g, lbg, ubg


def max_phase(opt: Options) -> float:
    """The longest phase [s]: 60, and with a turn-rate bound short enough that W h ≤ π."""
    if opt.max_turn_rate is None:
        return 60.0
    return min(60.0, 0.999 * np.pi * opt.intervals / opt.max_turn_rate)


def build(pm: PointMass, track: dict, opt: Options) -> Problem:
    """The point mass's minimum-time NLP of `opt.lap` (see the module's docstring)."""
    gates = gates_of(track)
    if opt.margin >= min(float(g.half.min()) for g in gates):
        raise ValueError(f"margin {opt.margin} m closes the smallest opening")
    turn = opt.max_turn_rate is not None
    k, n_i = len(gates), opt.intervals
    m, nx, nu = k * n_i, 6, 4 if turn else 3
    T, X, U = ca.MX.sym("T", k), ca.MX.sym("X", nx, m + 1), ca.MX.sym("U", nu, m)
    dt = ca.horzcat(*[ca.repmat(T[j] / n_i, 1, n_i) for j in range(k)])
    nxt = step_function(pm).map(m)(X[:, :-1], thrust_of(U, turn), dt)
    g: list[Any] = [ca.vec(nxt - X[:, 1:])]
    lbg: list[Any] = [np.zeros(m * nx)]
    ubg: list[Any] = [np.zeros(m * nx)]
    for rows in (_gate_and_seam_rows(gates, X, n_i, opt), _thrust_rows(pm, U, dt, opt)):
        for acc, new in zip((g, lbg, ubg), rows):
            acc += new
    xlo = np.concatenate([track["arena_min"], np.full(3, -np.inf)])
    xhi = np.concatenate([track["arena_max"], np.full(3, np.inf)])
    # Loose boxes on a and d (never active: a box at |a| = a_max or |d| = 1 would duplicate
    # the norm constraint there and make IPOPT's constraints degenerate).
    ulo = np.array([0.0, -2.0, -2.0, -2.0]) if turn else np.full(3, -2.0 * pm.a_max)
    uhi = np.array([pm.a_max, 2.0, 2.0, 2.0]) if turn else np.full(3, 2.0 * pm.a_max)
    lbx = np.concatenate([np.full(k, opt.min_phase), np.tile(xlo, m + 1), np.tile(ulo, m)])
    ubx = np.concatenate([np.full(k, max_phase(opt)), np.tile(xhi, m + 1), np.tile(uhi, m)])
    if opt.lap == "first":
        lbx[k : k + nx] = ubx[k : k + nx] = np.concatenate([track["start"], np.zeros(3)])
    nlp = {"x": ca.vertcat(T, ca.vec(X), ca.vec(U)), "f": ca.sum1(T), "g": ca.vertcat(*g)}
    return Problem(nlp, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), (k, m, nx, nu))


def straight_lines(pm: PointMass, track: dict, opt: Options, speed: float) -> Guess:
    """The free problem's guess: straight lines at `speed` [m/s] through the gates' centres
    (first lap from the start, flying lap from gate 1 back to it), thrust balancing gravity."""
    centres = [np.array(g["centre"], dtype=float) for g in track["gates"]]
    points = [np.array(track["start"], dtype=float)] + centres if opt.lap == "first" else centres + centres[:1]
    durations = np.array([max(np.linalg.norm(b - a) / speed, 0.2) for a, b in zip(points, points[1:])])
    durations = np.minimum(durations, max_phase(opt))
    rows: list[np.ndarray] = []
    for a, b, t in zip(points, points[1:], durations):
        v = (b - a) / t
        rows += [np.concatenate([a + v * t * j / opt.intervals, v]) for j in range(opt.intervals)]
    rows.append(rows[0] if opt.lap == "flying" else np.concatenate([points[-1], rows[-1][3:]]))
    states = np.array(rows)
    if opt.lap == "first":
        states[0, 3:] = 0.0
    controls = np.tile([0.0, 0.0, pm.gravity], (len(states) - 1, 1))
    return Guess(durations, states, controls)


def turn_guess(free: Solution) -> Guess:
    """The turn-rate problem's guess from the free solution: its durations and nodes, its
    thrusts as magnitude and direction (up where the thrust vanishes)."""
    s = np.linalg.norm(free.motors, axis=1)
    d = np.where(s[:, None] > 1e-9, free.motors / np.maximum(s, 1e-9)[:, None], UP)
    return Guess(free.durations, free.states, np.column_stack([s, d]))


def plan(pm: PointMass, track: dict, opt: Options, speed: float) -> tuple[Solution, Solution | None]:
    """Solves `opt.lap` from straight lines; with a turn-rate bound, the free problem first and
    the bounded one from its solution. Returns (solution, free solution or None)."""
    free_opt = replace(opt, max_turn_rate=None)
    free = solve(build(pm, track, free_opt), straight_lines(pm, track, free_opt, speed), free_opt)
    if opt.max_turn_rate is None:
        return free, None
    return solve(build(pm, track, opt), turn_guess(free), opt), free


def thrust_acc(sol: Solution, turn: bool) -> np.ndarray:
    """Thrust accelerations (M, 3) [m/s², world] of a solution's controls."""
    return sol.motors[:, 0:1] * sol.motors[:, 1:4] if turn else sol.motors


def turn_rate_reached(sol: Solution, opt: Options) -> float | None:
    """The fastest turn of the thrust direction between intervals [rad/s] (with the bound)."""
    if opt.max_turn_rate is None:
        return None
    d = sol.motors[:, 1:4] / np.linalg.norm(sol.motors[:, 1:4], axis=1)[:, None]
    prev = np.vstack([UP if opt.lap == "first" else d[-1], d[:-1]])
    h = np.diff(node_times(sol.durations, opt.intervals))
    return float(np.max(np.arccos(np.clip(np.sum(d * prev, axis=1), -1.0, 1.0)) / h))


def passages(track: dict, sol: Solution, opt: Options) -> list[dict]:
    """Per gate passed (in order, 1-based `gate`): time [s], speed [m/s], offsets in the opening [m]."""
    gates, n_i = gates_of(track), opt.intervals
    order = list(range(len(gates))) if opt.lap == "first" else list(range(1, len(gates))) + [0]
    times = np.cumsum(sol.durations)
    out = []
    for j, g in enumerate(order):
        x = sol.states[(j + 1) * n_i]
        local = gates[g].axes.T @ (x[0:3] - gates[g].centre)
        out.append(
            {
                "gate": g + 1,
                "time_s": float(times[j]),
                "speed_mps": float(np.linalg.norm(x[3:6])),
                "offset_y_m": float(local[1]),
                "offset_z_m": float(local[2]),
            }
        )
    return out


def result(pm: PointMass, track: dict, sol: Solution, opt: Options) -> dict:
    """The JSON of a solve: lap time, solver, passages, nodes, and the `laps` entry."""
    turn = opt.max_turn_rate is not None
    acc = thrust_acc(sol, turn)
    times = node_times(sol.durations, opt.intervals)
    nodes, samples = [], []
    n_gates = len(sol.durations)
    for j, x in enumerate(sol.states):
        node = {"t": float(times[j]), "state": {"position": x[0:3].tolist(), "velocity": x[3:6].tolist()}}
        if j < len(acc):
            node["dt"] = float(times[j + 1] - times[j])
            node["thrust_acc_mps2"] = acc[j].tolist()
            node["thrust_n"] = (pm.mass * acc[j]).tolist()
            phase = j // opt.intervals
            gate = phase if opt.lap == "first" else (phase + 1) % n_gates
            samples.append(
                {
                    "time_s": float(times[j]),
                    "position_m": x[0:3].tolist(),
                    "velocity_mps": x[3:6].tolist(),
                    "thrust_acc_mps2": acc[j].tolist(),
                    "next_gate": gate,
                }
            )
        nodes.append(node)
    norms = np.linalg.norm(acc, axis=1)
    lap = {
        "lap": opt.lap,
        "time_s": sol.lap_time_s,
        "thrust_to_weight": pm.thrust_to_weight,
        "nodes_per_segment": opt.intervals,
        "max_turn_rate": opt.max_turn_rate,
        "turn_rate_reached": turn_rate_reached(sol, opt),
        "max_violation": sol.max_violation,
        "passages": passages(track, sol, opt),
        "trajectory": samples,
    }
    return {
        "lap_time_s": sol.lap_time_s,
        "phase_times_s": sol.durations.tolist(),
        "solver": sol.solver_summary(),
        "mass_kg": pm.mass,
        "thrust_to_weight": pm.thrust_to_weight,
        "thrust_acc_max_mps2": pm.a_max,
        "thrust_acc_reached_mps2": {"min": float(norms.min()), "max": float(norms.max())},
        "max_turn_rate": opt.max_turn_rate,
        "turn_rate_reached": lap["turn_rate_reached"],
        "passages": lap["passages"],
        "laps": {opt.lap: lap},
        "nodes": nodes,
    }
