"""`--clearance R`: the quads (spheres of radius R) and the links (segments) through the gates'
openings, not into their frames.

The planner constrains the payload at the phases' end nodes only (`ocp`); a quad or a link
crosses a gate's plane somewhere else, between two nodes, and which interval that is depends on
the lap. So the constraints are built around a reference lap (the solve without clearance, whose
solution also warm-starts the one with it). For every gate and quad, at the nodes within
`WINDOW` intervals of the payload's passage node, the reference's side of the gate's plane of the
quad and of the link's payload end (signed distance d along the passing direction) is held, and

- where the quad changes sides between two nodes near the gate (its straight-line crossing point
  within the frame's outer border, 1 m grown: where a frame is), that crossing point
  c = x_j + (x_{j+1} − x_j) (−d_j) / (d_{j+1} − d_j) lies at least R inside the opening on every
  side, |c_y| ≤ h_y − R and |c_z| ≤ h_z − R in the gate frame; written without the division,
  |y_j d_{j+1} − y_{j+1} d_j| ≤ (h_y − R) |d_{j+1} − d_j|;
- at every such node where the link straddles the plane (its two ends on opposite sides) near
  the gate, the point where it pierces the plane lies inside the opening (the same bilinear form
  with the link's ends).

A quad that never crosses a gate's plane near it (race1's quad stays behind gate 4's plane while
its payload swings through and turns back for the Split-S) has only its link held. What it
leaves out: the path between nodes is taken as straight for the crossing points (`check`
measures the real ones on the Rust model), the frames are planar (as the simulator's gate test
is), and crossings of a gate's plane far from the gate (outside its outer border grown by 1 m)
are free, as they are for the payload.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from slung_plan.model import SystemParams, quad_positions, rotation

#: Nodes looked at on each side of a gate's passage node.
WINDOW = 6
#: How far beyond a frame's outer border a crossing still counts as near the gate [m].
NEAR_M = 1.0


@dataclass(frozen=True)
class Crossing:
    """Near gate `gate`, quad `quad` and its link's payload end lie at nodes `nodes` on the sides
    `quad_sides` and `end_sides` (+1 past the plane, −1 before it) of the reference lap;
    `quad_crossings` lists the intervals (j: nodes j, j + 1) in which the quad changes sides near
    the gate, `straddles` the nodes at which the link pierces the plane near it."""

    gate: int
    quad: int
    nodes: tuple
    quad_sides: tuple
    end_sides: tuple
    quad_crossings: tuple
    straddles: tuple


def passage_nodes(n_gates: int, intervals: int, lap: str) -> list[int]:
    """The node at which the payload passes each gate (track order)."""
    if lap == "first":
        return [(j + 1) * intervals for j in range(n_gates)]
    return [n_gates * intervals] + [j * intervals for j in range(1, n_gates)]


def _signed(gate: Any, x: np.ndarray) -> float:
    return float(gate.axes[:, 0] @ (x - gate.centre))


def _near(gate: Any, frame: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment a → b (ends on opposite sides) pierces the plane within the frame's
    outer border grown by `NEAR_M`."""
    da, db = _signed(gate, a), _signed(gate, b)
    c = a + (b - a) * (-da / (db - da))
    local = gate.axes.T @ (c - gate.centre)
    return bool(np.all(np.abs(local[1:]) <= gate.half + frame + NEAR_M))


def find_crossings(
    p: SystemParams, gates: list, frames: list, states: np.ndarray, intervals: int, lap: str
) -> list[Crossing]:
    """The side pattern of a reference lap's nodes `states` (M + 1, nx) near every gate, for
    every quad (see the module's docstring)."""
    m = len(states) - 1
    points = [_np_points(p, s) for s in states]  # per node: quads (n, 3), link ends (n, 3)
    out = []
    for k, (gate, node) in enumerate(zip(gates, passage_nodes(len(gates), intervals, lap))):
        nodes = list(range(max(0, node - WINDOW), min(m, node + WINDOW) + 1))
        if lap == "flying" and k == 0:  # gate 1 also at the lap's start
            nodes = sorted(set(nodes) | set(range(0, min(m, WINDOW) + 1)))
        for i in range(p.n):
            quad = [points[j][0][i] for j in nodes]
            end = [points[j][1][i] for j in nodes]
            qs = tuple(1 if _signed(gate, x) >= 0.0 else -1 for x in quad)
            es = tuple(1 if _signed(gate, x) >= 0.0 else -1 for x in end)
            crossings = tuple(
                nodes[a]
                for a in range(len(nodes) - 1)
                if nodes[a + 1] == nodes[a] + 1 and qs[a] != qs[a + 1] and _near(gate, frames[k], quad[a], quad[a + 1])
            )
            straddles = tuple(
                nodes[a] for a in range(len(nodes)) if qs[a] != es[a] and _near(gate, frames[k], end[a], quad[a])
            )
            out.append(Crossing(k, i, tuple(nodes), qs, es, crossings, straddles))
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

    def side_row(d: Any, side: int) -> None:
        add([d], [0.0] if side > 0 else [-np.inf], [np.inf] if side > 0 else [0.0])

    for c in crossings:
        gate = gates[c.gate]
        half = gate.half - radius
        if np.any(half <= 0.0):
            raise ValueError(f"clearance {radius} m closes gate {c.gate + 1}'s opening")
        quad, end = {}, {}
        for node, qs, es in zip(c.nodes, c.quad_sides, c.end_sides):
            x = X[:, node]
            quad[node] = _local(gate, quad_positions(p, x)[c.quad])
            end[node] = _local(gate, x[0:3] + ca.mtimes(rotation(x[6:10]), ca.DM(p.quads[c.quad].attachment)))
            side_row(quad[node][0], qs)
            side_row(end[node][0], es)
        sides = dict(zip(c.nodes, c.quad_sides))
        for j in c.quad_crossings:
            a, b = (quad[j], quad[j + 1]) if sides[j] < 0 else (quad[j + 1], quad[j])
            add(*_pierce_rows(a, b, half))
        for node in c.straddles:
            a, b = (quad[node], end[node]) if sides[node] < 0 else (end[node], quad[node])
            add(*_pierce_rows(a, b, gate.half))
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
    frames: list,
    states: np.ndarray,
    motors: np.ndarray,
    times: np.ndarray,
    crossings: list[Crossing],
    refine: int = 32,
) -> dict[str, float]:
    """The clearances the planned lap really has near the gates: every interval of every
    crossing's window integrated by the Rust model in `refine` RK4 steps, each quad's and link's
    piercing points of the gate's plane found between those steps (where within the frame's
    outer border grown by `NEAR_M`); the least margin to the opening's edge of each kind [m]
    (the quads' should be about the radius or more, the links' ≥ 0)."""
    from slung_plan.report import rust_rk4

    quad_min, link_min = np.inf, np.inf

    def margin(gate: Any, frame: float, a: np.ndarray, b: np.ndarray) -> float | None:
        da, db = _signed(gate, a), _signed(gate, b)
        if (da < 0.0) == (db < 0.0):
            return None
        point = a + (b - a) * (-da / (db - da))
        local = gate.axes.T @ (point - gate.centre)
        if np.any(np.abs(local[1:]) > gate.half + frame + NEAR_M):
            return None
        return float(np.min(gate.half - np.abs(local[1:])))

    cache: dict[int, list[np.ndarray]] = {}

    def dense(j: int) -> list[np.ndarray]:
        if j not in cache:
            wrench = dynamics.wrench_from_motors(motors[j])
            h = (times[j + 1] - times[j]) / refine
            xs, x = [states[j]], states[j]
            for _ in range(refine):
                x = rust_rk4(dynamics, p, x, wrench, h, 1)
                xs.append(x)
            cache[j] = xs
        return cache[j]

    for c in crossings:
        gate = gates[c.gate]
        for j in c.nodes[:-1]:
            if j >= len(motors):
                continue
            xs = dense(j)
            for a, b in zip(xs, xs[1:]):
                (qa, ea), (qb, _) = _np_points(p, a), _np_points(p, b)
                mq = margin(gate, frames[c.gate], qa[c.quad], qb[c.quad])
                if mq is not None:
                    quad_min = min(quad_min, mq)
                ml = margin(gate, frames[c.gate], ea[c.quad], qa[c.quad])
                if ml is not None:
                    link_min = min(link_min, ml)
    return {"quad_margin_min_m": float(quad_min), "link_margin_min_m": float(link_min)}
