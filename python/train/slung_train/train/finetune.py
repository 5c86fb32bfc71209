"""The fine-tune options of `python -m slung_train.train`: what a run starts from and how.

- `--resume CKPT`: weights, optimizer, normalizer, iteration and the env's step counter;
- `--init-from CKPT|POLICY.onnx`: a warm start (weights and normalizers; an exported policy
  gives the actor exactly and a fresh critic), with `--grow-obs` for a task whose observation
  extends the checkpoint's (`grow_observation`);
- `--reset-std`, `--min-std`, `--max-std`: the action noise after loading, and its bounds;
- `--critic-warmup N` (`critic_warmup`), `--critic-lr` (`split_critic_rate`) and
  `--anchor-coef` (`AnchorToStart`): the schedule of the first iterations.

`WarmStart` carries the loaded checkpoints through the run's setup (`runner.train`), in the
order the setup needs them: read before anything is written (`load_sources`), the task they
name (`WarmStart.own_task`), checked against the env and grown (`WarmStart.fit_env`), their
network shapes (`network_cfgs`), loaded into the runner (`WarmStart.load_into`); then
`before_learning` runs the warm-up and installs the rate split and the anchor.

The runner is `slung_train.train.runner.SlungRunner`; its algorithm, `SlungPPO`, regroups the
optimizer (`set_param_groups`), sets its rate (`set_learning_rate`) and steps at a fixed rate
for a while (`fixed_rate`); the anchor is a step pre-hook on the optimizer (torch's
`Optimizer.register_step_pre_hook`).
"""

from __future__ import annotations

import argparse
import copy
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from slung_train.checkpoint import INFOS_KEY, atomic_write_bytes, atomic_write_text, read_checkpoint
from slung_train.env import SlungVecEnv

if TYPE_CHECKING:
    from slung_train.train.runner import SlungRunner


def is_onnx(path: str | None) -> bool:
    """Whether `--init-from` names an exported policy (`.onnx`) rather than a checkpoint."""
    return bool(path) and str(path).lower().endswith(".onnx")


@dataclass
class WarmStart:
    """The checkpoints a run starts from (`--init-from`, `--resume`), as the setup goes on."""

    #: `--init-from` and `--grow-obs`, as given.
    init_from: str | None = None
    grow_obs: bool = False
    #: Whether `--init-from` is an exported policy (`.onnx`).
    init_onnx: bool = False
    #: The `--init-from` checkpoint (as read; an `.onnx` file turned into one) and its infos
    #: (those of the grown copy after `fit_env` with `--grow-obs`).
    init_dict: dict | None = None
    init_infos: dict | None = None
    #: The file `runner.load` reads for `--init-from`: the given one, or the converted
    #: (`OUT/init_from_onnx.pt`) or grown (`OUT/init_grown.pt`) copy written beside the run.
    init_path: str | Path | None = None
    #: Whether that file carries an optimizer state to load (a grown checkpoint's).
    grown_optimizer: bool = False
    #: The `--resume` checkpoint and its infos.
    resume_dict: dict | None = None
    resume_infos: dict | None = None

    def own_task(self, out: Path) -> str | None:
        """Without `--task`: the task a `--resume` or `--init-from` checkpoint was trained on,
        exactly as it was (written to `OUT/task.toml`, its path returned); else None."""
        infos = self.resume_infos if self.resume_infos is not None else self.init_infos
        if infos is None:
            return None
        task = out / "task.toml"
        if not task.exists() or task.read_text() != infos["task_spec"]:
            atomic_write_text(task, infos["task_spec"])
        return str(task)

    def fit_env(self, env: SlungVecEnv, task: str, out: Path) -> None:
        """Checks the checkpoints' observation and action sizes against the env's, exiting with
        both when they differ; writes the converted `.onnx` warm start beside the run, and with
        `--grow-obs` the grown copy (`grow_observation`)."""
        sizes = (env.num_obs, env.num_actions)
        if self.resume_infos is not None and (self.resume_infos["obs_dim"], self.resume_infos["act_dim"]) != sizes:
            raise SystemExit(
                f"task {task} has obs/act sizes {sizes} but the checkpoint "
                f"was trained with ({self.resume_infos['obs_dim']}, {self.resume_infos['act_dim']})"
            )
        if self.init_onnx:
            self.init_path = out / "init_from_onnx.pt"
            init_dict = self.init_dict
            atomic_write_bytes(self.init_path, lambda tmp: torch.save(init_dict, tmp))
        if self.grow_obs and self.init_infos is not None and self.init_infos["act_dim"] == env.num_actions:
            assert self.init_dict is not None  # loaded with init_infos
            try:
                grown = grow_observation(self.init_dict, env.num_obs)
            except ValueError as e:
                raise SystemExit(str(e)) from None
            self.init_path = out / "init_grown.pt"
            atomic_write_bytes(self.init_path, lambda tmp: torch.save(grown, tmp))
            self.grown_optimizer = grown.get("optimizer_state_dict") is not None
            self.init_infos = grown["infos"][INFOS_KEY]
        if self.init_infos is not None and (self.init_infos["obs_dim"], self.init_infos["act_dim"]) != sizes:
            raise SystemExit(
                f"task {task} has obs/act sizes {sizes} but {self.init_from} "
                f"was trained with ({self.init_infos['obs_dim']}, {self.init_infos['act_dim']})"
            )

    def load_into(self, runner: SlungRunner, env: SlungVecEnv, args: argparse.Namespace) -> None:
        """Loads the checkpoints into the freshly built runner: `--init-from` (actor and critic;
        the optimizer of a grown checkpoint), or `--resume` (everything, the iteration after the
        checkpoint's and the env's step counter), then `--lr` where it replaces a loaded rate and
        `--reset-std`."""
        if args.init_from:
            # A grown checkpoint keeps its (grown) optimizer state: see `_grow_optimizer_state`.
            runner.load(
                str(self.init_path),
                load_cfg={"actor": True, "critic": True, "optimizer": self.grown_optimizer},
                map_location="cpu",
            )
            if self.grown_optimizer and args.lr_given:
                runner.alg.set_learning_rate(args.lr)
            if args.grow_obs:
                assert self.init_dict is not None  # --grow-obs needs --init-from
                fit_new_normalizer_entries(runner, env, int(self.init_dict["infos"][INFOS_KEY]["obs_dim"]), steps=100)
                env.raw.steps_taken = 0  # a warm start begins its own curriculum
        if args.resume:
            assert self.resume_dict is not None and self.resume_infos is not None  # loaded from --resume
            runner.load(args.resume, map_location="cpu")
            # rsl-rl stores the last finished iteration; continue after it.
            runner.current_learning_iteration = int(self.resume_dict["iter"]) + 1
            # The curriculum continues where it was (checkpoints before this key: the iterations
            # run times the rollout length, which is what the counter held).
            steps = self.resume_infos.get("env_steps_taken")
            if steps is None:
                steps = runner.current_learning_iteration * int(self.resume_infos["train_cfg"]["num_steps_per_env"])
            env.raw.steps_taken = int(steps)
            if args.lr_given:
                # The loaded optimizer carries its last rate; the adaptive rule would overwrite it at the
                # first mini-batch, a fixed schedule never would.
                runner.alg.set_learning_rate(args.lr)
        if args.reset_std is not None:
            set_action_std(runner, args.reset_std)


def load_sources(args: argparse.Namespace) -> WarmStart:
    """Reads `--init-from` (an `.onnx` policy becomes a checkpoint, `checkpoint_from_onnx`, with
    the action std of `--reset-std`, else `--init-std`) and `--resume`; exits naming a file that
    cannot be read or is not a slung_train checkpoint."""
    start = WarmStart(
        init_onnx=is_onnx(args.init_from), init_from=args.init_from, grow_obs=args.grow_obs, init_path=args.init_from
    )
    if start.init_onnx:
        from slung_train.onnx_import import checkpoint_from_onnx

        try:
            start.init_dict = checkpoint_from_onnx(
                args.init_from, std=args.reset_std or [args.init_std], seed=args.seed
            )
        except (ValueError, OSError) as e:
            raise SystemExit(f"--init-from {args.init_from}: {e}") from None
        start.init_infos = start.init_dict["infos"][INFOS_KEY]
        # The file runner.load reads is written beside the run (`fit_env`).
        start.init_path = None
    elif args.init_from:
        start.init_dict, start.init_infos = read_checkpoint(args.init_from)
    if args.resume:
        start.resume_dict, start.resume_infos = read_checkpoint(args.resume)
    return start


def network_cfgs(train_cfg: dict[str, Any], start: WarmStart, args: argparse.Namespace) -> None:
    """Sets `train_cfg`'s actor and critic to the loaded checkpoint's (the network shapes must be
    its own), then the action std bounds of `--min-std`/`--max-std` (the bound not given is kept:
    a resumed run's own, else rsl-rl's default)."""
    if start.init_infos is not None:
        train_cfg["actor"] = start.init_infos["train_cfg"]["actor"]
        train_cfg["critic"] = start.init_infos["train_cfg"]["critic"]
    if start.resume_infos is not None:
        train_cfg["actor"] = start.resume_infos["train_cfg"]["actor"]
        train_cfg["critic"] = start.resume_infos["train_cfg"]["critic"]
    if args.max_std is not None or args.min_std is not None:
        train_cfg["actor"] = copy.deepcopy(train_cfg["actor"])
        dist = train_cfg["actor"]["distribution_cfg"]
        lo, hi = dist.get("std_range", [1e-6, 1e6])
        lo = float(args.min_std) if args.min_std is not None else float(lo)
        hi = float(args.max_std) if args.max_std is not None else hi
        if not lo < hi:
            raise SystemExit(f"--min-std {lo} must be below the std bound {hi}")
        dist["std_range"] = [lo, hi]


def set_action_std(runner: SlungRunner, std: list[float]) -> None:
    """Sets the actor's Gaussian action std to `std`: one value for every action dimension, or
    one per dimension. Exits naming the sizes if `std` has another length."""
    dist = runner.alg.actor.distribution
    param = dist.std_param if hasattr(dist, "std_param") else dist.log_std_param
    if len(std) not in (1, param.numel()):
        raise SystemExit(f"--reset-std has {len(std)} values; the policy has {param.numel()} action dimensions")
    values = torch.tensor(std, dtype=param.dtype).expand(param.shape)
    with torch.no_grad():
        param.copy_(values if hasattr(dist, "std_param") else torch.log(values))


def before_learning(runner: SlungRunner, args: argparse.Namespace) -> tuple[int, bool]:
    """Runs the `--critic-warmup` iterations, then gives the critic its `--critic-lr` and installs
    the `--anchor-coef` anchor; returns the iterations left to run and whether they start at
    random episode lengths (not after a warm-up, which did)."""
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
    return main_iterations, random_ep_len


def critic_warmup(
    runner: SlungRunner, iterations: int, lr: float, random_ep_len: bool, critic_lr: float | None = None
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
    runner.saved_rate = alg.learning_rate
    alg.set_param_groups([(actor_params, 0.0), (critic_params, lr)])
    try:
        with alg.fixed_rate(lr):
            runner.learn(num_learning_iterations=iterations, init_at_random_ep_len=random_ep_len)
    finally:
        if critic_lr is None:
            alg.set_param_groups([(actor_params + critic_params, alg.learning_rate)])
        else:
            split_critic_rate(runner, critic_lr)
    runner.current_learning_iteration += 1


def split_critic_rate(runner: SlungRunner, critic_lr: float) -> None:
    """Gives the critic its own fixed rate `critic_lr` [1/step] for the rest of the run, the actor
    keeping the run's rate (`--critic-lr`; fixed schedule only: rsl-rl's adaptive rule sets every
    group to one rate). The optimizer's state is kept; checkpoints store one group at the actor's
    rate (`SlungRunner.save`)."""
    alg = runner.alg
    runner.saved_rate = alg.learning_rate
    alg.set_param_groups(
        [(list(alg.actor.parameters()), alg.learning_rate), (list(alg.critic.parameters()), critic_lr)]
    )


class AnchorToStart:
    """A step pre-hook (`torch.optim.Optimizer.register_step_pre_hook`) that, before every
    optimizer step, adds the gradient of ``coef * KL(pi_start || pi)`` averaged over `sample`
    observations drawn from the current rollout, where ``pi_start`` is a frozen copy of the actor
    (network and observation normalizer) as it is when the hook is made.

    With the actor's action std fixed by the fine-tune, the KL between the two Gaussians is
    ``0.5 * sum(((mu - mu_start) / std)**2)`` per observation (actions in the normalized command
    units of the task, std likewise): a restoring force on the mean that PPO's per-update trust
    region (clip, desired KL) does not give, since that bounds each update and not their sum. The
    hook runs after rsl-rl has clipped the PPO gradient's norm, so its gradient is not clipped.
    `kl` holds the last mini-batch's KL (NaN before the first step)."""

    def __init__(self, alg: Any, coef: float, sample: int = 2048) -> None:
        self.alg, self.coef, self.sample = alg, coef, sample
        with torch.no_grad():
            # A forward pass without autograd, so that the distribution the actor keeps from its
            # last pass holds no graph (deepcopy refuses tensors that are not graph leaves).
            alg.actor(alg.storage.observations[0], stochastic_output=True)
        self.start = copy.deepcopy(alg.actor).eval()
        for p in self.start.parameters():
            p.requires_grad_(False)
        self.kl = float("nan")

    def __call__(self, optimizer: torch.optim.Optimizer, args: Any, kwargs: Any) -> None:
        alg = self.alg
        dist = alg.actor.distribution
        obs = alg.storage.observations.flatten(0, 1)
        idx = torch.randint(0, int(obs.batch_size[0]), (min(self.sample, int(obs.batch_size[0])),))
        batch = obs[idx]
        with torch.no_grad():
            mu_start = self.start(batch)
            std = dist.std_param.clamp(*dist.std_range) if hasattr(dist, "std_param") else dist.log_std_param.exp()
        mu = alg.actor(batch)
        kl = 0.5 * (((mu - mu_start) / std.detach()) ** 2).sum(-1).mean()
        (self.coef * kl).backward()
        self.kl = float(kl.detach())


def anchor_to_start(runner: SlungRunner, coef: float, sample: int = 2048) -> AnchorToStart:
    """Keeps the actor near the policy it starts from (`--anchor-coef`): registers an
    `AnchorToStart` on the runner's optimizer, and has the runner's log print its KL with every
    iteration from now on. Checkpoints store the optimizer's state as before (hooks are not
    state)."""
    anchor = AnchorToStart(runner.alg, coef, sample)
    runner.alg.optimizer.register_step_pre_hook(anchor)
    runner.logger.anchor = anchor
    return anchor


def grow_observation(checkpoint: dict, obs_dim: int) -> dict:
    """A copy of `checkpoint` whose actor and critic take `obs_dim` observations instead of fewer.

    For a task whose observation extends the checkpoint's: the first entries must mean what
    they meant (e.g. the race task's `observe_gates`, which appends values). The first layer
    gets zero weights for the new entries, so the grown networks compute exactly what the old
    ones did; the normalizers get mean 0 and std 1 there (see `fit_new_normalizer_entries`).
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
        s
        for s in opt.get("state", {}).values()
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


def fit_new_normalizer_entries(runner: SlungRunner, env: SlungVecEnv, first_new: int, steps: int) -> None:
    """Sets the normalizer statistics of observation entries `first_new:` from `steps` steps of
    the loaded policy, so the grown networks see them on the usual scale from the start (through
    each normalizer's `load_state_dict`; its sample count is kept)."""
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
        state = {k: v.clone() for k, v in norm.state_dict().items()}
        state["_mean"][..., first_new:] = mean
        state["_var"][..., first_new:] = var
        state["_std"][..., first_new:] = var.sqrt()
        norm.load_state_dict(state)
