"""How a race policy flies: where the payload crosses each gate, and how it uses its thrust.

`slung eval` reports lap times; this says where they come from. It rolls out an exported ONNX
policy (deterministic, as `slung eval` does) in the Rust env in eval mode, and prints

- per gate: the mean time of the first passage from the start, the payload speed there, and
  where the payload crossed the gate plane, as the offset from the centre along the gate's
  y and z axes [m] (the opening's half size is 0.75 m on Split-S);
- per quad: the mean commanded collective thrust as a fraction of its maximum and the share of
  steps at the maximum;
- the thrust alignment |Σ f_i b3_i| / Σ f_i (1 when all quads push the same way; less when
  their thrusts partly cancel inside the formation) and the mean net thrust over the total
  weight, against the largest possible value (the thrust-to-weight ratio).

The policy runs in NumPy (`slung_train.policy.OnnxPolicy`). Everything is read off the
observation (race layout, `slung_tasks::race`): the gate frame from its four corners, the quad
thrust axes from the rotation matrices. The thrust is the commanded collective; the motor mixer
may give up some of it to keep the commanded moment.

    python -m slung_train.flight policies/race3.onnx --episodes 4
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
import tomllib

import slung
from slung_train.policy import OnnxPolicy, task_file


def _gate_frame(obs: np.ndarray):
    """Gate centre relative to the payload and the gate axes (n, y, z), from the corners."""
    c = obs[:, :12].reshape(-1, 4, 3).astype(np.float64)
    centre = c.mean(axis=1)
    y = c[:, 0] - c[:, 1]
    z = c[:, 0] - c[:, 3]
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    n = np.cross(y, z)
    return centre, n, y, z


def fly(policy_path: str, task: str | None, episodes: int, seed: int, seconds: float | None) -> dict:
    """Rolls out the policy and returns the figures described in the module doc."""
    act = OnnxPolicy(policy_path)
    if task is None:
        text = act.task_spec
        cfg = tomllib.loads(text)
        with task_file(text) as path:
            env = slung.VecEnv(path, num_envs=episodes, seed=seed, threads=1, mode="eval", auto_reset=False)
    else:
        cfg = tomllib.loads(open(task).read()) if task.endswith(".toml") else {}
        env = slung.VecEnv(task, num_envs=episodes, seed=seed, threads=1, mode="eval", auto_reset=False)
    n = env.num_actions // 4
    if env.num_obs < 15 + 15 * n:
        raise ValueError(f"{policy_path}: observation of {env.num_obs} values is not a race layout")
    sys_name = cfg.get("system", env.task_name)
    weight = env.total_mass_kg * env.gravity_mps2  # N
    max_thrust = env.max_quad_thrust_n  # N per quad
    steps = env.max_episode_length if seconds is None else int(round(seconds / env.control_dt))
    obs = np.array(env.reset())
    alive = np.ones(episodes, dtype=bool)
    gate_idx = np.zeros(episodes, dtype=int)
    passages: dict[int, list[tuple[float, float, float, float]]] = {}
    thrust, at_max, align, net = [], [], [], []
    for step in range(steps):
        a = np.clip(act(obs), -1.0, 1.0)
        f = (a[:, 3::4].astype(np.float64) + 1.0) / 2.0 * max_thrust
        b3 = np.stack([obs[:, 15 + 15 * i + np.array([2, 5, 8])] for i in range(n)], axis=1).astype(np.float64)
        force = np.linalg.norm((f[:, :, None] * b3).sum(axis=1), axis=1)
        live = alive.copy()
        thrust.append(f[live] / max_thrust)
        at_max.append(a[live][:, 3::4] > 0.98)
        align.append(force[live] / np.maximum(f[live].sum(axis=1), 1e-9))
        net.append(force[live] / weight)
        centre, nrm, ya, za = _gate_frame(obs)
        env.step(a)
        new = np.array(env.observations())
        terminated = np.asarray(env.terminated(), dtype=bool)
        done = terminated | np.asarray(env.truncated(), dtype=bool)
        new_centre = new[:, :12].reshape(-1, 4, 3).mean(axis=1)
        # The next gate changed when its corners jumped by more than the payload can move.
        moved = np.linalg.norm(new_centre - centre, axis=1)
        speed = np.maximum(np.linalg.norm(obs[:, 12:15], axis=1), np.linalg.norm(new[:, 12:15], axis=1))
        for e in np.nonzero(live & ~terminated & (moved > speed * env.control_dt + 0.3))[0]:
            rel = -centre[e]  # payload relative to the old gate centre, before the step
            v = 0.5 * (obs[e, 12:15] + new[e, 12:15])
            vn = float(v @ nrm[e])
            t = -float(rel @ nrm[e]) / vn if vn > 1e-6 else 0.0
            hit = rel + t * v
            passages.setdefault(int(gate_idx[e]), []).append(
                (step * env.control_dt + t, float(np.linalg.norm(v)), float(hit @ ya[e]), float(hit @ za[e]))
            )
            gate_idx[e] += 1
        alive &= ~done
        obs = new
        if not alive.any():
            break
    th = np.concatenate(thrust)
    mx = np.concatenate(at_max)
    first = {}
    for k in sorted(passages):
        rows = np.array(passages[k])
        first[k] = {
            "count": int(len(rows)),
            "time_s": float(rows[:, 0].mean()),
            "speed_mps": float(rows[:, 1].mean()),
            "offset_y_m": float(rows[:, 2].mean()),
            "offset_z_m": float(rows[:, 3].mean()),
            "offset_abs_m": float(np.abs(rows[:, 2:4]).max(axis=1).mean()),
        }
    return {
        "policy": policy_path,
        "system": sys_name,
        "episodes": episodes,
        "seed": seed,
        "passages": {str(k): v for k, v in first.items()},
        "thrust_fraction": [float(v) for v in th.mean(axis=0)],
        "thrust_at_max": [float(v) for v in mx.mean(axis=0)],
        "thrust_alignment": float(np.concatenate(align).mean()),
        "net_thrust_to_weight": float(np.concatenate(net).mean()),
        "max_thrust_to_weight": n * max_thrust / weight,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m slung_train.flight", description=__doc__.split("\n\n")[0])
    p.add_argument("policy", help="exported ONNX race policy")
    p.add_argument("--task", help="task (built-in name or TOML); default: the policy's metadata")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, help="roll out this long (default: the eval episode)")
    p.add_argument("--passages", type=int, default=14, help="print the first P gate passages")
    p.add_argument("--json", help="also write the figures here")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be at least 1, got {args.episodes}")
    if not os.path.isfile(args.policy):
        p.error(f"policy `{args.policy}` not found")
    r = fly(args.policy, args.task, args.episodes, args.seed, args.seconds)
    print(f"{r['policy']}: {r['episodes']} episodes, seed {r['seed']}")
    print("passage  episodes  time s  speed m/s  offset y m  offset z m  max(|y|,|z|) m  (means over episodes)")
    for k, g in ((int(k), g) for k, g in r["passages"].items()):
        if k >= args.passages:
            break
        print(
            f"  {k:5d} {g['count']:9d} {g['time_s']:7.2f} {g['speed_mps']:10.1f}"
            f" {g['offset_y_m']:+11.2f} {g['offset_z_m']:+11.2f} {g['offset_abs_m']:15.2f}"
        )
    for i, (f, m) in enumerate(zip(r["thrust_fraction"], r["thrust_at_max"])):
        print(f"quad {i}: thrust {f:.2f} of max on average, at max in {m:.0%} of steps")
    print(
        f"thrust alignment {r['thrust_alignment']:.3f}; net thrust / weight {r['net_thrust_to_weight']:.2f}"
        f" on average (at most {r['max_thrust_to_weight']:.2f})"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(r, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
