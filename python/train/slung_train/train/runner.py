"""The training run: the env, the rsl-rl configuration, the runner, its log and its checkpoints.

`train` is what `python -m slung_train.train` does once its options are checked
(`slung_train.train.cli`): it resolves the run directory and the task, seeds torch and NumPy,
builds the env (`SlungVecEnv`) and the rsl-rl configuration (`make_train_cfg`), constructs the
runner (`SlungRunner`), applies the fine-tune options (`slung_train.train.finetune`), runs PPO,
exports the policy and writes `train_summary.json`, printing it on stdout; under `--quiet` that
JSON is all it prints there. Under torchrun (`--nproc`) each process seeds with `--seed` + rank,
builds `SlungDistributedRunner` (`distributed_runner`) and only rank 0 writes the run directory
and prints (`distributed.Processes`).

`SlungRunner` is rsl-rl-lib 5.5.1's `OnPolicyRunner` with slung's algorithm (`SlungPPO`, which
can regroup its optimizer for the fine-tune options), slung's logger (`SlungLogger`, which adds
up the collection and learning times and shows the run's progress:
`slung_train.train.progress`) and checkpoints written atomically with slung's infos.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from slung_train.checkpoint import INFOS_KEY, atomic_write_bytes, atomic_write_text
from slung_train.env import SlungVecEnv
from slung_train.export import export_onnx
from slung_train.train import finetune
from slung_train.train.distributed import Processes, default_backend
from slung_train.train.progress import IterationProgress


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


class SlungPPO(PPO):
    """rsl-rl's `PPO`, whose optimizer can be regrouped (per-group rates) and whose rate can be
    set, keeping Adam's state: what the fine-tune options need (`slung_train.train.finetune`)."""

    # Set by rsl-rl's PPO.__init__ (rsl-rl-lib 5.5.1), declared here for the type checker.
    optimizer: torch.optim.Optimizer
    schedule: str
    learning_rate: float

    def set_param_groups(self, groups: list[tuple[list[torch.nn.Parameter], float]]) -> None:
        """Replaces the optimizer by one of the same class and settings whose parameter groups are
        `groups` (parameters, rate [1/step]), keeping every parameter's state (Adam's moments and
        step)."""
        old = self.optimizer
        defaults = {k: v for k, v in old.defaults.items() if k != "lr"}
        new = type(old)([{"params": params, "lr": lr} for params, lr in groups], **defaults)
        for params, _ in groups:
            for p in params:
                if p in old.state:
                    new.state[p] = old.state[p]
        self.optimizer = new

    def set_learning_rate(self, lr: float) -> None:
        """Sets the rate PPO steps at now and the one its schedule starts from [1/step], in every
        parameter group."""
        self.learning_rate = lr
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    @contextlib.contextmanager
    def fixed_rate(self, lr: float) -> Iterator[None]:
        """Within: PPO's schedule is "fixed" at rate `lr` [1/step] (the optimizer's groups keep
        the rates they have: `set_param_groups`); afterwards the schedule and the rate it had."""
        schedule, rate = self.schedule, self.learning_rate
        self.schedule, self.learning_rate = "fixed", lr
        try:
            yield
        finally:
            self.schedule, self.learning_rate = schedule, rate


class SlungLogger(Logger):
    """rsl-rl's `Logger` that also adds up each iteration's collection and learning times
    [s] and counts the iterations logged, prints the anchor's KL (`--anchor-coef`) after
    each iteration's log, and shows the run's progress (`progress`): rsl-rl's per-iteration
    block where `progress.print_block`, else a bar or nothing (its TensorBoard scalars are
    written either way)."""

    def __init__(self, *args: Any, progress: IterationProgress | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        #: What the run shows per iteration (default: as the process's streams allow).
        self.progress = progress if progress is not None else IterationProgress(quiet=False)
        #: Seconds spent collecting rollouts, and in PPO's updates, over the iterations logged.
        self.collect_time = 0.0
        self.learn_time = 0.0
        #: Iterations logged (run) by this process.
        self.iterations_run = 0
        #: The last mini-batch's KL to the start policy under `--anchor-coef`
        #: (`finetune.AnchorToStart`), printed with every iteration's log while set.
        self.anchor: finetune.AnchorToStart | None = None

    def log(self, *args: Any, **kwargs: Any) -> None:
        self.collect_time += kwargs["collect_time"]
        self.learn_time += kwargs["learn_time"]
        self.iterations_run += 1
        if self.progress.print_block:
            super().log(*args, **kwargs)
            if self.anchor is not None:
                print(f"{'Anchor KL (last mini-batch):':>40} {self.anchor.kl:.4f}")
        else:
            with contextlib.redirect_stdout(io.StringIO()):
                super().log(*args, **kwargs)
        self.progress.iteration(
            it=kwargs["it"],
            start_it=kwargs["start_it"],
            total_it=kwargs["total_it"],
            iteration_time=kwargs["collect_time"] + kwargs["learn_time"],
            mean_reward=statistics.mean(self.rewbuffer) if self.rewbuffer else None,
            extra=None if self.anchor is None else {"anchor_kl": f"{self.anchor.kl:.4f}"},
        )


#: `SlungPPO` as rsl-rl's `resolve_callable` reads a class name.
SLUNG_PPO = f"{__name__}:SlungPPO"


class SlungRunner(OnPolicyRunner):
    """`OnPolicyRunner` with `SlungPPO` and `SlungLogger` (showing `progress`), whose checkpoints
    are written atomically and carry slung's infos (`infos["slung"]`)."""

    alg: SlungPPO
    logger: SlungLogger
    #: The algorithm rsl-rl builds (`resolve_callable` name), a `SlungPPO`.
    algorithm_class: str = SLUNG_PPO

    def __init__(
        self,
        env: SlungVecEnv,
        train_cfg: dict,
        log_dir: str | None,
        slung_infos: dict,
        progress: IterationProgress | None = None,
    ) -> None:
        # rsl-rl builds the algorithm named by `algorithm.class_name` (`resolve_callable`): slung's
        # PPO, named in the runner's own copy of the configuration only, so that train_cfg.json and
        # the checkpoints' infos keep rsl-rl's "PPO" (the algorithm is PPO's, unchanged).
        cfg = dict(train_cfg, algorithm=dict(train_cfg["algorithm"], class_name=self.algorithm_class))
        super().__init__(env, cfg, log_dir=log_dir, device="cpu")
        # `OnPolicyRunner.__init__` builds its `Logger` itself (no factory to override; the
        # logger only holds buffers until `learn` opens its writer): the same one, as SlungLogger.
        self.logger = SlungLogger(
            log_dir=log_dir,
            cfg=self.cfg,
            env_cfg=self.env.cfg,
            num_envs=self.env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
            progress=progress,
        )
        self.slung_infos = slung_infos
        #: The rate a checkpoint's one parameter group is stored at while the optimizer holds two
        #: (the actor's and the critic's: a critic warm-up, `finetune.critic_warmup`, or
        #: `--critic-lr`, `finetune.split_critic_rate`): the actor's rate of the run.
        self.saved_rate = 0.0

    @property
    def collect_time(self) -> float:
        """Seconds spent collecting rollouts in this process's iterations."""
        return self.logger.collect_time

    @property
    def learn_time(self) -> float:
        """Seconds spent in PPO's updates in this process's iterations."""
        return self.logger.learn_time

    @property
    def iterations_run(self) -> int:
        """Iterations run by this process."""
        return self.logger.iterations_run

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
        atomic_write_bytes(Path(path), lambda tmp: torch.save(saved, tmp))
        self.logger.save_model(path, self.current_learning_iteration)


def set_demo_starts(env: SlungVecEnv, args: argparse.Namespace, task: str) -> None:
    """`--demo`: a share `--demo-fraction` of the training resets start on the reference lap
    of `args.demo` (`slung_train.demo.load`): a point-mass line's samples of the laps
    `--demo-laps`, or a `slung plan` full-model lap's nodes as whole states; flying toward
    `--demo-gates` (1-based; default all). Exits naming a bad file or option."""
    if not 0.0 <= args.demo_fraction <= 1.0:
        raise SystemExit(f"--demo-fraction must be in [0, 1], got {args.demo_fraction}")
    from slung_train import demo as demos

    try:
        demo = demos.load(args.demo, tuple(args.demo_laps), task, tuple(args.overrides or ()))
        if args.demo_gates is not None:
            demo = demo.keep_gates([g - 1 for g in args.demo_gates])
        demo.set_on(env.raw, args.demo_fraction)
    except ValueError as e:
        raise SystemExit(f"--demo {args.demo}: {e}") from None
    gates = "" if args.demo_gates is None else f", toward gates {' '.join(map(str, args.demo_gates))}"
    if demo.kind == "states":
        toward = f" ({gates.removeprefix(', ')})" if gates else ""
        what = f"planned states of {args.demo}{toward}"
    else:
        what = f"samples of {args.demo} ({', '.join(args.demo_laps)}{gates})"
    print(f"demo starts: {len(demo)} {what}, {args.demo_fraction:g} of the training resets")


def train(args: argparse.Namespace, command: str) -> dict[str, Any]:
    """Runs the training that the checked options `args` (`cli.validate`) describe; `command`
    is the command line recorded in the checkpoints and the ONNX file. Prints the summary
    written to `OUT/train_summary.json` on stdout and returns it. Under `--quiet` nothing else
    reaches stdout (rsl-rl's and slung's notes and per-iteration blocks are dropped) and no bar
    is drawn; otherwise `IterationProgress` decides between bar and blocks."""
    # What the run shows, decided on the streams as they are before --quiet silences stdout.
    progress = IterationProgress(quiet=args.quiet)
    # Under torchrun: this process's rank; only rank 0 writes (slung_train.train.distributed).
    procs = Processes.from_env()
    procs.init()
    with contextlib.redirect_stdout(io.StringIO()) if args.quiet else contextlib.nullcontext():
        summary = _train(args, command, progress, procs)
    if procs.writes:
        print(json.dumps(summary, indent=2))
    procs.close()
    return summary


def _train(args: argparse.Namespace, command: str, progress: IterationProgress, procs: Processes) -> dict[str, Any]:
    """`train` but the summary's print: everything from the options to `train_summary.json`."""
    # Checkpoints to start from, read before anything is written.
    start = finetune.load_sources(args)

    if args.out is None:
        if args.resume:
            args.out = str(Path(args.resume).resolve().parent)
        else:
            args.out = os.path.join("runs", f"{args.task or 'hover1'}-{time.strftime('%Y%m%d-%H%M%S')}")
    args.out = procs.agree(args.out)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    task = args.task or start.own_task(out) or "hover1"

    threads = procs.threads(args.threads)
    torch_threads = args.torch_threads or (threads if threads > 0 else os.cpu_count() or 1)
    torch.set_num_threads(torch_threads)
    seed = procs.seed(args.seed, same=args.rank_seeds == "same")
    torch.manual_seed(seed)
    np.random.seed(seed)

    env = SlungVecEnv(
        task, num_envs=args.envs, seed=seed, threads=threads, log_interval=args.steps_per_env, overrides=args.overrides
    )
    if args.demo:
        set_demo_starts(env, args, task)
    start.fit_env(env, task, out)
    train_cfg = make_train_cfg(args)
    finetune.network_cfgs(train_cfg, start, args)
    if procs.writes and (out / "task.toml").resolve() != Path(task).resolve():
        atomic_write_text(out / "task.toml", env.task_spec)
    if procs.writes:
        atomic_write_text(out / "train_cfg.json", json.dumps(train_cfg, indent=2) + "\n")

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
        "processes": procs.world_size,
    }
    runner_class: type[SlungRunner] = SlungRunner
    if procs.distributed:
        from slung_train.train.distributed_runner import SlungDistributedRunner

        runner_class = SlungDistributedRunner
    runner = runner_class(env, train_cfg, log_dir=str(out), slung_infos=infos, progress=progress)
    start.load_into(runner, env, args)
    start_it = runner.current_learning_iteration

    wall0 = time.perf_counter()
    main_iterations, random_ep_len = finetune.before_learning(runner, args)
    runner.learn(num_learning_iterations=main_iterations, init_at_random_ep_len=random_ep_len)
    wall = time.perf_counter() - wall0

    last_it = runner.current_learning_iteration
    checkpoint = out / f"model_{last_it}.pt"
    onnx_path = None
    if not args.no_export and procs.writes:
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
        "processes": procs.world_size,
        "backend": default_backend() if procs.distributed else None,
        "synced_updates": getattr(runner.alg, "synced_updates", None),
        "threads": threads,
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
    if procs.writes:
        atomic_write_text(out / "train_summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
