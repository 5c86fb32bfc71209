"""The minimum-time lap of a point mass through a track's gates (see `pointmass_lbfgs`):
the controls, their exact integration, the gate penalties and the L-BFGS stages."""

from __future__ import annotations

import math

import torch

from pointmass_lbfgs.problem import Problem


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
