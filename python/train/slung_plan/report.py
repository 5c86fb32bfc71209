"""What a solved lap says: tensions, accelerations, a replay through the Rust model, and the
JSON of `python -m slung_plan` (nodes as `slung sim` scenario states and wrench inputs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from slung_plan.model import SystemParams, link_offset, quad_offset
from slung_plan.ocp import Options, Solution, manifold_drift, rk4_function, tension_function
from slung_plan.warm_start import node_times


def state_object(p: SystemParams, x: np.ndarray) -> dict:
    """A flat state as the `state` object of a `slung sim` scenario (StateSpec)."""
    links, quads = [], []
    for i in range(p.n):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        links.append({"direction": x[lo : lo + 3].tolist(), "angular_velocity": x[lo + 3 : lo + 6].tolist()})
        quads.append({"attitude": x[qo : qo + 4].tolist(), "angular_velocity": x[qo + 4 : qo + 7].tolist()})
    payload = {
        "position": x[0:3].tolist(),
        "velocity": x[3:6].tolist(),
        "attitude": x[6:10].tolist(),
        "angular_velocity": x[10:13].tolist(),
    }
    return {"payload": payload, "links": links, "quads": quads}


def wrench_object(wrench: np.ndarray) -> dict:
    """A per-quad wrench (4 n) as a scenario's `wrench` input: thrust [N], moment [N m, body]."""
    w = wrench.reshape(-1, 4)
    return {"wrench": {"thrust": w[:, 0].tolist(), "moment": w[:, 1:].tolist()}}


def tensions_and_accelerations(p: SystemParams, sol: Solution) -> tuple[np.ndarray, np.ndarray]:
    """Link tensions (M, n) [N] and payload accelerations (M, 3) [m/s²] at every interval's
    start node with its thrusts."""
    g = tension_function(p).map(len(sol.motors))
    tension, acc = g(sol.states[:-1].T, sol.motors.T)
    return np.array(tension).T, np.array(acc).T


def step_tensions(p: SystemParams, sol: Solution, opt: Options) -> np.ndarray:
    """Link tensions [N] at the start of every RK4 step of every interval (M · rk4_steps, n),
    each with its interval's thrusts: what the lap's cables carry between the nodes too."""
    dt = np.diff(node_times(sol.durations, opt.intervals))
    _, tension = rk4_function(p, opt.rk4_steps).map(len(sol.motors))(sol.states[:-1].T, sol.motors.T, dt)
    return np.array(tension).T.reshape(-1, p.n)


def project_state(p: SystemParams, x: np.ndarray) -> np.ndarray:
    """`slung_dynamics::project` in numpy: unit quaternions and link directions, omega_i ⟂ q_i."""
    x = x.copy()
    x[6:10] /= np.linalg.norm(x[6:10])
    for i in range(p.n):
        lo, qo = link_offset(i), quad_offset(p.n, i)
        x[lo : lo + 3] /= np.linalg.norm(x[lo : lo + 3])
        q = x[lo : lo + 3]
        x[lo + 3 : lo + 6] -= np.dot(q, x[lo + 3 : lo + 6]) * q
        x[qo : qo + 4] /= np.linalg.norm(x[qo : qo + 4])
    return x


def rust_rk4(dynamics: Any, p: SystemParams, x: np.ndarray, wrench: np.ndarray, h: float, steps: int) -> np.ndarray:
    """`steps` projected RK4 steps of length `h` [s] of the Rust model (`slung.Dynamics.derivative`)
    from `x` under the constant `wrench` (4 n): what the Rust integrator does."""
    x = x.copy()
    for _ in range(steps):
        k1 = dynamics.derivative(x, wrench)
        k2 = dynamics.derivative(x + 0.5 * h * k1, wrench)
        k3 = dynamics.derivative(x + 0.5 * h * k2, wrench)
        k4 = dynamics.derivative(x + h * k3, wrench)
        x = project_state(p, x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
    return x


def rust_replay_defect(dynamics: Any, sol: Solution, opt: Options, refine: int = 4) -> float:
    """Largest |X_{j+1} - Φ(X_j)| over the intervals, Φ integrating the Rust model
    (`slung.Dynamics.derivative`, wrench input from `wrench_from_motors`) by projected RK4
    steps, `refine` times as many as the planner's: how far the plan is from a trajectory of
    the Rust equations (the planner's own discretisation error included)."""
    p = SystemParams.from_dict(dynamics.params)
    times = node_times(sol.durations, opt.intervals)
    worst = 0.0
    for j, motors in enumerate(sol.motors):
        wrench = dynamics.wrench_from_motors(motors)
        steps = opt.rk4_steps * refine
        h = (times[j + 1] - times[j]) / steps
        x = rust_rk4(dynamics, p, sol.states[j], wrench, h, steps)
        worst = max(worst, float(np.max(np.abs(x - sol.states[j + 1]))))
    return worst


def summary(dynamics: Any, p: SystemParams, sol: Solution, opt: Options) -> dict:
    """The solve's numbers: lap time, solver status, violation, tensions, accelerations."""
    tension, acc = tensions_and_accelerations(p, sol)
    steps = step_tensions(p, sol, opt)
    return {
        "lap_time_s": sol.lap_time_s,
        "phase_times_s": sol.durations.tolist(),
        "solver": sol.solver_summary(),
        "link_tension_n": {"min": float(tension.min()), "max": float(tension.max())},
        "link_tension_steps_n": {"min": float(steps.min()), "max": float(steps.max()), "at": opt.tension_at},
        "payload_acceleration_max_mps2": float(np.linalg.norm(acc, axis=1).max()),
        "manifold_drift": manifold_drift(p, sol.states),
        "rust_replay_defect": rust_replay_defect(dynamics, sol, opt),
    }


def nodes(dynamics: Any, p: SystemParams, sol: Solution, opt: Options) -> list[dict]:
    """Per node: t, dt [s], state, the wrench input and motor thrusts held over its interval
    (none at the last node)."""
    times = node_times(sol.durations, opt.intervals)
    out = []
    for j, x in enumerate(sol.states):
        node = {"t": float(times[j]), "state": state_object(p, x)}
        if j < len(sol.motors):
            node["dt"] = float(times[j + 1] - times[j])
            node["input"] = wrench_object(dynamics.wrench_from_motors(sol.motors[j]))
            node["motors"] = sol.motors[j].reshape(-1, 4).tolist()
        out.append(node)
    return out
