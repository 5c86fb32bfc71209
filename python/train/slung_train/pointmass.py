"""Minimum-time laps of a point mass on a race task's track: the bound a policy is measured against.

The point mass has the task's total mass and the sum of its quads' thrust limits; its thrust may
point anywhere (no attitude, no rate limit, no payload swing, no drag). It must cross each gate's
plane in the passing direction, inside the opening (or exactly through the centre with
`--through centre`), in order. Two laps are solved:

- `first`: from the track's start position at rest through every gate once, ending at the last
  gate (the eval's "first lap from rest");
- `flying`: a periodic lap from gate 1 back to gate 1 (the eval's flying lap).

Method: each segment between gates has its own duration and `--nodes` piecewise-constant
accelerations (thrust acceleration bounded by construction: `a_max tanh|u| u/|u|`), integrated
exactly. The gate conditions are penalties whose weight grows in stages to 1e7 while L-BFGS
minimises the lap time; the result reports the largest remaining violation [m]. A solution is a
feasible trajectory up to that violation, so its time is an upper bound on the optimum of the
discretised problem (a local optimum: the problem is not convex in the durations).

    python -m slung_train.pointmass race1 --json out.json
    python -m slung_train.pointmass configs/race3_opening.toml --through centre
    python -m slung_train.pointmass race1 --compare docs/results/flight_race1.json
"""

from __future__ import annotations

import argparse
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


def _rollout(p0, v0, dts, u, a_max, g):
    """Positions and velocities [m, m/s, world] at the segment ends.

    `dts` (K,) step length per segment [s]; `u` (K, N, 3) unbounded controls. Exact for
    piecewise-constant accelerations; vectorised over the nodes of a segment."""
    norm = torch.sqrt((u * u).sum(-1, keepdim=True) + 1e-12)
    acc = a_max * torch.tanh(norm) * u / norm
    acc = acc - torch.tensor([0.0, 0.0, g], dtype=u.dtype)
    p, v = p0, v0
    ends_p, ends_v = [], []
    for k in range(u.shape[0]):
        dt, a = dts[k], acc[k]
        cum = torch.cumsum(a, 0)
        step = v * dt + dt * dt * (cum - a) + 0.5 * dt * dt * a
        p, v = p + step.sum(0), v + dt * cum[-1]
        ends_p.append(p)
        ends_v.append(v)
    return torch.stack(ends_p), torch.stack(ends_v)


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
          seed: int = 0, init_speed: float = 7.0) -> dict:
    """Minimum-time `lap` ("first" or "flying") from a start guess of `init_speed` [m/s] along
    the straight lines between gate centres, with `iterations` L-BFGS iterations per penalty
    stage. Returns times, per-gate passages and the violation."""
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
    if lap == "flying":
        # Periodic: the lap starts on gate 1 (offset in its plane) with a free velocity.
        start_yz = torch.zeros(2, dtype=f64, requires_grad=True)
        v_start = (init_speed * prob.axes[0, 0]).clone().requires_grad_(True)
        params += [start_yz, v_start]

    def start_state():
        if lap == "first":
            return prob.start, torch.zeros(3, dtype=f64)
        yz = start_yz if not through_centre else torch.zeros(2, dtype=f64)
        lim = prob.half[0]
        yz = lim * torch.tanh(yz / lim.clamp_min(1e-9)) if not through_centre else yz
        p0 = prob.centres[0] + yz[0] * prob.axes[0, 1] + yz[1] * prob.axes[0, 2]
        return p0, v_start

    def terms():
        p0, v0 = start_state()
        t = torch.exp(log_t)
        ends_p, ends_v = _rollout(p0, v0, t / nodes, u, prob.a_max, prob.gravity)
        off_plane, outside, backwards, local = _gate_violation(prob, order, ends_p, ends_v, through_centre)
        pen = (off_plane**2).sum() + (outside**2).sum() + (backwards**2).sum()
        if lap == "flying":
            pen = pen + ((ends_p[-1] - p0) ** 2).sum() + ((ends_v[-1] - v0) ** 2).sum()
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
    return {
        "lap": lap,
        "through": "centre" if through_centre else "opening",
        "time_s": float(t.sum()),
        "thrust_to_weight": prob.twr,
        "nodes_per_segment": nodes,
        "max_violation": violation,
        "passages": passages,
    }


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
    torch.set_num_threads(1)
    prob = problem_from_task(args.task)
    laps = ["first", "flying"] if args.lap == "both" else [args.lap]
    result = {"task": args.task, "thrust_to_weight": prob.twr, "through": args.through, "nodes": args.nodes,
              "iterations": args.iterations, "laps": {}}
    for lap in laps:
        r = solve(prob, lap, through_centre=args.through == "centre", nodes=args.nodes, iterations=args.iterations)
        result["laps"][lap] = r
        print(f"{args.task}: {lap} lap through the {'centres' if args.through == 'centre' else 'openings'}, "
              f"thrust/weight {prob.twr:.2f}: {r['time_s']:.3f} s (largest violation {r['max_violation']:.1e} m)")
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
