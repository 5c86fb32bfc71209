"""How much of the planner's action is the state's, and how much the plan it carries.

Flies the MPPI planner around the PPO race3 (`race3n-b` 31900, shipped before the ES stage)
from the first eval start of seed 100 (the settings of experiments/notes/race-diary.md, "A planner on the simulator, distilled") for 6 s. At every 25th step
it plans four more times from the same state with other random draws, once with the plan it
carries and once with a fresh (zero) plan, and prints the mean squared differences of the
clipped actions (normalized units, mean over the 12 entries): across the draws (sampling
noise), carried against fresh plan, and planned against the policy's own action.

    PYTHONPATH=python/train python experiments/scripts/mppi-label-consistency.py
"""

from __future__ import annotations

import numpy as np

import slung
from slung_train import mppi
from slung_train.onnx_import import task_file

POLICY = "policies/checkpoints/race3n-b_31900.onnx"
CRITIC = "runs/race3an-03/model_400.pt"


def main() -> np.ndarray:
    pol = mppi.NumpyPolicy(POLICY)
    cfg = mppi.PlannerConfig(samples=256, horizon=50, knot=10, sigma=0.3, tail=25)
    with task_file(pol.task_spec) as task:
        planner = mppi.Planner(pol, task, cfg, seed=0, critic=mppi.load_critic(CRITIC))
        starts = slung.VecEnv(task, num_envs=1, seed=100, threads=1, mode="eval", auto_reset=False)
        run = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    run.restore(0, starts.snapshot(0))
    kept = []
    for k in range(300):
        snap, obs = run.snapshot(0), run.observations()[0].copy()
        if k % 25 == 24:
            kept.append((snap, obs, planner.plan.copy()))
        action, _, _ = planner.act(snap, obs)
        run.step(action[None])
    rows = []
    for snap, obs, plan in kept:
        actions = {}
        for name, start_plan in (("carried", plan), ("fresh", np.zeros_like(plan))):
            draws = []
            for s in range(4):
                planner.rng = np.random.default_rng(1000 + s)
                planner.plan[:] = start_plan
                action, base, _ = planner.act(snap, obs)
                draws.append(np.clip(action, -1, 1))
            actions[name] = np.array(draws)
        carried, fresh = actions["carried"], actions["fresh"]
        row = (
            float(np.mean(carried.var(axis=0))),
            float(np.mean((carried.mean(0) - fresh.mean(0)) ** 2)),
            float(np.mean((carried.mean(0) - np.clip(base, -1, 1)) ** 2)),
        )
        rows.append(row)
        print(f"t = {snap.time:4.2f} s, next gate {snap.next_gate + 1}: across draws {row[0]:.4f}, "
              f"carried against fresh plan {row[1]:.4f}, planned against the policy {row[2]:.4f}")
    mean = np.mean(rows, axis=0)
    print(f"mean: across draws {mean[0]:.4f}, carried against fresh plan {mean[1]:.4f}, "
          f"planned against the policy {mean[2]:.4f}")
    return mean


if __name__ == "__main__":
    main()
