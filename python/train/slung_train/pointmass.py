"""Minimum-time laps of a point mass on a race task's track: the bound a policy is measured against.

The point mass has the task's total mass and the sum of its quads' thrust limits; its thrust may
point anywhere (no attitude, no rate limit, no payload swing, no drag). It must cross each gate's
plane in the passing direction, inside the opening (or exactly through the centre with
`--through centre`), in order. Two laps are solved:

- `first`: from the track's start position at rest through every gate once, ending at the last
  gate (the eval's "first lap from rest");
- `flying`: a periodic lap from gate 1 back to gate 1 (the eval's flying lap).

With `--max-turn-rate W` [rad/s] the thrust's direction may turn no faster than W (a quad turns
its thrust axis with its roll and pitch rates: W = 8 rad/s about one axis, 8√2 ≈ 11.3 rad/s with
both at the seed's limit), and the first lap starts with the thrust pointing up. That is an
estimate of the cost of the rate limit, not a strict bound for the payload systems: it ignores
the rate controller's lag (which makes it optimistic) and treats the system as one body with
one thrust direction.

Method: each segment between gates has its own duration and `--nodes` piecewise-constant
accelerations (thrust acceleration bounded by construction: `a_max tanh|u| u/|u|`), integrated
exactly. With a turn-rate bound the controls are instead a thrust magnitude `a_max σ(s)` and a
rotation of the direction per node by at most `W h` (`h` the node's length), composed from the
start direction, so the bound holds by construction. The gate conditions are penalties whose
weight grows in stages to 1e7 while L-BFGS minimises the lap time; the result reports the
largest remaining violation [m]. A solution is a feasible trajectory up to that violation, so its
time is an upper bound on the optimum of the discretised problem (a local optimum: the problem is
not convex in the durations).

    python -m slung_train.pointmass race1 --json out.json
    python -m slung_train.pointmass configs/race3_opening.toml --through centre
    python -m slung_train.pointmass race1 --compare docs/results/flight_race1.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from dataclasses import dataclass

import torch

import slung


@dataclass(frozen=True)
class Problem:
    """A track as tensors: gate centres [m, world], axes (rows: passing x, y, z), half sizes [m]."""

    start: torch.Tensor  # (3,)
    centres: torch.Tensor  # (G, 3)
    axes: torch.Tensor  # (G, 3, 3)
    half: torch.Tensor  # (G, 2)
    a_max: float  # thrust acceleration bound [m/s²]
    gravity: float  # [m/s²]
    twr: float  # thrust-to-weight ratio


def problem_from_task(task: str) -> Problem:
    """Reads the track, mass, thrust limits and gravity of a race task (built-in name or TOML)."""
    env = slung.VecEnv(task, num_envs=1, threads=1, mode="eval")
    track = env.track
    if track is None:
        raise SystemExit(f"task {task}: not a race task (no track)")
    n_quads = env.num_actions // 4
    thrust = n_quads * env.max_quad_thrust_n
    mass, g = env.total_mass_kg, env.gravity_mps2
    f64 = torch.float64
    return Problem(
        start=torch.tensor(track["start"], dtype=f64),
        centres=torch.tensor([gt["centre"] for gt in track["gates"]], dtype=f64),
        axes=torch.tensor([gt["axes"] for gt in track["gates"]], dtype=f64),
        half=torch.tensor([gt["half_size"] for gt in track["gates"]], dtype=f64),
        a_max=thrust / mass,
        gravity=g,
        twr=thrust / (mass * g),
    )


def _free_thrust(u, a_max):
    """Thrust accelerations [m/s², world] (K, N, 3) of unbounded controls `u`: `a_max tanh|u| u/|u|`."""
    norm = torch.sqrt((u * u).sum(-1, keepdim=True) + 1e-12)
    return a_max * torch.tanh(norm) * u / norm


def _hat(w):
    """Skew matrices (..., 3, 3) of vectors (..., 3): `hat(w) x = w × x`."""
    z = torch.zeros_like(w[..., 0])
    return torch.stack([
        torch.stack([z, -w[..., 2], w[..., 1]], -1),
        torch.stack([w[..., 2], z, -w[..., 0]], -1),
        torch.stack([-w[..., 1], w[..., 0], z], -1),
    ], -2)


def _rate_limited_directions(z0, r, h, max_turn_rate):
    """Thrust directions (K, N, 3) [world, unit]: node j's is `R_j … R_0 z0`, where `R_j` rotates
    by the vector `W h_j tanh|r_j| r_j/|r_j|`, so no node turns the direction by more than
    `W h_j` [rad]. `r` (K, N, 3) unbounded, `h` (K,) node length per segment [s]."""
    k_seg, n, _ = r.shape
    norm = torch.sqrt((r * r).sum(-1, keepdim=True) + 1e-18)
    rv = (max_turn_rate * h[:, None, None] * torch.tanh(norm) * r / norm).reshape(-1, 3)
    theta2 = (rv * rv).sum(-1)[:, None, None] + 1e-18
    theta = torch.sqrt(theta2)
    k = _hat(rv)
    eye = torch.eye(3, dtype=r.dtype).expand_as(k)
    rot = eye + torch.sin(theta) / theta * k + (1.0 - torch.cos(theta)) / theta2 * (k @ k)
    # Prefix products P_j = R_j … R_0 by doubling (Hillis–Steele): log2(K N) batched products.
    prod, d = rot, 1
    while d < prod.shape[0]:
        prod = torch.cat([prod[:d], prod[d:] @ prod[:-d]])
        d *= 2
    return (prod @ z0).reshape(k_seg, n, 3)


def _rollout(p0, v0, dts, acc, g, node_states: bool = False):
    """Positions and velocities [m, m/s, world] at the segment ends; with `node_states` also
    those (K, N, 3) at the start of every node.

    `dts` (K,) step length per segment [s]; `acc` (K, N, 3) thrust accelerations [m/s²]. Exact
    for piecewise-constant accelerations; vectorised over the nodes of a segment."""
    acc = acc - torch.tensor([0.0, 0.0, g], dtype=acc.dtype)
    p, v = p0, v0
    ends_p, ends_v, node_p, node_v = [], [], [], []
    for k in range(acc.shape[0]):
        dt, a = dts[k], acc[k]
        cum = torch.cumsum(a, 0)
        step = v * dt + dt * dt * (cum - a) + 0.5 * dt * dt * a
        if node_states:
            node_p.append(p + torch.cumsum(step, 0) - step)
            node_v.append(v + dt * (cum - a))
        p, v = p + step.sum(0), v + dt * cum[-1]
        ends_p.append(p)
        ends_v.append(v)
    if node_states:
        return torch.stack(ends_p), torch.stack(ends_v), torch.stack(node_p), torch.stack(node_v)
    return torch.stack(ends_p), torch.stack(ends_v)


def trajectory(order: list[int], t, p0, v0, acc, g: float) -> list[dict]:
    """The lap as node samples: time [s], payload position [m] and velocity [m/s], thrust
    acceleration [m/s², world] and the gate to pass next (0-based). `t` (K,) segment durations,
    `acc` (K, N, 3) thrust accelerations."""
    nodes = acc.shape[1]
    _, _, ps, vs = _rollout(p0, v0, t / nodes, acc, g, node_states=True)
    out, t0 = [], 0.0
    for k, gate in enumerate(order):
        h = float(t[k]) / nodes
        for j in range(nodes):
            out.append({"time_s": t0 + j * h, "position_m": ps[k, j].tolist(), "velocity_mps": vs[k, j].tolist(),
                        "thrust_acc_mps2": acc[k, j].tolist(), "next_gate": gate})
        t0 += float(t[k])
    return out


def load_demo_starts(path: str, laps: tuple[str, ...] = ("first", "flying")) -> dict:
    """Demonstration starts from a `--json` result: the `trajectory` samples of `laps`, as arrays
    for `slung.VecEnv.set_demo_starts` (`positions`, `velocities`, `thrust_dirs` (K, 3) float64,
    `next_gates` (K,) int64). Raises ValueError naming what is missing or malformed."""
    import numpy as np

    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: cannot read it ({e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("laps"), dict):
        raise ValueError(f"{path}: not a point-mass result (no `laps`)")
    rows = []
    for lap in laps:
        r = data["laps"].get(lap)
        if r is None:
            raise ValueError(f"{path}: has no `{lap}` lap (has: {', '.join(data['laps']) or 'none'})")
        samples = r.get("trajectory")
        if not samples:
            raise ValueError(f"{path}: the `{lap}` lap has no `trajectory` (solved before it was recorded?)")
        rows += samples
    try:
        out = {
            "positions": np.array([q["position_m"] for q in rows], dtype=np.float64),
            "velocities": np.array([q["velocity_mps"] for q in rows], dtype=np.float64),
            "thrust_dirs": np.array([q["thrust_acc_mps2"] for q in rows], dtype=np.float64),
            "next_gates": np.array([q["next_gate"] for q in rows], dtype=np.int64),
        }
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: malformed trajectory sample ({e!r})") from None
    for k in ("positions", "velocities", "thrust_dirs"):
        if out[k].shape != (len(rows), 3):
            raise ValueError(f"{path}: trajectory `{k}` has shape {out[k].shape}, expected ({len(rows)}, 3)")
    return out


def _gate_violation(prob: Problem, order: list[int], ends_p, ends_v, through_centre: bool):
    """Per gate crossing: (distance off the gate plane, distance outside the opening, wrong-way speed)."""
    c = prob.centres[order]
    ax = prob.axes[order]
    local = torch.einsum("gij,gj->gi", ax, ends_p - c)
    half = torch.zeros_like(prob.half[order]) if through_centre else prob.half[order]
    off_plane = local[:, 0].abs()
    outside = torch.relu(local[:, 1:].abs() - half).norm(dim=-1)
    backwards = torch.relu(-torch.einsum("gj,gj->g", ax[:, 0], ends_v))
    return off_plane, outside, backwards, local


def solve(prob: Problem, lap: str, through_centre: bool = False, nodes: int = 20, iterations: int = 1500,
          seed: int = 0, init_speed: float = 7.0, max_turn_rate: float | None = None) -> dict:
    """Minimum-time `lap` ("first" or "flying") from a start guess of `init_speed` [m/s] along
    the straight lines between gate centres, with `iterations` L-BFGS iterations per penalty
    stage. With `max_turn_rate` [rad/s] the thrust direction turns no faster than that (the first
    lap starts with it pointing up; the flying lap's is periodic): the free solution is solved
    first and its directions, followed as closely as the bound allows, start the bounded solve.
    Returns times, per-gate passages and the violation."""
    if max_turn_rate is not None and not (math.isfinite(max_turn_rate) and max_turn_rate > 0):
        raise ValueError(f"max_turn_rate must be finite and > 0, got {max_turn_rate}")
    result, warm = _solve(prob, lap, through_centre, nodes, iterations, seed, init_speed, None, None)
    if max_turn_rate is None:
        return result
    result, _ = _solve(prob, lap, through_centre, nodes, iterations, seed, init_speed, max_turn_rate, warm)
    return result


def _track_directions(a_free, a_max, z0, h, max_turn_rate):
    """Rotation controls (K, N, 3) and thrust logits (K, N) that follow the free solution's thrust
    accelerations `a_free` (K, N, 3) [m/s², at most `a_max`] from direction `z0`, turning at most
    `0.95 W h` per node."""
    k_seg, n, _ = a_free.shape
    mag = (a_free.norm(dim=-1) / a_max).clamp(1e-3, 1 - 1e-3)
    r = torch.zeros_like(a_free)
    z = z0.clone()
    for k in range(k_seg):
        limit = 0.95 * max_turn_rate * float(h[k])
        for j in range(n):
            d = a_free[k, j] / a_free[k, j].norm().clamp_min(1e-12)
            axis = torch.linalg.cross(z, d)
            sin = axis.norm()
            angle = float(torch.atan2(sin, (z * d).sum()))
            if sin < 1e-12 or angle < 1e-9:
                continue
            step = min(angle, limit)
            axis = axis / sin
            r[k, j] = math.atanh(step / (max_turn_rate * float(h[k]))) * axis
            z = z * math.cos(step) + torch.linalg.cross(axis, z) * math.sin(step) + axis * (axis * z).sum() * (
                1 - math.cos(step))
    return r, torch.log(mag / (1 - mag))


def _solve(prob: Problem, lap: str, through_centre: bool, nodes: int, iterations: int, seed: int,
           init_speed: float, max_turn_rate: float | None, warm: dict | None) -> tuple[dict, dict]:
    """`solve`'s work: one penalty solve, free (`max_turn_rate` None) or bounded from `warm` (the
    free solve's final variables). Returns the result and the final variables."""
    if lap not in ("first", "flying"):
        raise ValueError(f"lap must be 'first' or 'flying', got {lap!r}")
    if nodes < 4:
        raise ValueError(f"nodes must be at least 4, got {nodes}")
    if iterations < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations}")
    f64 = torch.float64
    gen = torch.Generator().manual_seed(seed)
    n_gates = prob.centres.shape[0]
    if lap == "first":
        order = list(range(n_gates))
        points = torch.cat([prob.start[None], prob.centres])
    else:
        order = list(range(1, n_gates)) + [0]
        points = torch.cat([prob.centres[:1], prob.centres[1:], prob.centres[:1]])
    seg_len = (points[1:] - points[:-1]).norm(dim=-1)
    # Start at a modest speed guess; the durations are free variables (log-parametrised).
    log_t = torch.log(seg_len / init_speed).clone().requires_grad_(True)
    u = (0.01 * torch.randn(len(order), nodes, 3, generator=gen, dtype=f64)).requires_grad_(True)
    params = [log_t, u]
    if max_turn_rate is not None:
        # `u` holds the rotations per node; `s` the thrust magnitudes (σ(0): half the bound).
        s_thrust = torch.zeros(len(order), nodes, dtype=f64, requires_grad=True)
        params.append(s_thrust)
        up = torch.tensor([0.0, 0.0, 1.0], dtype=f64)
        if lap == "flying":
            z_start = up.clone().requires_grad_(True)
            params.append(z_start)
    if lap == "flying":
        # Periodic: the lap starts on gate 1 (offset in its plane) with a free velocity.
        start_yz = torch.zeros(2, dtype=f64, requires_grad=True)
        v_start = (init_speed * prob.axes[0, 0]).clone().requires_grad_(True)
        params += [start_yz, v_start]
    if warm is not None:
        with torch.no_grad():
            log_t.copy_(warm["log_t"])
            a_free = _free_thrust(warm["u"], prob.a_max)
            if lap == "flying":
                start_yz.copy_(warm["start_yz"])
                v_start.copy_(warm["v_start"])
                z_start.copy_(a_free[-1, -1] / a_free[-1, -1].norm())
            z0 = up if lap == "first" else z_start / z_start.norm()
            r, logits = _track_directions(a_free, prob.a_max, z0, torch.exp(log_t) / nodes, max_turn_rate)
            u.copy_(r)
            s_thrust.copy_(logits)

    def start_state():
        if lap == "first":
            return prob.start, torch.zeros(3, dtype=f64)
        yz = start_yz if not through_centre else torch.zeros(2, dtype=f64)
        lim = prob.half[0]
        yz = lim * torch.tanh(yz / lim.clamp_min(1e-9)) if not through_centre else yz
        p0 = prob.centres[0] + yz[0] * prob.axes[0, 1] + yz[1] * prob.axes[0, 2]
        return p0, v_start

    def start_direction():
        if lap == "first":
            return up
        return z_start / z_start.norm()

    def thrust(t):
        if max_turn_rate is None:
            return _free_thrust(u, prob.a_max), None
        z = _rate_limited_directions(start_direction(), u, t / nodes, max_turn_rate)
        return prob.a_max * torch.sigmoid(s_thrust)[..., None] * z, z

    def terms():
        p0, v0 = start_state()
        t = torch.exp(log_t)
        acc, z = thrust(t)
        ends_p, ends_v = _rollout(p0, v0, t / nodes, acc, prob.gravity)
        off_plane, outside, backwards, local = _gate_violation(prob, order, ends_p, ends_v, through_centre)
        pen = (off_plane**2).sum() + (outside**2).sum() + (backwards**2).sum()
        if lap == "flying":
            pen = pen + ((ends_p[-1] - p0) ** 2).sum() + ((ends_v[-1] - v0) ** 2).sum()
            if z is not None:
                pen = pen + ((z[-1, -1] - start_direction()) ** 2).sum()
        return t, pen, ends_p, ends_v, local, p0, v0

    def minimise(variables, objective, iterations):
        opt = torch.optim.LBFGS(variables, lr=1.0, max_iter=iterations, history_size=50,
                                line_search_fn="strong_wolfe", tolerance_grad=1e-10, tolerance_change=1e-13)

        def closure():
            opt.zero_grad()
            loss = objective()
            loss.backward()
            return loss

        opt.step(closure)

    # Phase 1, durations fixed at the guess: the least-effort trajectory through the gates, a
    # smooth start that keeps phase 2 near the natural order of turns (no loops).
    if warm is None:
        minimise([q for q in params if q is not log_t], lambda: 1e3 * terms()[1] + 1e-4 * (u * u).sum(), 300)

    def lap_time_plus_penalty(weight: float) -> torch.Tensor:
        t, pen, *_ = terms()
        return t.sum() + weight * pen

    # Phase 2: durations free; the gate penalty's weight grows until the violation is negligible.
    for weight in (1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7):
        minimise(params, lambda: lap_time_plus_penalty(weight), iterations)  # noqa: B023 (called here)

    with torch.no_grad():
        t, pen, ends_p, ends_v, local, p0, v0 = terms()
        off_plane, outside, backwards, _ = _gate_violation(prob, order, ends_p, ends_v, through_centre)
        violation = float(torch.cat([off_plane, outside, backwards / 10.0]).max())
        if lap == "flying":
            violation = max(violation, float((ends_p[-1] - p0).norm()), float((ends_v[-1] - v0).norm() / 10.0))
        turn_rate = None
        _, z = thrust(t)
        if z is not None:
            # The fastest turn of the thrust direction between nodes [rad/s] (≤ W by construction).
            flat = torch.cat([start_direction()[None], z.reshape(-1, 3)])
            dots = (flat[1:] * flat[:-1]).sum(-1).clamp(-1.0, 1.0)
            h = (t / nodes).repeat_interleave(nodes)
            turn_rate = float((torch.acos(dots) / h).max())
            if lap == "flying":
                violation = max(violation, float((z[-1, -1] - start_direction()).norm()))
        acc, _ = thrust(t)
        samples = trajectory(order, t, p0, v0, acc, prob.gravity)
        times = torch.cumsum(t, 0)
        passages = []
        for i, g in enumerate(order):
            passages.append({
                "gate": g + 1,
                "time_s": float(times[i]),
                "speed_mps": float(ends_v[i].norm()),
                "offset_y_m": float(local[i, 1]),
                "offset_z_m": float(local[i, 2]),
            })
    final = {"log_t": log_t.detach(), "u": u.detach()}
    if lap == "flying":
        final.update(start_yz=start_yz.detach(), v_start=v_start.detach())
    return {
        "lap": lap,
        "through": "centre" if through_centre else "opening",
        "time_s": float(t.sum()),
        "thrust_to_weight": prob.twr,
        "nodes_per_segment": nodes,
        "max_turn_rate": max_turn_rate,
        "turn_rate_reached": turn_rate,
        "max_violation": violation,
        "passages": passages,
        "trajectory": samples,
    }, final


def compare(result: dict, flight: dict) -> dict:
    """Per-segment durations [s] of a policy (a `python -m slung_train.flight` result: mean
    passage times from the start) against the point mass's, for the laps both cover.

    First lap: start to gate 1, then gate k to k + 1. Flying lap: gate 1 to 2, ..., gate G to
    gate 1, from the policy's second lap (passages G to 2G; skipped when the flight was too short).
    """
    times = {int(k): v["time_s"] for k, v in flight["passages"].items()}
    out = {}
    for lap, r in result["laps"].items():
        gates = len(r["passages"])
        first = 0 if lap == "first" else gates
        idx = list(range(first, first + gates + (0 if lap == "first" else 1)))
        if not all(i in times for i in idx):
            continue
        t = [times[i] for i in idx]
        policy = [t[0]] + [b - a for a, b in zip(t, t[1:])] if lap == "first" else [b - a for a, b in zip(t, t[1:])]
        pm_t = [q["time_s"] for q in r["passages"]]
        pm = [pm_t[0]] + [b - a for a, b in zip(pm_t, pm_t[1:])]
        labels = (["start-1"] + [f"{g}-{g + 1}" for g in range(1, gates)]) if lap == "first" else (
            [f"{g}-{g + 1}" for g in range(1, gates)] + [f"{gates}-1"])
        out[lap] = [{"segment": lab, "policy_s": a, "pointmass_s": b, "lost_s": a - b}
                    for lab, a, b in zip(labels, policy, pm)]
    return out


def distance_to_opening(prob: Problem, k: int, p: torch.Tensor) -> float:
    """Distance [m] of a point to gate k's opening rectangle (zero inside it), as the race task's
    `progress_to = "opening"` measures it in eval (no training margin)."""
    local = prob.axes[k] @ (p - prob.centres[k])
    outside = torch.relu(local[1:].abs() - prob.half[k])
    return float(torch.sqrt(local[0] ** 2 + (outside ** 2).sum()))


def lap_progress(prob: Problem, offsets: dict[int, tuple[float, float]]) -> float:
    """Progress [m] a flying lap earns under the seed's passage credit (`progress_at_passage =
    "restart"`) with `progress_to = "opening"`: Σ_k d_{k+1}(x_k), from each gate's crossing point
    x_k (offsets y, z [m] in gate k's frame, for every gate index k) to the next opening. Under
    `"continuous"` every line earns `lap_progress` of the centres."""
    gates = len(prob.centres)
    total = 0.0
    for k in range(gates):
        oy, oz = offsets[k]
        x = prob.centres[k] + oy * prob.axes[k][1] + oz * prob.axes[k][2]
        total += distance_to_opening(prob, (k + 1) % gates, x)
    return total


def compare_progress(prob: Problem, result: dict, flight: dict) -> dict | None:
    """The flying lap's progress [m] under the seed's passage credit for the point mass's line and
    the policy's (its second lap's mean crossing points), and what any line earns under the
    continuous credit; None without a flying lap or a policy's second lap."""
    gates = len(prob.centres)
    flying = result["laps"].get("flying")
    passages = {int(k): v for k, v in flight["passages"].items()}
    if flying is None or not all(i in passages for i in range(gates, 2 * gates)):
        return None
    pm = {q["gate"] - 1: (q["offset_y_m"], q["offset_z_m"]) for q in flying["passages"]}
    policy = {i - gates: (passages[i]["offset_y_m"], passages[i]["offset_z_m"]) for i in range(gates, 2 * gates)}
    return {"pointmass_m": lap_progress(prob, pm), "policy_m": lap_progress(prob, policy),
            "continuous_m": lap_progress(prob, {k: (0.0, 0.0) for k in range(gates)})}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m slung_train.pointmass", description=__doc__.split("\n\n")[0])
    p.add_argument("task", help="race task: built-in name (race1, race3, ...) or task TOML path")
    p.add_argument("--through", choices=["opening", "centre"], default="opening",
                   help="pass anywhere inside each opening (default) or through its centre")
    p.add_argument("--lap", choices=["first", "flying", "both"], default="both")
    p.add_argument("--nodes", type=int, default=20, help="piecewise-constant accelerations per segment")
    p.add_argument("--iterations", type=int, default=1500,
                   help="L-BFGS iterations per penalty stage (fewer stop in worse local optima: 300 gave 6.53 s "
                        "instead of 6.19 s on race1's first lap)")
    p.add_argument("--max-turn-rate", type=float, default=None, metavar="RAD_S",
                   help="bound the turn rate of the thrust direction [rad/s] (a quad's roll/pitch rate limit: "
                        "8, or 11.3 with both axes at 8); the first lap then starts with the thrust up")
    p.add_argument("--margin", type=float, default=0.0, metavar="M",
                   help="shrink every opening by M [m] on each side (a line for training demonstrations "
                        "should keep clear of the frames: the race task's training margin plus the start "
                        "disturbance)")
    p.add_argument("--thrust-scale", type=float, default=1.0, metavar="S",
                   help="use S times the summed thrust limit (0 < S ≤ 1; the quads of race3 cannot all "
                        "thrust in parallel: their best net thrust is about 0.95 of the sum)")
    p.add_argument("--compare", default=None, metavar="FLIGHT_JSON",
                   help="a `python -m slung_train.flight --json` result: print where the policy loses time, "
                        "segment by segment")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the result as JSON")
    args = p.parse_args(argv)
    flight = None
    if args.compare:
        try:
            with open(args.compare) as f:
                flight = json.load(f)
        except (OSError, ValueError) as e:
            raise SystemExit(f"--compare {args.compare}: cannot read it ({e})") from None
        if not isinstance(flight, dict) or not isinstance(flight.get("passages"), dict):
            raise SystemExit(f"--compare {args.compare}: not a flight JSON (no `passages`)")
    if args.nodes < 4:
        raise SystemExit(f"--nodes must be at least 4, got {args.nodes}")
    if args.iterations < 1:
        raise SystemExit(f"--iterations must be at least 1, got {args.iterations}")
    if args.max_turn_rate is not None and not (math.isfinite(args.max_turn_rate) and args.max_turn_rate > 0):
        raise SystemExit(f"--max-turn-rate must be finite and > 0, got {args.max_turn_rate}")
    if not (math.isfinite(args.thrust_scale) and 0 < args.thrust_scale <= 1):
        raise SystemExit(f"--thrust-scale must be in (0, 1], got {args.thrust_scale}")
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise SystemExit(f"--margin must be finite and ≥ 0, got {args.margin}")
    torch.set_num_threads(1)
    prob = problem_from_task(args.task)
    if args.margin >= float(prob.half.min()):
        raise SystemExit(f"--margin {args.margin} m closes the smallest opening (half size {float(prob.half.min())} m)")
    prob = dataclasses.replace(prob, half=prob.half - args.margin, a_max=prob.a_max * args.thrust_scale,
                               twr=prob.twr * args.thrust_scale)
    laps = ["first", "flying"] if args.lap == "both" else [args.lap]
    result = {"task": args.task, "thrust_to_weight": prob.twr, "through": args.through, "nodes": args.nodes,
              "iterations": args.iterations, "max_turn_rate": args.max_turn_rate, "margin_m": args.margin,
              "thrust_scale": args.thrust_scale, "laps": {}}
    for lap in laps:
        r = solve(prob, lap, through_centre=args.through == "centre", nodes=args.nodes, iterations=args.iterations,
                  max_turn_rate=args.max_turn_rate)
        result["laps"][lap] = r
        rate = "" if args.max_turn_rate is None else f", thrust turning ≤ {args.max_turn_rate:g} rad/s"
        print(f"{args.task}: {lap} lap through the {'centres' if args.through == 'centre' else 'openings'}, "
              f"thrust/weight {prob.twr:.2f}{rate}: {r['time_s']:.3f} s (largest violation {r['max_violation']:.1e} m)")
        print("  gate   time [s]  speed [m/s]  offset y [m]  offset z [m]")
        for q in r["passages"]:
            print(f"  {q['gate']:>4} {q['time_s']:>10.3f} {q['speed_mps']:>12.2f} {q['offset_y_m']:>13.2f} "
                  f"{q['offset_z_m']:>13.2f}")
    if flight is not None:
        result["compare"] = {"flight": args.compare, "policy": flight.get("policy"), "segments": compare(result, flight)}
        for lap, rows in result["compare"]["segments"].items():
            print(f"  {lap} lap, segment by segment: {flight.get('policy')} against the point mass")
            print("  segment   policy [s]  point mass [s]  lost [s]")
            for row in rows:
                print(f"  {row['segment']:>7} {row['policy_s']:>12.3f} {row['pointmass_s']:>15.3f} {row['lost_s']:>9.3f}")
            print(f"  {'total':>7} {sum(r['policy_s'] for r in rows):>12.3f} {sum(r['pointmass_s'] for r in rows):>15.3f} "
                  f"{sum(r['lost_s'] for r in rows):>9.3f}")
        progress = compare_progress(prob, result, flight)
        if progress is not None:
            result["compare"]["flying_lap_progress"] = progress
            print(f"  progress per flying lap with the seed's passage credit (to the openings): point mass "
                  f"{progress['pointmass_m']:.2f} m, policy {progress['policy_m']:.2f} m; any line with "
                  f"progress_at_passage = \"continuous\": {progress['continuous_m']:.2f} m")
    if args.json:
        tmp = f"{args.json}.tmp"
        with open(tmp, "w") as f:
            json.dump(result, f, indent=2)
        os.replace(tmp, args.json)
    return result


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
