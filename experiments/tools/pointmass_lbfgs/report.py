"""A policy's flight against the point-mass line: time lost per segment, and the progress a flying
lap earns under the race task's passage credit."""

from __future__ import annotations

import torch

from pointmass_lbfgs.problem import Problem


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
