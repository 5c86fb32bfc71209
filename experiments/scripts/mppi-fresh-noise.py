"""How large the state's own correction is when the planner plans afresh, against its sampling noise.

Flies the fresh-plan MPPI (`--warm-start 0`, one update; the settings of experiments/notes/race-diary.md, "Fresh
plans around the distilled policy") around `bc4` (policies/checkpoints/race3-bc4.onnx) from the
first eval start of seed 100 for 6 s. At every 25th step it plans four more times from the same
state, with plain and with antithetic draws, and prints per kind the mean over those states of
the variance across the draws and of the squared difference between the draws' mean and the
policy's own action (clipped actions, normalized units, mean over the 12 entries). The state's
own correction squared is about the second minus a quarter of the first.

    PYTHONPATH=python/train python experiments/scripts/mppi-fresh-noise.py [POLICY.onnx]
"""

from __future__ import annotations

import sys

import numpy as np

import slung
from slung_train import mppi
from slung_train.onnx_import import task_file

POLICY = sys.argv[1] if len(sys.argv) > 1 else "policies/checkpoints/race3-bc4.onnx"
CRITIC = "runs/race3an-03/model_400.pt"


def main() -> None:
    pol = mppi.NumpyPolicy(POLICY)
    critic = mppi.load_critic(CRITIC)
    kinds = {"plain": 0, "antithetic": 1}
    with task_file(pol.task_spec) as task:
        planners = {
            k: mppi.Planner(pol, task, mppi.PlannerConfig(samples=256, horizon=50, knot=10, sigma=0.3, tail=25,
                                                          warm_start=0, antithetic=a), seed=i, critic=critic)
            for i, (k, a) in enumerate(kinds.items())
        }
        starts = slung.VecEnv(task, num_envs=1, seed=100, threads=1, mode="eval", auto_reset=False)
        run = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    run.restore(0, starts.snapshot(0))
    rows: dict[str, list[tuple[float, float]]] = {k: [] for k in kinds}
    for step in range(300):
        snap, obs = run.snapshot(0), run.observations()[0].copy()
        if step % 25 == 24:
            for k, p in planners.items():
                draws = []
                for _ in range(4):
                    a, base, _ = p.act(snap, obs)
                    draws.append(np.clip(a, -1, 1))
                acts, base = np.array(draws), np.clip(base, -1, 1)
                var = ((acts - acts.mean(0)) ** 2).sum(0).mean() / 3
                rows[k].append((var, ((acts.mean(0) - base) ** 2).mean()))
        a, _, _ = planners["plain"].act(snap, obs)
        run.step(a[None])
        if run.terminated()[0]:
            print(f"crashed at step {step}")
            break
    for k, v in rows.items():
        var, diff = np.array(v).mean(0)
        print(f"{k:>10}: across draws {var:.5f}, draws' mean against the policy {diff:.5f}, "
              f"the state's own correction about {diff - var / 4:.5f} ({len(v)} states)")


if __name__ == "__main__":
    main()
