"""Probe: how far does the payload path of a recorded race lap move when the same actions are
replayed open loop with the integration step refined? (issue 23; a first look.)

    PYTHONPATH=python/train ~/.cache/slung/venv/bin/python experiments/scripts/convergence_probe.py policies/race3.onnx 6.0

Flies the policy for SECONDS (default 7) in one eval env (seed 0) at the task's own substeps,
records its actions, replays them open loop at 1, 2, 4, … 64 times the substeps, and prints the
largest distance of each payload path from the finest one and from the one 4× finer.
"""
import re, sys
import numpy as np
import slung
from slung_train.policy import OnnxPolicy, task_file

pol = OnnxPolicy(sys.argv[1])
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 7.0
base = int(re.search(r"substeps = (\d+)", pol.task_spec).group(1))

def env_for(substeps):
    with task_file(pol.task_spec) as f:
        return slung.VecEnv(f, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False,
                            overrides=[f"sim.substeps={substeps}"])

env = env_for(base)
steps = int(round(seconds / env.control_dt))
acts, path = [], []
for t in range(steps):
    a = pol(env.observations().copy()).astype(np.float32)
    acts.append(a)
    env.step(a)
    path.append(env.snapshot(0).state[:3].copy())
    if env.terminated()[0] or env.truncated()[0]:
        break
print(f"recorded {len(acts)} steps at substeps {base}; laps {env.snapshot(0).laps}, first lap {env.snapshot(0).first_lap_time:.3f}")
paths = {}
for k in [1, 2, 4, 8, 16, 32, 64]:
    e = env_for(base * k)
    p = []
    for a in acts:
        e.step(a)
        p.append(e.snapshot(0).state[:3].copy())
    paths[base * k] = np.array(p)
ref = paths[base * 64]
for h in sorted(paths):
    d = np.linalg.norm(paths[h] - ref, axis=1)
    nxt = paths.get(h * 4)
    d4 = np.linalg.norm(paths[h] - nxt, axis=1).max() if nxt is not None else float('nan')
    print(f"substeps {h:4d} (dt {env.control_dt/h*1000:.3f} ms): max |p - p_ref| {d.max()*100:8.3f} cm; max |p - p_(4x finer)| {d4*100:8.3f} cm; final {d[-1]*100:.3f} cm")
