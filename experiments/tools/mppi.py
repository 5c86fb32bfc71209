"""A sampling planner (MPPI) around an exported race policy, on the exact simulator.

PPO at low action noise refines the line a policy already flies; it does not find another one
(docs/race.md). This planner searches wider, at each control step, from the true state of the
simulation (`VecEnv.snapshot` / `VecEnv.restore`): it rolls out `samples` copies of the
current state, each flying the policy plus a perturbation of its actions for the next
`horizon` control steps (smooth: knots every `knot` steps, linearly interpolated; copy 0 has
none), then the policy alone for `tail` more steps. Each copy scores the sum of its rewards
(the task's own: progress, crash penalty, lap bonus), minus `crash_cost` if it crashed. The
executed perturbation is the score-weighted mean (weights `exp((R - max R) / temperature)`),
applied to the policy's action now; the rest of the mean perturbation, shifted by one step,
seeds the next step's samples (MPPI's warm start).

What it gives:
- the planned flight's figures per episode (first lap from rest, flying laps, gates, crash),
  from the eval starts that `slung eval` uses (eval mode, the same seed gives the same starts);
- with `--dataset`, every visited observation with the executed action and the policy's own,
  an imitation target for the policy (`distill` (experiments/tools)).

    python -m mppi policies/race3.onnx --episodes 2 --seconds 8 --json out.json

The policy runs as a NumPy MLP read from the ONNX file (`slung_train.policy.OnnxPolicy`), the
graph's arithmetic in float32.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np

import slung
from slung_train.policy import NORMALIZER_EPS, Mlp, OnnxPolicy, task_file


#: The NumPy MLP (`slung_train.policy.Mlp`) and an exported policy run by it: kept under the
#: names this module gave them.
NumpyMLP = Mlp
NumpyPolicy = OnnxPolicy


def load_critic(path: str) -> tuple[NumpyMLP, float]:
    """The critic of a training checkpoint (`model_N.pt`) as a NumPy MLP, and the run's γ."""
    import torch

    ckpt = torch.load(path, map_location="cpu", weights_only=False)
    sd = ckpt.get("critic_state_dict")
    if sd is None:
        raise ValueError(f"{path}: no critic_state_dict (not a slung_train checkpoint)")
    idx = sorted({int(k.split(".")[1]) for k in sd if k.startswith("mlp.") and k.endswith(".weight")})
    layers = [(sd[f"mlp.{i}.weight"].numpy(), sd[f"mlp.{i}.bias"].numpy()) for i in idx]
    mean = sd["obs_normalizer._mean"].numpy()
    denom = sd["obs_normalizer._std"].numpy() + NORMALIZER_EPS
    gamma = 0.99
    cfg_path = os.path.join(os.path.dirname(path), "train_cfg.json")
    if os.path.exists(cfg_path):
        with open(cfg_path) as fh:
            gamma = float(json.load(fh).get("algorithm", {}).get("gamma", gamma))
    return NumpyMLP(mean, denom, layers), gamma


@dataclass(frozen=True)
class PlannerConfig:
    """MPPI settings. Actions are in the env's normalized units ([-1, 1] per entry)."""

    samples: int = 64  #: rollouts per control step (copy 0 flies the unperturbed mean)
    horizon: int = 25  #: control steps perturbed
    tail: int = 50  #: control steps of the policy alone after the perturbed ones
    knot: int = 5  #: control steps between the perturbation's knots
    sigma: float = 0.15  #: std of the knots' perturbation, normalized action units
    temperature: float = 1.0  #: of the score weights, in reward units
    crash_cost: float = 100.0  #: extra cost of a sample that crashes, in reward units
    #: 1: seed each step's samples with the last plan, shifted; 0: plan afresh at every step;
    #: 2: with the offset of the action just flown from the policy's, held over the horizon
    #: (the plan then carries only what the previous action shows)
    warm_start: int = 1
    iterations: int = 1  #: MPPI updates of the plan per control step, each from the one before
    antithetic: int = 0  #: 1: the perturbations come in pairs ±z, so their plain mean is zero
    danger_average: int = 1  #: where the unperturbed sample crashes, average this many independent plans

    def validate(self) -> None:
        if self.warm_start not in (0, 1, 2):
            raise ValueError(f"planner warm_start must be 0, 1 or 2, got {self.warm_start}")
        if self.antithetic not in (0, 1):
            raise ValueError(f"planner antithetic must be 0 or 1, got {self.antithetic}")
        for name in ("samples", "horizon", "knot", "iterations", "danger_average"):
            if getattr(self, name) < 1:
                raise ValueError(f"planner {name} must be >= 1, got {getattr(self, name)}")
        if self.tail < 0:
            raise ValueError(f"planner tail must be >= 0, got {self.tail}")
        for name in ("sigma", "temperature"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"planner {name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.crash_cost) and self.crash_cost >= 0):
            raise ValueError(f"planner crash_cost must be finite and >= 0, got {self.crash_cost}")


def _smooth_noise(rng: np.random.Generator, cfg: PlannerConfig, act_dim: int) -> np.ndarray:
    """(samples, horizon, act_dim) perturbations: Gaussian knots, linearly interpolated."""
    knots = cfg.horizon // cfg.knot + 2
    z = rng.normal(0.0, cfg.sigma, size=(cfg.samples, knots, act_dim)).astype(np.float32)
    if cfg.antithetic:
        m = (cfg.samples - 1) // 2  # sample 0 is the unperturbed mean; an odd one out stays drawn
        z[1 + m:1 + 2 * m] = -z[1:1 + m]
    t = np.arange(cfg.horizon, dtype=np.float32) / cfg.knot
    i0 = np.floor(t).astype(int)
    f = (t - i0)[None, :, None]
    out = (1 - f) * z[:, i0] + f * z[:, i0 + 1]
    out[0] = 0.0
    return out


class Planner:
    """MPPI over `samples` copies of one env (see the module doc)."""

    def __init__(self, policy: NumpyPolicy, task: str, cfg: PlannerConfig, seed: int = 0,
                 critic: tuple[NumpyMLP, float] | None = None, plan_training: bool = False):
        """`task` is the task the samples fly; with `plan_training` every sample's episode
        counts as a training one, so that task's training gate margin applies to the plan."""
        cfg.validate()
        self.plan_training = plan_training
        self.policy, self.cfg = policy, cfg
        self.critic, self.gamma = critic if critic is not None else (None, 1.0)
        self.env = slung.VecEnv(task, num_envs=cfg.samples, seed=seed, threads=1, mode="eval", auto_reset=False)
        if self.env.num_obs < policy.obs_dim or self.env.num_actions != policy.act_dim:
            raise ValueError(
                f"policy sizes (obs {policy.obs_dim}, actions {policy.act_dim}) do not fit the task's "
                f"({self.env.num_obs}, {self.env.num_actions})"
            )
        self.rng = np.random.default_rng(seed)
        self.plan = np.zeros((cfg.horizon, policy.act_dim), np.float32)

    def reset_plan(self) -> None:
        self.plan[:] = 0.0

    def flown(self, action: np.ndarray, base: np.ndarray) -> None:
        """Tells the planner what the step flew (`action`) and the policy's own action there
        (`base`); with `warm_start` 2 their offset, clipped as the env clips the action, seeds
        the next step's plan at every step of the horizon."""
        if self.cfg.warm_start == 2:
            self.plan[:] = np.clip(action, -1.0, 1.0) - base

    def scores(self, snap, delta: np.ndarray, crashed_out: np.ndarray | None = None) -> np.ndarray:
        """Score of each sample from `snap` with perturbations `delta` (samples, H, A): the
        discounted sum of its rewards, plus the critic's value of its last state (when a critic
        is given and the sample did not crash), minus `crash_cost` if it crashed. Which samples
        crashed is written into `crashed_out` (samples,) when given."""
        env, cfg = self.env, self.cfg
        if self.plan_training:
            snap = snap.with_training(True)
        env.restore(list(range(cfg.samples)), snap)
        ret = np.zeros(cfg.samples)
        crashed = np.zeros(cfg.samples, bool)
        disc = 1.0
        od = self.policy.obs_dim  # a task's extra terms come after its own layout
        for h in range(cfg.horizon + cfg.tail):
            a = self.policy(env.observations()[:, :od])
            if h < cfg.horizon:
                a = a + delta[:, h]
            env.step(np.ascontiguousarray(a, dtype=np.float32))
            ret += disc * env.rewards()
            disc *= self.gamma
            crashed |= env.terminated().astype(bool)
        if self.critic is not None:
            ret += disc * np.where(crashed, 0.0, self.critic(env.observations()[:, :self.critic.obs_dim])[:, 0])
        if crashed_out is not None:
            crashed_out[:] = crashed
        return ret - cfg.crash_cost * crashed

    def _update(self, snap, start: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, bool]:
        """`iterations` MPPI updates of the plan `start` at `snap`: the new plan, the summed gain
        of the best sample over the unperturbed one, the last update's weights and scores, and
        whether the first update's unperturbed sample crashed."""
        cfg = self.cfg
        best, gain = start, 0.0
        crashed = np.zeros(cfg.samples, bool)
        nominal_crashed = False
        for it in range(cfg.iterations):
            noise = _smooth_noise(self.rng, cfg, self.policy.act_dim)
            delta = best[None] + noise
            delta[0] = best
            r = self.scores(snap, delta, crashed)
            if it == 0:
                nominal_crashed = bool(crashed[0])
            w = np.exp((r - r.max()) / cfg.temperature)
            w /= w.sum()
            best = np.tensordot(w, delta, axes=1).astype(np.float32)
            gain += float(r.max() - r[0])
        return best, gain, w, r, nominal_crashed

    def act(self, snap, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """The planned action at `snap` (whose observation is `obs`), the policy's own, and stats.
        Where the unperturbed sample crashed and `danger_average` > 1, the plan is the mean of
        that many independent updates from the same start (less sampling noise where it matters)."""
        cfg = self.cfg
        start = self.plan.copy()
        best, gain, w, r, nominal_crashed = self._update(snap, start)
        if nominal_crashed and cfg.danger_average > 1:
            plans = [best] + [self._update(snap, start)[0] for _ in range(cfg.danger_average - 1)]
            best = np.mean(plans, axis=0).astype(np.float32)
        base = self.policy(obs[None, :self.policy.obs_dim])[0]
        action = base + best[0]
        if cfg.warm_start == 1:
            self.plan[:-1] = best[1:]
            self.plan[-1] = 0.0
        stats = {"gain": gain, "ess": float(1.0 / np.sum(w * w)), "nominal": float(r[0]),
                 "nominal_crashed": nominal_crashed}
        return action.astype(np.float32), base, stats


def plan_episode(planner: Planner, task: str, start, seconds: float, dataset: list | None = None, log=None,
                 policy_share: float = 0.0, rng: np.random.Generator | None = None,
                 student: NumpyMLP | None = None) -> dict:
    """Flies one episode of `task` from snapshot `start` with the planner for `seconds` (or
    until it ends). With `policy_share` > 0, that share of the steps (drawn with `rng`) flies
    the action of `student` (default: the planner's own policy) instead of the planned one,
    while the dataset still records the planned one: the states then come from nearer the
    student's own flight (DAgger's mixture)."""
    runner = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    runner.restore(0, start)
    planner.reset_plan()
    steps = int(round(seconds / runner.control_dt))
    last_laps = 0
    crash = False
    gains, ess = [], []
    gate_times: list[float] = []
    for k in range(steps):
        snap = runner.snapshot(0)
        obs = runner.observations()[0].copy()
        action, base, st = planner.act(snap, obs)
        gains.append(st["gain"])
        ess.append(st["ess"])
        flown = action
        if policy_share > 0 and rng.random() < policy_share:
            flown = base if student is None else student(obs[None])[0]
        planner.flown(flown, base)
        if dataset is not None:
            dataset.append((obs, action, base, snap.time, snap.next_gate, st["nominal_crashed"], flown))
        runner.step(np.ascontiguousarray(flown[None], dtype=np.float32))
        s = runner.snapshot(0)
        if s.gates_passed > len(gate_times):
            gate_times.append(round(s.time, 3))
        if s.laps > last_laps:
            last_laps = s.laps
            if log:
                log(f"  lap {s.laps} at {s.time:.3f} s (first lap {s.first_lap_time:.3f} s)")
        if runner.terminated()[0]:
            crash = True
            break
        if runner.truncated()[0]:
            break
    s = runner.snapshot(0)
    return {
        "steps": k + 1,
        "time_s": s.time,
        "gates_passed": s.gates_passed,
        "laps": s.laps,
        "first_lap_s": None if math.isnan(s.first_lap_time) else s.first_lap_time,
        "crashed": crash,
        "mean_gain": float(np.mean(gains)) if gains else 0.0,
        "mean_ess": float(np.mean(ess)) if ess else 0.0,
        "gate_times_s": gate_times,
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m mppi", description=__doc__.split("\n\n")[0])
    ap.add_argument("policy", help="exported ONNX policy (its task is read from the metadata unless --task)")
    ap.add_argument("--task", help="task file or built-in name (default: the policy's own)")
    ap.add_argument("--episodes", type=int, default=2, help="eval starts to fly (episode i = eval episode i)")
    ap.add_argument("--first", type=int, default=0, help="index of the first eval start")
    ap.add_argument("--seed", type=int, default=0, help="eval seed (the starts) and planner seed")
    ap.add_argument("--seconds", type=float, default=8.0, help="length of each planned flight [s]")
    for f in PlannerConfig.__dataclass_fields__.values():
        ap.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    ap.add_argument("--policy-share", type=float, default=0.0,
                    help="share of the steps that fly the policy's (or --student's) action; the planned one is still recorded")
    ap.add_argument("--student", help="ONNX policy whose actions --policy-share steps fly (DAgger); default the policy")
    ap.add_argument("--plan-task", help="task the samples fly, as training episodes (e.g. one with train_gate_margin_m "
                    "> 0: the plan keeps that far from the frames); default the flown task")
    ap.add_argument("--critic", help="training checkpoint (.pt) whose critic values each sample's last state")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--dataset", help="write the visited observations and actions here (.npz)")
    args = ap.parse_args(argv)
    cfg = PlannerConfig(**{f: getattr(args, f) for f in PlannerConfig.__dataclass_fields__})
    if not 0.0 <= args.policy_share <= 1.0:
        ap.error(f"--policy-share must be in [0, 1], got {args.policy_share}")
    if args.episodes < 1 or args.first < 0 or not args.seconds > 0:
        ap.error("--episodes must be >= 1, --first >= 0 and --seconds > 0")
    policy = NumpyPolicy(args.policy)
    spec = contextlib.nullcontext(args.task) if args.task else task_file(policy.task_spec)
    with spec as task:
        critic = load_critic(args.critic) if args.critic else None
        planner = Planner(policy, args.plan_task or task, cfg, seed=args.seed, critic=critic,
                          plan_training=args.plan_task is not None)
        starts = slung.VecEnv(task, num_envs=args.first + args.episodes, seed=args.seed, threads=1, mode="eval", auto_reset=False)
        dataset: list | None = [] if args.dataset else None
        mix_rng = np.random.default_rng(args.seed + 1)
        student = NumpyPolicy(args.student) if args.student else None
        if student is not None and (student.obs_dim, student.act_dim) != (starts.num_obs, starts.num_actions):
            raise ValueError(f"--student {args.student} takes (obs {student.obs_dim}, actions {student.act_dim}), "
                             f"the task gives ({starts.num_obs}, {starts.num_actions})")
        episodes = []
        for e in range(args.first, args.first + args.episodes):
            t0 = time.time()
            fig = plan_episode(planner, task, starts.snapshot(e), args.seconds, dataset, log=lambda m: print(m, flush=True),
                               policy_share=args.policy_share, rng=mix_rng, student=student)
            fig["episode"] = e
            fig["wall_s"] = round(time.time() - t0, 1)
            episodes.append(fig)
            print(json.dumps(fig), flush=True)
            if args.dataset:
                save_dataset(args.dataset, dataset, episodes)
    firsts = [f["first_lap_s"] for f in episodes if f["first_lap_s"] is not None]
    out = {
        "policy": args.policy,
        "student": args.student,
        "policy_share": args.policy_share,
        "planner": asdict(cfg),
        "seed": args.seed,
        "episodes": episodes,
        "first_lap_s": {"best": min(firsts) if firsts else None, "mean": float(np.mean(firsts)) if firsts else None},
        "crashes": sum(f["crashed"] for f in episodes),
    }
    print(json.dumps({k: out[k] for k in ("first_lap_s", "crashes")}))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return out


def save_dataset(path: str, dataset: list, episodes: list[dict]) -> None:
    """Writes the visited steps (atomically) as .npz: `obs` (N, obs_dim), `action` (planned),
    `policy_action` (the policy's own), `time` [s since the episode start], `next_gate`,
    `episode` (index into `episodes`), `crashed` (1 for the steps of episodes that crashed),
    `nominal_crashed` (1 where the first update's unperturbed sample, the plan carried in or,
    planning afresh, the policy alone, crashed within the horizon), `flown_action` (what the
    step flew: the planned action, or with `--policy-share` at times the student's)."""
    obs, act, base, t, gate, nom, flown = (np.stack(c) for c in zip(*dataset))
    ep = np.concatenate([np.full(f["steps"], i) for i, f in enumerate(episodes)])
    crashed = np.array([episodes[i]["crashed"] for i in ep], np.uint8)
    tmp = path + ".tmp.npz"
    np.savez(tmp, obs=obs, action=act, policy_action=base, time=t, next_gate=gate, episode=ep, crashed=crashed,
             nominal_crashed=nom.astype(np.uint8), flown_action=flown)
    os.replace(tmp, path)


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
