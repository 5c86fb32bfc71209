"""`--clearance R`: the quads (spheres of radius R) and the links (segments) through the gates'
openings, not into their frames.

The planner constrains the payload at the phases' end nodes only (`ocp`); a quad or a link
crosses a gate's plane somewhere else, between two nodes. Which interval that is depends on the
lap, so the constraints are built around a reference lap (the solve without clearance, whose
solution also warm-starts the one with it): for every gate and quad the interval [j, j + 1] in
which the quad's signed distance d to the gate's plane goes from < 0 to ≥ 0, searched within
`WINDOW` intervals of the payload's passage node. The solve with clearance then keeps each
crossing in its interval and

- the quad's crossing point, linearly interpolated between the interval's nodes
  (c = x_j + (x_{j+1} − x_j) (−d_j) / (d_{j+1} − d_j)), at least R inside the opening on every
  side: |c_y| ≤ h_y − R, |c_z| ≤ h_z − R in the gate frame; written without the division,
  |y_j d_{j+1} − y_{j+1} d_j| ≤ (h_y − R)(d_{j+1} − d_j), with d_j ≤ 0 ≤ d_{j+1} and
  d_{j+1} − d_j ≥ `MIN_ADVANCE`;
- at every node at which the link straddles the plane (between the payload's passage node and
  the quad's crossing: the payload on one side, the quad on the other, each kept on its side),
  the point where the link pierces the plane inside the opening: the same bilinear form with
  the payload's attachment point P and the quad Q, |y_P d_Q − y_Q d_P| ≤ h_y |d_Q − d_P|.

What it leaves out: the path between the nodes is taken as straight for the crossing point (the
report's dense samples measure the real one: `report.clearance_check`), the frames are planar
(as the simulator's gate test is), and a quad may not pass around the outside of a gate (the
seed's formations are always far smaller than a gate's outer border allows for that). A quad
that trails the payload through the first lap's last gate crosses it after the lap's last node,
outside the plan: that crossing is not constrained (`skipped` in the result counts them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from slung_plan.model import SystemParams, quad_positions, rotation

#: Intervals searched on each side of a gate's passage node for a quad's crossing.
WINDOW = 6
#: The least advance of a crossing quad across the plane over its interval [m].
MIN_ADVANCE = 1e-3


@dataclass(frozen=True)
class Crossing:
    """Quad `quad` crosses gate `gate`'s plane between nodes `interval` and `interval + 1`;
    the payload passes the gate at node `passage`."""

    gate: int
    quad: int
    interval: int
    passage: int


def passage_nodes(n_gates: int, intervals: int, lap: str) -> list[int]:
    """The node at which the payload passes each gate (track order)."""
    if lap == "first":
        return [(j + 1) * intervals for j in range(n_gates)]
    return [n_gates * intervals] + [j * intervals for j in range(1, n_gates)]


def _signed(gate: Any, x: np.ndarray) -> float:
    return float(gate.axes[:, 0] @ (x - gate.centre))


def find_crossings(p: SystemParams, gates: list, states: np.ndarray, intervals: int, lap: str) -> list[Crossing]:
    """The crossings of a reference lap's nodes `states` (M + 1, nx); ValueError naming a quad
    that does not cross a gate's plane forward within `WINDOW` intervals of its passage."""
    x = ca.SX.sym("x", p.state_dim)
    positions = ca.Function("quads", [x], [ca.horzcat(*quad_positions(p, x))])
    quads = [np.array(positions(s)).T for s in states]  # (M + 1) × (n, 3)
    m = len(states) - 1
    out = []
    for k, (gate, node) in enumerate(zip(gates, passage_nodes(len(gates), intervals, lap))):
        for i in range(p.n):
            lo, hi = max(0, node - WINDOW), min(m, node + WINDOW)
            found = None
            # Nearest to the passage first, so a quad that crosses, backs off and crosses again
            # is held to the crossing nearest the payload's.
            for j in sorted(range(lo, hi), key=lambda j: min(abs(j - node), abs(j + 1 - node))):
                if _signed(gate, quads[j][i]) < 0.0 <= _signed(gate, quads[j + 1][i]):
                    found = j
                    break
            if found is None and lap == "flying" and k == 0:
                for j in range(0, min(m, WINDOW)):  # gate 1 again at the lap's start
                    if _signed(gate, quads[j][i]) < 0.0 <= _signed(gate, quads[j + 1][i]):
                        found = j
                        break
            if found is None and lap == "first" and k == len(gates) - 1 and _signed(gate, quads[m][i]) < 0.0:
                continue  # trails the payload through the finish: it crosses after the planned lap
            if found is None:
                raise ValueError(
                    f"quad {i} does not cross gate {k + 1}'s plane within {WINDOW} intervals of the payload"
                )
            out.append(Crossing(k, i, found, node if not (lap == "flying" and k == 0 and found < WINDOW) else 0))
    return out


def _local(gate: Any, point: Any) -> Any:
    """A point's gate-frame coordinates (d along the passing direction, y, z)."""
    return ca.mtimes(ca.DM(gate.axes.T), point - ca.DM(gate.centre))


def _pierce_rows(a: Any, b: Any, half: np.ndarray) -> tuple[list, list, list]:
    """The bilinear form of "the segment a → b (a before the plane, b past it) pierces the plane
    inside the rectangle of half sizes `half`": for y and z, −h Δd ≤ y_a d_b − y_b d_a ≤ h Δd."""
    g, lo, hi = [], [], []
    delta = b[0] - a[0]
    for axis, h in ((1, half[0]), (2, half[1])):
        cross = a[axis] * b[0] - b[axis] * a[0]
        g += [cross - h * delta, cross + h * delta]
        lo += [-np.inf, 0.0]
        hi += [0.0, np.inf]
    return g, lo, hi


def rows(p: SystemParams, gates: list, X: Any, crossings: list[Crossing], radius: float) -> tuple[list, list, list]:
    """The clearance constraints (see the module's docstring) on the node states `X` (nx × M+1)."""
    g: list[Any] = []
    lbg: list[Any] = []
    ubg: list[Any] = []

    def add(rows_: list, lo: list, hi: list) -> None:
        g.append(ca.vertcat(*rows_))
        lbg.append(np.array(lo, dtype=float))
        ubg.append(np.array(hi, dtype=float))

    for c in crossings:
        gate = gates[c.gate]
        half = gate.half - radius
        if np.any(half <= 0.0):
            raise ValueError(f"clearance {radius} m closes gate {c.gate + 1}'s opening")
        qa = _local(gate, quad_positions(p, X[:, c.interval])[c.quad])
        qb = _local(gate, quad_positions(p, X[:, c.interval + 1])[c.quad])
        add([qa[0], qb[0], qb[0] - qa[0]], [-np.inf, 0.0, MIN_ADVANCE], [0.0, np.inf, np.inf])
        add(*_pierce_rows(qa, qb, half))
        # The link straddles the plane between the payload's passage node and the quad's
        # crossing: the payload on one side, the quad on the other.
        if c.interval < c.passage:  # the quad leads
            nodes, quad_past = range(c.interval + 1, c.passage), True
        else:  # the quad trails
            nodes, quad_past = range(c.passage + 1, c.interval + 1), False
        for m in nodes:
            x = X[:, m]
            attach = x[0:3] + ca.mtimes(rotation(x[6:10]), ca.DM(p.quads[c.quad].attachment))
            pay = _local(gate, attach)
            quad = _local(gate, quad_positions(p, x)[c.quad])
            before, past = (pay, quad) if quad_past else (quad, pay)
            add([before[0], past[0]], [-np.inf, 0.0], [0.0, np.inf])
            add(*_pierce_rows(before, past, gate.half))
    return g, lbg, ubg


def _np_points(p: SystemParams, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quad positions and the links' payload ends (n, 3) [m, world] of a numeric state."""
    w, v = x[6], x[7:10]
    r0 = np.eye(3) + 2 * w * _hat(v) + 2 * _hat(v) @ _hat(v)
    attach = np.array([x[0:3] + r0 @ np.asarray(q.attachment) for q in p.quads])
    links = np.array([x[13 + 6 * i : 16 + 6 * i] for i in range(p.n)])
    lengths = np.array([q.link_length for q in p.quads])[:, None]
    return attach - lengths * links, attach


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def check(
    dynamics: Any,
    p: SystemParams,
    gates: list,
    states: np.ndarray,
    motors: np.ndarray,
    times: np.ndarray,
    crossings: list[Crossing],
    refine: int = 32,
) -> dict[str, float]:
    """The clearances the planned lap really has: every crossing's interval (and the link's
    straddle) integrated by the Rust model in `refine` RK4 steps, the quad's crossing point and the
    link's piercing points found between those steps; the least margin to the opening's edge of
    each kind [m] (the quads' should be ≥ the radius, the links' ≥ 0 for a clean lap)."""
    from slung_plan.report import rust_rk4

    quad_min, link_min = np.inf, np.inf

    def margin(gate: Any, point: np.ndarray) -> float:
        local = gate.axes.T @ (point - gate.centre)
        return float(np.min(gate.half - np.abs(local[1:])))

    def dense(j: int) -> list[np.ndarray]:
        wrench = dynamics.wrench_from_motors(motors[j])
        h = (times[j + 1] - times[j]) / refine
        xs, x = [states[j]], states[j]
        for _ in range(refine):
            x = rust_rk4(dynamics, p, x, wrench, h, 1)
            xs.append(x)
        return xs

    for c in crossings:
        gate = gates[c.gate]
        lo, hi = sorted((c.interval, c.passage))
        for j in range(lo, min(hi + 1, len(motors))):
            xs = dense(j)
            for a, b in zip(xs, xs[1:]):
                (qa, pa), (qb, pb) = _np_points(p, a), _np_points(p, b)
                da, db = _signed(gate, qa[c.quad]), _signed(gate, qb[c.quad])
                if da < 0.0 <= db:
                    t = -da / (db - da)
                    quad_min = min(quad_min, margin(gate, qa[c.quad] + t * (qb[c.quad] - qa[c.quad])))
                for qq, pp in ((qa, pa), (qb, pb)):
                    dq, dp = _signed(gate, qq[c.quad]), _signed(gate, pp[c.quad])
                    if dq * dp < 0.0:
                        t = -dp / (dq - dp)
                        link_min = min(link_min, margin(gate, pp[c.quad] + t * (qq[c.quad] - pp[c.quad])))
    return {"quad_margin_min_m": float(quad_min), "link_margin_min_m": float(link_min)}
