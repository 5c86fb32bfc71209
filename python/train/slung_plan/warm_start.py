"""Initial guesses for the full-model lap (`slung_plan.ocp`) from a point-mass lap.

A point-mass lap (`slung plan --model pointmass`, the `laps.first` entry of its `--json`) gives
the payload's line: node times, positions [m, world], velocities [m/s] and thrust accelerations
[m/s², world], and the time at which each gate is passed. The guess puts the payload on that
line at every node of the full model's grid, keeps the payload's attitude, and tilts the whole
hover formation of the start (links and quads) so that its vertical points along the point
mass's thrust; links and quads do not rotate relative to the formation (zero link and body
rates), and every quad's thrust is its hover thrust scaled by the point mass's thrust over
its weight. Quaternions are Hamilton [w, x, y, z].

First lap (`lap = "first"`): node 0 is the nominal start. Flying lap (`lap = "flying"`, the
`laps.flying` entry: from gate 1 back to gate 1, its passages gates 2, …, K, 1): node 0 is the
formation on the line at gate 1, and the last node repeats it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from slung_plan.model import SystemParams, link_offset, quad_offset


@dataclass(frozen=True)
class Guess:
    """A guess on the planning grid: phase durations [s] (K,), node states (M + 1, nx) and
    per-interval motor thrusts (M, 4 n) [N]."""

    durations: np.ndarray
    states: np.ndarray
    motors: np.ndarray


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of [w, x, y, z] quaternions."""
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The vector v rotated by the unit quaternion q."""
    return quat_mul(quat_mul(q, np.concatenate([[0.0], v])), q * np.array([1, -1, -1, -1]))[1:]


def rotation_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest-arc unit quaternion rotating unit vector a onto unit vector b."""
    c = float(a @ b)
    if c < -1.0 + 1e-12:
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        return np.concatenate([[0.0], axis / np.linalg.norm(axis)])
    q = np.concatenate([[1.0 + c], np.cross(a, b)])
    return q / np.linalg.norm(q)


def hover_thrusts(p: SystemParams, start: np.ndarray) -> np.ndarray:
    """Collective thrusts [N] (n,) that hold the symmetric hover formation `start` at rest:
    equal link tensions T = m0 g / Σ(-q_i,z), u_i = m_i g e3 - T q_i."""
    qs = [start[link_offset(i) : link_offset(i) + 3] for i in range(p.n)]
    tension = p.payload_mass * p.gravity / sum(-q[2] for q in qs)
    e3 = np.array([0.0, 0.0, 1.0])
    return np.array([np.linalg.norm(qp.mass * p.gravity * e3 - tension * q) for qp, q in zip(p.quads, qs)])


def _formation_state(p: SystemParams, start: np.ndarray, pos, vel, thrust_acc) -> np.ndarray:
    """The start formation moved to (pos, vel) and tilted so that its e3 points along thrust_acc."""
    x = start.copy()
    x[0:3], x[3:6] = pos, vel
    norm = np.linalg.norm(thrust_acc)
    d = thrust_acc / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    tilt = rotation_arc(np.array([0.0, 0.0, 1.0]), d)
    for i in range(p.n):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        x[lo : lo + 3] = quat_rotate(tilt, start[lo : lo + 3])
        x[lo + 3 : lo + 6] = 0.0
        x[qo : qo + 4] = quat_mul(tilt, start[qo : qo + 4])
        x[qo + 4 : qo + 7] = 0.0
    return x


def node_times(durations: np.ndarray, intervals: int) -> np.ndarray:
    """Times [s] of the M + 1 nodes: `intervals` equal intervals per phase."""
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    inner = [starts[k] + durations[k] * np.arange(intervals) / intervals for k in range(len(durations))]
    return np.concatenate(inner + [starts[-1:]])


def from_pointmass(
    p: SystemParams,
    start: np.ndarray,
    lap: Mapping[str, Any],
    intervals: int,
    time_scale: float = 1.0,
    kind: str = "first",
) -> Guess:
    """The guess from a point-mass lap (`laps.first` or, with `kind = "flying"`, `laps.flying`
    of a point-mass `--json`) on a grid of `intervals` intervals per gate-to-gate
    phase, its times stretched by `time_scale`."""
    passes = np.array([q["time_s"] for q in lap["passages"]])
    durations = np.diff(np.concatenate([[0.0], passes])) * time_scale
    traj = lap["trajectory"]
    t_pm = np.array([s["time_s"] for s in traj]) * time_scale
    cols = {k: np.array([s[k] for s in traj]) for k in ("position_m", "velocity_mps", "thrust_acc_mps2")}

    def at(key: str, t: float) -> np.ndarray:
        return np.array([np.interp(t, t_pm, cols[key][:, c]) for c in range(3)])

    def thrust(t: float) -> np.ndarray:
        # Stretching time by s divides the total acceleration by s²; gravity stays.
        g = np.array([0.0, 0.0, p.gravity])
        return (at("thrust_acc_mps2", t) - g) / time_scale**2 + g

    times = node_times(durations, intervals)
    states = np.stack(
        [_formation_state(p, start, at("position_m", t), at("velocity_mps", t) / time_scale, thrust(t)) for t in times]
    )
    if kind == "flying":
        states[-1] = states[0]
    else:
        states[0] = start
    f_hover = hover_thrusts(p, start)
    motors = []
    for t in times[:-1]:
        scale = np.linalg.norm(thrust(t)) / p.gravity
        f = np.clip(scale * f_hover, 0.0, 4.0 * p.max_motor_thrust)
        motors.append(np.repeat(f / 4.0, 4))
    return Guess(durations, states, np.array(motors))


def straight_lines(
    p: SystemParams, start: np.ndarray, gates: list, intervals: int, speed: float, kind: str = "first"
) -> Guess:
    """A guess without a point-mass lap: the payload on straight lines at `speed` [m/s] from the
    start through the gates' centres (`kind = "flying"`: from gate 1's centre through gates
    2, …, K back to gate 1's), the formation upright, the hover thrusts."""
    if kind == "flying":
        points = [g.centre for g in gates] + [gates[0].centre]
    else:
        points = [start[0:3]] + [g.centre for g in gates]
    durations = np.array([max(np.linalg.norm(b - a) / speed, 0.2) for a, b in zip(points, points[1:])])
    rows: list[np.ndarray] = []
    for k, (a, b) in enumerate(zip(points, points[1:])):
        v = (b - a) / durations[k]
        for j in range(intervals):
            rows.append(_formation_state(p, start, a + v * durations[k] * j / intervals, v, np.array([0, 0, 1.0])))
    v_end = (points[-1] - points[-2]) / durations[-1]
    rows.append(_formation_state(p, start, points[-1], v_end, np.array([0, 0, 1.0])))
    states = np.stack(rows)
    if kind == "flying":
        states[-1] = states[0]
    else:
        states[0] = start
    motors = np.tile(np.repeat(hover_thrusts(p, start) / 4.0, 4), (len(states) - 1, 1))
    return Guess(durations, states, motors)
