"""Train a slung task with rsl-rl's PPO (`OnPolicyRunner`) on the Rust vectorized env.

    python -m slung_train.train --task hover1 --iterations 300 --envs 100 --seed 0 \\
        --out runs/hover1 --threads 1 --export policies/hover1.onnx
    python -m slung_train.train --resume runs/hover1/model_299.pt --iterations 200

Writes into `--out`: TensorBoard event files (rsl-rl's logger), checkpoints `model_<it>.pt`
(atomically: a temporary file then `os.replace`), `task.toml` (the full task), `train_cfg.json`
(the rsl-rl configuration), `train_summary.json` (timings, final reward) and, unless
`--export` names another path, `policy.onnx` (see `slung_train.export`).

Checkpoints are rsl-rl checkpoints with `infos["slung"]` added (task TOML, sizes, the rsl-rl
configuration, the command line), enough to rebuild and export the actor alone.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner

from slung_train.env import SlungVecEnv
from slung_train.export import INFOS_KEY, default_file_mode, export_onnx


def make_train_cfg(args: argparse.Namespace) -> dict[str, Any]:
    """The rsl-rl-lib 5.5.1 runner configuration (keys as `OnPolicyRunner`/`PPO` read them)."""
    hidden = list(args.hidden)
    return {
        "num_steps_per_env": args.steps_per_env,
        "save_interval": args.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "check_for_nan": True,
        "logger": "tensorboard",
        "run_name": Path(args.out).name,
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": args.epochs,
            "num_mini_batches": args.mini_batches,
            "clip_param": 0.2,
            "gamma": args.gamma,
            "lam": 0.95,
            "value_loss_coef": 1.0,
            "entropy_coef": args.entropy_coef,
            "learning_rate": args.lr,
            "max_grad_norm": 1.0,
            "optimizer": "adam",
            "use_clipped_value_loss": True,
            "schedule": args.schedule,
            "desired_kl": args.desired_kl,
            "normalize_advantage_per_mini_batch": False,
            "rnd_cfg": None,
            "symmetry_cfg": None,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {
                "class_name": "GaussianDistribution",
                "init_std": args.init_std,
                "std_type": "scalar",
            },
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "obs_normalization": True,
        },
    }


def _atomic_write_bytes(path: Path, write) -> None:
    """Calls `write(tmp_path)` then renames the temporary file onto `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_write_bytes(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


class SlungRunner(OnPolicyRunner):
    """`OnPolicyRunner` whose checkpoints are written atomically and carry slung's infos."""

    def __init__(self, env: SlungVecEnv, train_cfg: dict, log_dir: str | None, slung_infos: dict) -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device="cpu")
        self.slung_infos = slung_infos
        self.collect_time = 0.0
        self.learn_time = 0.0
        self.iterations_run = 0
        #: The rate a checkpoint's one parameter group is stored at while the optimizer holds two
        #: (the actor's and the critic's: a critic warm-up, `critic_warmup`, or `--critic-lr`,
        #: `split_critic_rate`): the actor's rate of the run.
        self.saved_rate = 0.0
        #: The last mini-batch's KL to the start policy under `--anchor-coef` (`anchor_to_start`).
        self.anchor_kl: float | None = None
        log = self.logger.log

        def timed_log(*a: Any, **kw: Any) -> None:
            self.collect_time += kw["collect_time"]
            self.learn_time += kw["learn_time"]
            self.iterations_run += 1
            log(*a, **kw)
            if self.anchor_kl is not None:
                print(f"{'Anchor KL (last mini-batch):':>40} {self.anchor_kl:.4f}")

        self.logger.log = timed_log  # type: ignore[method-assign]

    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.alg.save()
        groups = saved["optimizer_state_dict"]["param_groups"]
        if len(groups) > 1:
            # Written while the critic has its own rate (a warm-up or --critic-lr): stored as the
            # one group rsl-rl builds, at the actor's rate, so that --resume loads it (the indices
            # already run actor first, then critic); --resume --critic-lr splits it again.
            merged = dict(groups[0], params=[i for g in groups for i in g["params"]], lr=self.saved_rate)
            saved["optimizer_state_dict"] = dict(saved["optimizer_state_dict"], param_groups=[merged])
        saved["iter"] = self.current_learning_iteration
        merged = dict(infos or {})
        merged[INFOS_KEY] = dict(
            self.slung_infos,
            iterations=self.current_learning_iteration + 1,
            # The env's step counter, which drives the race curriculum: restored on --resume.
            env_steps_taken=int(self.env.raw.steps_taken),
        )
        saved["infos"] = merged
        _atomic_write_bytes(Path(path), lambda tmp: torch.save(saved, tmp))
        self.logger.save_model(path, self.current_learning_iteration)


def _set_learning_rate(runner: OnPolicyRunner, lr: float) -> None:
    """Sets the rate PPO steps at now and the one its schedule starts from."""
    runner.alg.learning_rate = lr
    for group in runner.alg.optimizer.param_groups:
        group["lr"] = lr


def parse_std(text: str) -> list[float]:
    """Parses an action std given on the command line: one value for every action dimension
    (``0.05``) or one per dimension, comma-separated, in the action's order (``0.05,0.05,0.05,0.005``;
    per quad: roll, pitch, yaw rate, collective thrust). Raises ``argparse.ArgumentTypeError``
    naming the bad entry unless every value is finite and positive."""
    values = []
    for i, part in enumerate(text.split(",")):
        try:
            v = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(f"entry {i} ({part!r}) is not a number") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"entry {i} ({part!r}) must be finite and positive")
        values.append(v)
    return values


def _set_action_std(runner: OnPolicyRunner, std: list[float]) -> None:
    """Sets the actor's Gaussian action std to `std`: one value for every action dimension, or
    one per dimension. Exits naming the sizes if `std` has another length."""
    dist = runner.alg.actor.distribution
    param = dist.std_param if hasattr(dist, "std_param") else dist.log_std_param
    if len(std) not in (1, param.numel()):
        raise SystemExit(f"--reset-std has {len(std)} values; the policy has {param.numel()} action dimensions")
    values = torch.tensor(std, dtype=param.dtype).expand(param.shape)
    with torch.no_grad():
        param.copy_(values if hasattr(dist, "std_param") else torch.log(values))


def critic_warmup(
    runner: OnPolicyRunner, iterations: int, lr: float, random_ep_len: bool, critic_lr: float | None = None
) -> None:
    """Runs `iterations` PPO iterations that train only the critic, then hands the actor back to
    PPO with an optimizer that is already warm.

    During the warm-up the optimizer has two parameter groups: the critic's at the fixed rate
    `lr`, and the actor's (MLP and action std) at rate 0. Adam still accumulates the actor's
    moments there, so when the actor starts to train its steps are scaled by the gradients'
    measured noise; a fresh Adam would instead move every weight by about the full rate at each
    of its first steps, whatever the noise, which throws a fine-tuned policy off its line.
    Afterwards the optimizer is one group again (as rsl-rl builds it and as checkpoints store
    it), with the moments kept and the schedule and rate the run had, or with `critic_lr` two
    groups again, the critic at that fixed rate (`split_critic_rate`); the runner's iteration
    counter continues after the warm-up."""
    alg = runner.alg
    actor_params = list(alg.actor.parameters())
    critic_params = list(alg.critic.parameters())
    schedule, rate = alg.schedule, alg.learning_rate
    runner.saved_rate = rate
    _regroup_optimizer(alg, [(actor_params, 0.0), (critic_params, lr)])
    alg.schedule = "fixed"
    alg.learning_rate = lr
    try:
        runner.learn(num_learning_iterations=iterations, init_at_random_ep_len=random_ep_len)
    finally:
        alg.schedule = schedule
        alg.learning_rate = rate
        if critic_lr is None:
            _regroup_optimizer(alg, [(actor_params + critic_params, rate)])
        else:
            split_critic_rate(runner, critic_lr)
    runner.current_learning_iteration += 1


def anchor_to_start(runner: OnPolicyRunner, coef: float, sample: int = 2048) -> None:
    """Keeps the actor near the policy it starts from (`--anchor-coef`): before every optimizer
    step, adds the gradient of ``coef * KL(pi_start || pi)`` averaged over `sample` observations
    drawn from the current rollout, where ``pi_start`` is a frozen copy of the actor (network and
    observation normalizer) as it is now.

    With the actor's action std fixed by the fine-tune, the KL between the two Gaussians is
    ``0.5 * sum(((mu - mu_start) / std)**2)`` per observation (actions in the normalized command
    units of the task, std likewise): a restoring force on the mean that PPO's per-update trust
    region (clip, desired KL) does not give, since that bounds each update and not their sum. Its
    gradient is added after rsl-rl has clipped the PPO gradient's norm, so it is not clipped. The
    wrapper sits on the optimizer instance; checkpoints store its state as before."""
    alg = runner.alg
    with torch.no_grad():
        # A forward pass without autograd, so that the distribution the actor keeps from its last
        # pass holds no graph (deepcopy refuses tensors that are not graph leaves).
        alg.actor(alg.storage.observations[0], stochastic_output=True)
    start = copy.deepcopy(alg.actor).eval()
    for p in start.parameters():
        p.requires_grad_(False)
    optimizer = alg.optimizer
    step = optimizer.step
    dist = alg.actor.distribution
    runner.anchor_kl = float("nan")  # printed with every iteration's log from now on

    def anchored_step(*args: Any, **kwargs: Any) -> Any:
        obs = alg.storage.observations.flatten(0, 1)
        idx = torch.randint(0, int(obs.batch_size[0]), (min(sample, int(obs.batch_size[0])),))
        batch = obs[idx]
        with torch.no_grad():
            mu_start = start(batch)
            std = dist.std_param.clamp(*dist.std_range) if hasattr(dist, "std_param") else dist.log_std_param.exp()
        mu = alg.actor(batch)
        kl = 0.5 * (((mu - mu_start) / std.detach()) ** 2).sum(-1).mean()
        (coef * kl).backward()
        runner.anchor_kl = float(kl.detach())
        return step(*args, **kwargs)

    optimizer.step = anchored_step


def _regroup_optimizer(alg: Any, groups: list[tuple[list, float]]) -> None:
    """Replaces `alg.optimizer` by one of the same class and settings whose parameter groups are
    `groups` (parameters, rate), keeping every parameter's state (Adam's moments and step)."""
    old = alg.optimizer
    defaults = {k: v for k, v in old.defaults.items() if k != "lr"}
    new = type(old)([{"params": params, "lr": lr} for params, lr in groups], **defaults)
    for group in groups:
        for p in group[0]:
            if p in old.state:
                new.state[p] = old.state[p]
    alg.optimizer = new


def split_critic_rate(runner: OnPolicyRunner, critic_lr: float) -> None:
    """Gives the critic its own fixed rate `critic_lr` [1/step] for the rest of the run, the actor
    keeping the run's rate (`--critic-lr`; fixed schedule only: rsl-rl's adaptive rule sets every
    group to one rate). The optimizer's state is kept; checkpoints store one group at the actor's
    rate (`SlungRunner.save`)."""
    alg = runner.alg
    runner.saved_rate = alg.learning_rate
    _regroup_optimizer(
        alg, [(list(alg.actor.parameters()), alg.learning_rate), (list(alg.critic.parameters()), critic_lr)]
    )


def grow_observation(checkpoint: dict, obs_dim: int) -> dict:
    """A copy of `checkpoint` whose actor and critic take `obs_dim` observations instead of fewer.

    For a task whose observation extends the checkpoint's: the first entries must mean what
    they meant (e.g. the race task's `observe_gates`, which appends values). The first layer
    gets zero weights for the new entries, so the grown networks compute exactly what the old
    ones did; the normalizers get mean 0 and std 1 there (see `_fit_new_normalizer_entries`).
    """
    old = int(checkpoint["infos"][INFOS_KEY]["obs_dim"])
    if obs_dim <= old:
        raise ValueError(f"--grow-obs needs more observations than the checkpoint's {old}, got {obs_dim}")
    grown = copy.deepcopy(checkpoint)
    extra = obs_dim - old
    for key in ("actor_state_dict", "critic_state_dict"):
        sd = grown[key]
        w = sd["mlp.0.weight"]
        if w.shape[1] != old:
            raise ValueError(f"{key}: first layer takes {w.shape[1]} inputs, expected {old}")
        sd["mlp.0.weight"] = torch.cat([w, torch.zeros(w.shape[0], extra, dtype=w.dtype)], dim=1)
        for name, fill in (("_mean", 0.0), ("_var", 1.0), ("_std", 1.0)):
            k = f"obs_normalizer.{name}"
            if k in sd:
                t = sd[k]
                sd[k] = torch.cat([t, torch.full((*t.shape[:-1], extra), fill, dtype=t.dtype)], dim=-1)
    grown["infos"][INFOS_KEY]["obs_dim"] = obs_dim
    _grow_optimizer_state(grown, old, extra)
    return grown


def _grow_optimizer_state(checkpoint: dict, old: int, extra: int) -> None:
    """Grows the Adam moments of the two first layers (actor, critic) in place with zeros for the
    new inputs, so that training continues with the loaded optimizer (its moments and learning
    rate) instead of a fresh one, whose first steps move every weight by about the learning rate
    and can throw a fine-tuned policy off its line. Drops the optimizer state when the layers
    cannot be told apart (another count of matching tensors)."""
    opt = checkpoint.get("optimizer_state_dict")
    if not opt:
        return
    first = [
        s for s in opt.get("state", {}).values()
        if isinstance(s.get("exp_avg"), torch.Tensor) and s["exp_avg"].dim() == 2 and s["exp_avg"].shape[1] == old
    ]
    hidden = {int(checkpoint[k]["mlp.0.weight"].shape[0]) for k in ("actor_state_dict", "critic_state_dict")}
    if len(first) != 2 or any(int(s["exp_avg"].shape[0]) not in hidden for s in first):
        checkpoint.pop("optimizer_state_dict", None)
        return
    for s in first:
        for k in ("exp_avg", "exp_avg_sq"):
            t = s[k]
            s[k] = torch.cat([t, torch.zeros(t.shape[0], extra, dtype=t.dtype)], dim=1)


def _fit_new_normalizer_entries(runner: OnPolicyRunner, env: SlungVecEnv, first_new: int, steps: int) -> None:
    """Sets the normalizer statistics of observation entries `first_new:` from `steps` steps of
    the loaded policy, so the grown networks see them on the usual scale from the start."""
    policy = runner.get_inference_policy()
    rows = []
    obs = env.get_observations()
    with torch.no_grad():
        for _ in range(steps):
            rows.append(obs["policy"][:, first_new:].clone())
            obs, _, _, _ = env.step(policy(obs))
    x = torch.cat(rows)
    mean, var = x.mean(dim=0), x.var(dim=0).clamp_min(1e-4)
    for model in (runner.alg.actor, runner.alg.critic):
        norm = getattr(model, "obs_normalizer", None)
        if norm is None or not hasattr(norm, "_mean"):
            continue
        with torch.no_grad():
            norm._mean[..., first_new:] = mean
            norm._var[..., first_new:] = var
            norm._std[..., first_new:] = var.sqrt()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m slung_train.train",
        description="Train a slung task with rsl-rl PPO on the Rust vectorized env.",
    )
    p.add_argument("--task", default=None, help="builtin task name or task .toml (default hover1, or the checkpoint's task on --resume/--init-from)")
    p.add_argument("--iterations", type=int, default=300, help="PPO iterations to run (more, on --resume)")
    p.add_argument("--envs", type=int, default=100, help="parallel envs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="run directory (default runs/<task>-<time>, or the checkpoint's directory on --resume)")
    p.add_argument("--resume", default=None, metavar="CKPT", help="continue from this checkpoint (weights, optimizer, normalizer, iteration)")
    p.add_argument("--init-from", default=None, metavar="CKPT", help="warm start: load actor and critic (incl. normalizers) from a checkpoint of another task with the same sizes (progressive training: circle → figure8 → split_s); optimizer and iteration start fresh. An exported policy (.onnx, e.g. policies/race3.onnx) gives the actor exactly, a fresh critic (see --critic-warmup) and the action std of --reset-std (else --init-std)")
    p.add_argument(
        "--critic-warmup",
        type=int,
        default=None,
        metavar="N",
        help="with --init-from: the first N of --iterations train only the critic (actor and action std "
        "frozen, fixed rate --critic-warmup-lr), so that a fresh critic's first advantages do not move a "
        "trained actor; default 100 for an .onnx warm start, else 0",
    )
    p.add_argument("--critic-warmup-lr", type=float, default=None,
                   help="learning rate of the critic warm-up (default --critic-lr, else 1e-3)")
    p.add_argument(
        "--critic-lr",
        type=float,
        default=None,
        metavar="RATE",
        help="train the critic at this fixed rate for the whole run, the actor at --lr (needs --schedule "
        "fixed). A fine-tune at a small --lr otherwise leaves a fresh or mis-fitted critic where it is",
    )
    p.add_argument(
        "--anchor-coef",
        type=float,
        default=0.0,
        metavar="C",
        help="fine-tune on a leash: add C x KL(start policy || policy) to the loss, the start policy being the "
        "actor this run starts from (after --critic-warmup). 0 (default) trains as rsl-rl does",
    )
    p.add_argument(
        "--grow-obs",
        action="store_true",
        help="with --init-from: the task's observation extends the checkpoint's (same first entries, more "
        "appended, e.g. observe_gates); the new inputs start with zero weights and normalizer statistics "
        "measured over 100 steps of the loaded policy",
    )
    p.add_argument("--threads", type=int, default=0, help="Rust env threads (0 = all cores)")
    p.add_argument("--torch-threads", type=int, default=None, help="torch intra-op threads (default: --threads, or all cores)")
    p.add_argument("--export", default=None, metavar="ONNX", help="where to export the final policy (default OUT/policy.onnx)")
    p.add_argument("--no-export", action="store_true", help="do not export an ONNX policy at the end")
    p.add_argument("--steps-per-env", type=int, default=64, help="rollout length per iteration")
    p.add_argument("--mini-batches", type=int, default=4)
    p.add_argument(
        "--epochs",
        type=int,
        default=10,
        help="PPO epochs over each rollout (the seed's 10). The update's cost grows with envs x steps x "
        "epochs, while collection is cheap: fewer epochs over more envs learn from more samples per second",
    )
    p.add_argument("--gamma", type=float, default=0.99, help="discount factor per control step (the seed's 0.99)")
    p.add_argument("--lr", type=float, default=None,
                   help="learning rate: the adaptive schedule's start, or the --schedule fixed rate; default 1e-3, "
                        "or with --grow-obs the loaded optimizer's; on --resume it replaces the loaded rate")
    p.add_argument(
        "--schedule",
        choices=["adaptive", "fixed"],
        default="adaptive",
        help="learning-rate schedule: rsl-rl's adaptive KL rule (default; it divides or multiplies the rate by "
        "1.5 per mini-batch to keep the KL near --desired-kl, within [1e-5, 1e-2]) or the --lr fixed. With a "
        "small action std even 1e-5 moves the policy past twice the desired KL, so the adaptive rule sits "
        "at its floor; a fixed smaller rate steps less",
    )
    p.add_argument("--desired-kl", type=float, default=0.01, help="KL target of the adaptive schedule")
    p.add_argument("--entropy-coef", type=float, default=0.005)
    p.add_argument("--init-std", type=float, default=0.5, help="initial action noise std")
    p.add_argument(
        "--max-std",
        type=float,
        default=None,
        help="upper bound on the action noise std (also applied on --resume/--init-from). Actions are "
        "clipped to [-1, 1] in the env, so without a bound the entropy bonus can grow the std far past 1 "
        "and the training policy turns into random bang-bang control",
    )
    p.add_argument(
        "--min-std",
        type=float,
        default=None,
        help="lower bound on the action noise std (also applied on --resume/--init-from). Without an "
        "entropy bonus the learnt std can shrink toward 0; every update then moves the policy by a large "
        "KL, the adaptive rate sits at its floor, and PPO breaks down (race1sz-a in docs/race.md)",
    )
    p.add_argument(
        "--reset-std",
        type=parse_std,
        default=None,
        metavar="STD[,STD...]",
        help="after loading --resume/--init-from, set the action noise std to this value, or to one "
        "value per action dimension (comma-separated, in the action's order)",
    )
    p.add_argument(
        "--demo",
        default=None,
        metavar="POINTMASS_JSON",
        help="reverse curriculum from a reference line: a `python -m slung_train.pointmass --json` result whose "
        "trajectory samples become training starts (race tasks; see --demo-fraction, --demo-laps)",
    )
    p.add_argument("--demo-fraction", type=float, default=0.25,
                   help="fraction of training resets that start on a demo sample (with --demo)")
    p.add_argument("--demo-laps", nargs="+", choices=["first", "flying"], default=["first", "flying"],
                   help="which of the demo file's laps to draw starts from")
    p.add_argument("--demo-gates", nargs="+", type=int, default=None, metavar="GATE",
                   help="keep only the demo samples flying toward these gates (1-based, as in the reports; "
                   "default all)")
    p.add_argument("--hidden", type=int, nargs="+", default=[128, 128], help="MLP hidden sizes (actor and critic)")
    p.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations")
    p.add_argument("--no-random-ep-len", action="store_true", help="do not randomize initial episode lengths")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Runs training; returns the summary written to `train_summary.json`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    args.lr_given = args.lr is not None
    if args.lr is None:
        args.lr = 1e-3
    if not args.lr > 0:
        raise SystemExit(f"--lr must be positive, got {args.lr}")
    command = shlex.join(["python", "-m", "slung_train.train", *argv])

    resume_infos = None
    resume_dict = None
    if args.resume and args.init_from:
        raise SystemExit("--resume and --init-from exclude each other")
    if args.grow_obs and not args.init_from:
        raise SystemExit("--grow-obs needs --init-from")
    init_onnx = bool(args.init_from) and str(args.init_from).lower().endswith(".onnx")
    if not (math.isfinite(args.anchor_coef) and args.anchor_coef >= 0):
        raise SystemExit(f"--anchor-coef must be finite and at least 0, got {args.anchor_coef}")
    if args.anchor_coef > 0 and not (args.resume or args.init_from):
        raise SystemExit("--anchor-coef needs --resume or --init-from (a policy to stay near)")
    if args.critic_warmup is None:
        args.critic_warmup = 100 if init_onnx else 0
    if args.critic_warmup < 0:
        raise SystemExit(f"--critic-warmup must be at least 0, got {args.critic_warmup}")
    if args.critic_warmup > 0 and not args.init_from:
        raise SystemExit("--critic-warmup needs --init-from")
    if args.critic_warmup >= args.iterations:
        raise SystemExit(f"--critic-warmup ({args.critic_warmup}) must be below --iterations ({args.iterations})")
    if args.critic_lr is not None:
        if not args.critic_lr > 0:
            raise SystemExit(f"--critic-lr must be positive, got {args.critic_lr}")
        if args.schedule != "fixed":
            raise SystemExit("--critic-lr needs --schedule fixed (the adaptive rule sets one rate for all)")
    if args.critic_warmup_lr is None:
        args.critic_warmup_lr = args.critic_lr if args.critic_lr is not None else 1e-3
    if not args.critic_warmup_lr > 0:
        raise SystemExit(f"--critic-warmup-lr must be positive, got {args.critic_warmup_lr}")
    for name in ("epochs", "mini_batches", "steps_per_env", "envs"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}")
    if not 0.0 < args.gamma <= 1.0:
        raise SystemExit(f"--gamma must be in (0, 1], got {args.gamma}")
    if not args.desired_kl > 0:
        raise SystemExit(f"--desired-kl must be positive, got {args.desired_kl}")
    if args.schedule == "fixed" and not args.lr_given:
        raise SystemExit("--schedule fixed needs --lr (the rate to keep)")
    if args.max_std is not None and not args.max_std > 0:
        raise SystemExit(f"--max-std must be positive, got {args.max_std}")
    if args.min_std is not None and not args.min_std > 0:
        raise SystemExit(f"--min-std must be positive, got {args.min_std}")
    if args.min_std is not None and args.max_std is not None and not args.min_std < args.max_std:
        raise SystemExit(f"--min-std ({args.min_std}) must be below --max-std ({args.max_std})")
    if args.reset_std is not None:
        if not (args.resume or args.init_from):
            raise SystemExit("--reset-std needs --resume or --init-from (use --init-std for a fresh run)")
    init_infos = None
    init_path = args.init_from  # the checkpoint to load; a grown copy with --grow-obs
    grown_optimizer = False  # whether that copy carries the (grown) optimizer state
    if init_onnx:
        from slung_train.onnx_import import checkpoint_from_onnx

        try:
            init_dict = checkpoint_from_onnx(args.init_from, std=args.reset_std or [args.init_std], seed=args.seed)
        except (ValueError, OSError) as e:
            raise SystemExit(f"--init-from {args.init_from}: {e}") from None
        init_infos = init_dict["infos"][INFOS_KEY]
        # The file runner.load reads, kept beside the run (its actor is the ONNX policy's).
        init_path = None
    elif args.init_from:
        init_dict = torch.load(args.init_from, map_location="cpu", weights_only=False)
        init_infos = (init_dict.get("infos") or {}).get(INFOS_KEY)
        if init_infos is None:
            raise SystemExit(f"{args.init_from}: not a slung_train checkpoint (no infos['{INFOS_KEY}'])")
    if args.resume:
        resume_dict = torch.load(args.resume, map_location="cpu", weights_only=False)
        resume_infos = (resume_dict.get("infos") or {}).get(INFOS_KEY)
        if resume_infos is None:
            raise SystemExit(f"{args.resume}: not a slung_train checkpoint (no infos['{INFOS_KEY}'])")

    if args.out is None:
        if args.resume:
            args.out = str(Path(args.resume).resolve().parent)
        else:
            args.out = os.path.join("runs", f"{args.task or 'hover1'}-{time.strftime('%Y%m%d-%H%M%S')}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    task = args.task
    if task is None and resume_infos is not None:
        # The checkpoint's own task, exactly as trained.
        task = str(out / "task.toml")
        if not (out / "task.toml").exists() or (out / "task.toml").read_text() != resume_infos["task_spec"]:
            _atomic_write_text(out / "task.toml", resume_infos["task_spec"])
    if task is None and init_infos is not None:
        # A warm start without --task trains the task its policy was trained on.
        task = str(out / "task.toml")
        if not (out / "task.toml").exists() or (out / "task.toml").read_text() != init_infos["task_spec"]:
            _atomic_write_text(out / "task.toml", init_infos["task_spec"])
    task = task or "hover1"

    torch_threads = args.torch_threads or (args.threads if args.threads > 0 else os.cpu_count() or 1)
    torch.set_num_threads(torch_threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    env = SlungVecEnv(task, num_envs=args.envs, seed=args.seed, threads=args.threads, log_interval=args.steps_per_env)
    if args.demo:
        if not 0.0 <= args.demo_fraction <= 1.0:
            raise SystemExit(f"--demo-fraction must be in [0, 1], got {args.demo_fraction}")
        from slung_train.pointmass import load_demo_starts

        try:
            demo = load_demo_starts(args.demo, tuple(args.demo_laps))
            if args.demo_gates is not None:
                keep = np.isin(demo["next_gates"], [g - 1 for g in args.demo_gates])
                if not keep.any():
                    raise ValueError(f"no sample flies toward gates {args.demo_gates} (1-based)")
                demo = {k: v[keep] for k, v in demo.items()}
            env.raw.set_demo_starts(**demo, fraction=args.demo_fraction)
        except ValueError as e:
            raise SystemExit(f"--demo {args.demo}: {e}") from None
        gates = "" if args.demo_gates is None else f", toward gates {' '.join(map(str, args.demo_gates))}"
        print(f"demo starts: {len(demo['next_gates'])} samples of {args.demo} ({', '.join(args.demo_laps)}{gates}), "
              f"{args.demo_fraction:g} of the training resets")
    if resume_infos is not None and (resume_infos["obs_dim"], resume_infos["act_dim"]) != (env.num_obs, env.num_actions):
        raise SystemExit(
            f"task {task} has obs/act sizes ({env.num_obs}, {env.num_actions}) but the checkpoint "
            f"was trained with ({resume_infos['obs_dim']}, {resume_infos['act_dim']})"
        )
    if init_onnx:
        init_path = out / "init_from_onnx.pt"
        _atomic_write_bytes(init_path, lambda tmp: torch.save(init_dict, tmp))
    if args.grow_obs and init_infos is not None and init_infos["act_dim"] == env.num_actions:
        try:
            grown = grow_observation(init_dict, env.num_obs)
        except ValueError as e:
            raise SystemExit(str(e)) from None
        init_path = out / "init_grown.pt"
        _atomic_write_bytes(init_path, lambda tmp: torch.save(grown, tmp))
        grown_optimizer = grown.get("optimizer_state_dict") is not None
        init_infos = grown["infos"][INFOS_KEY]
    if init_infos is not None and (init_infos["obs_dim"], init_infos["act_dim"]) != (env.num_obs, env.num_actions):
        raise SystemExit(
            f"task {task} has obs/act sizes ({env.num_obs}, {env.num_actions}) but {args.init_from} "
            f"was trained with ({init_infos['obs_dim']}, {init_infos['act_dim']})"
        )
    train_cfg = make_train_cfg(args)
    if init_infos is not None:
        train_cfg["actor"] = init_infos["train_cfg"]["actor"]
        train_cfg["critic"] = init_infos["train_cfg"]["critic"]
    if resume_infos is not None:
        # The network shapes must be the checkpoint's.
        train_cfg["actor"] = resume_infos["train_cfg"]["actor"]
        train_cfg["critic"] = resume_infos["train_cfg"]["critic"]
    if args.max_std is not None or args.min_std is not None:
        # The bounds not given are kept (a resumed run keeps its own; rsl-rl's default otherwise).
        train_cfg["actor"] = copy.deepcopy(train_cfg["actor"])
        dist = train_cfg["actor"]["distribution_cfg"]
        lo, hi = dist.get("std_range", [1e-6, 1e6])
        lo = float(args.min_std) if args.min_std is not None else float(lo)
        hi = float(args.max_std) if args.max_std is not None else hi
        if not lo < hi:
            raise SystemExit(f"--min-std {lo} must be below the std bound {hi}")
        dist["std_range"] = [lo, hi]
    if (out / "task.toml").resolve() != Path(task).resolve():
        _atomic_write_text(out / "task.toml", env.task_spec)
    _atomic_write_text(out / "train_cfg.json", json.dumps(train_cfg, indent=2) + "\n")

    infos = {
        "task_name": env.task_name,
        "task_spec": env.task_spec,
        "obs_dim": env.num_obs,
        "act_dim": env.num_actions,
        "train_cfg": json.loads(json.dumps(train_cfg)),
        "train_command": command,
        "num_envs": env.num_envs,
        "seed": args.seed,
        "init_from": args.init_from,
    }
    runner = SlungRunner(env, train_cfg, log_dir=str(out), slung_infos=infos)
    if args.init_from:
        # A grown checkpoint keeps its (grown) optimizer state: see `_grow_optimizer_state`.
        runner.load(str(init_path), load_cfg={"actor": True, "critic": True, "optimizer": grown_optimizer},
                    map_location="cpu")
        if grown_optimizer and args.lr_given:
            _set_learning_rate(runner, args.lr)
        if args.grow_obs:
            _fit_new_normalizer_entries(runner, env, int(init_dict["infos"][INFOS_KEY]["obs_dim"]), steps=100)
            env.raw.steps_taken = 0  # a warm start begins its own curriculum
    if args.resume:
        runner.load(args.resume, map_location="cpu")
        # rsl-rl stores the last finished iteration; continue after it.
        runner.current_learning_iteration = int(resume_dict["iter"]) + 1
        # The curriculum continues where it was (checkpoints before this key: the iterations
        # run times the rollout length, which is what the counter held).
        steps = resume_infos.get("env_steps_taken")
        if steps is None:
            steps = runner.current_learning_iteration * int(resume_infos["train_cfg"]["num_steps_per_env"])
        env.raw.steps_taken = int(steps)
        if args.lr_given:
            # The loaded optimizer carries its last rate; the adaptive rule would overwrite it at the
            # first mini-batch, a fixed schedule never would.
            _set_learning_rate(runner, args.lr)
    if args.reset_std is not None:
        _set_action_std(runner, args.reset_std)
    start_it = runner.current_learning_iteration

    wall0 = time.perf_counter()
    main_iterations = args.iterations
    random_ep_len = not args.no_random_ep_len
    if args.critic_warmup > 0:
        print(f"critic warm-up: {args.critic_warmup} iterations with the actor frozen")
        critic_warmup(runner, args.critic_warmup, args.critic_warmup_lr, random_ep_len, args.critic_lr)
        main_iterations -= args.critic_warmup
        random_ep_len = False
    elif args.critic_lr is not None:
        split_critic_rate(runner, args.critic_lr)
    if args.anchor_coef > 0:
        print(f"anchor: {args.anchor_coef} x KL to the policy at iteration {runner.current_learning_iteration}")
        anchor_to_start(runner, args.anchor_coef)
    runner.learn(num_learning_iterations=main_iterations, init_at_random_ep_len=random_ep_len)
    wall = time.perf_counter() - wall0

    last_it = runner.current_learning_iteration
    checkpoint = out / f"model_{last_it}.pt"
    onnx_path = None
    if not args.no_export:
        onnx_path = export_onnx(
            runner.alg.get_policy(),
            args.export or (out / "policy.onnx"),
            task_spec=env.task_spec,
            task_name=env.task_name,
            iterations=last_it + 1,
            train_command=command,
        )

    rew = list(runner.logger.rewbuffer)
    lens = list(runner.logger.lenbuffer)
    iters = runner.iterations_run
    summary = {
        "task": env.task_name,
        "num_envs": env.num_envs,
        "steps_per_env": args.steps_per_env,
        "seed": args.seed,
        "threads": args.threads,
        "torch_threads": torch_threads,
        "first_iteration": start_it,
        "iterations": iters,
        "total_iterations": last_it + 1,
        "wall_time_s": wall,
        "iteration_time_s": wall / max(iters, 1),
        "iterations_per_s": iters / wall if wall > 0 else None,
        "collect_time_s": runner.collect_time,
        "learn_time_s": runner.learn_time,
        "env_step_time_s": env.step_time,
        "env_step_calls": env.step_count,
        "env_step_share": env.step_time / wall if wall > 0 else None,
        "env_steps_per_s": env.step_count * env.num_envs / env.step_time if env.step_time > 0 else None,
        "mean_reward": statistics.mean(rew) if rew else None,
        "mean_episode_length": statistics.mean(lens) if lens else None,
        "final_learning_rate": runner.alg.learning_rate,
        "checkpoint": str(checkpoint),
        "onnx": str(onnx_path) if onnx_path else None,
        "command": command,
    }
    _atomic_write_text(out / "train_summary.json", json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
