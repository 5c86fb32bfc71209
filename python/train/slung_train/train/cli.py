"""The command line of `python -m slung_train.train`: its options, their checks, and `main`.

`parse_args` defines the options (the contract: the README's table documents them), `validate`
refuses bad combinations with a `SystemExit` naming the option and fills in the defaults that
depend on other options, and `main` runs the training (`slung_train.train.runner.train`).
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from typing import Any

from slung_train.train import distributed
from slung_train.train.finetune import is_onnx
from slung_train.train.runner import train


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


def build_parser() -> argparse.ArgumentParser:
    """The parser of `python -m slung_train.train`'s options (also read by `slung_train.recipe`,
    which checks a recipe's options against it)."""
    p = argparse.ArgumentParser(
        prog="python -m slung_train.train",
        description="Train a slung task with rsl-rl PPO on the Rust vectorized env.",
    )
    p.add_argument(
        "--recipe",
        default=None,
        metavar="NAME|TOML",
        help="run a whole training recipe instead (first argument only: `--recipe NAME [--out DIR] [--export FILE]`; "
        "see python -m slung_train.recipe --help)",
    )
    p.add_argument(
        "--task",
        default=None,
        help="builtin task name or task .toml (default hover1, or the checkpoint's task on --resume/--init-from)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of the task, e.g. --set sim.substeps=4 (TOML value; repeatable; "
        "the resolved task is what the checkpoints and the export carry)",
    )
    p.add_argument("--iterations", type=int, default=300, help="PPO iterations to run (more, on --resume)")
    p.add_argument("--envs", type=int, default=100, help="parallel envs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--out",
        default=None,
        help="run directory (default runs/<task>-<time>, or the checkpoint's directory on --resume)",
    )
    p.add_argument(
        "--resume",
        default=None,
        metavar="CKPT",
        help="continue from this checkpoint (weights, optimizer, normalizer, iteration)",
    )
    p.add_argument(
        "--init-from",
        default=None,
        metavar="CKPT",
        help="warm start: load actor and critic (incl. normalizers) from a checkpoint of another task with the "
        "same sizes (progressive training: circle → figure8 → split_s); optimizer and iteration start fresh. "
        "An exported policy (.onnx, e.g. policies/race3.onnx) gives the actor exactly, a fresh critic "
        "(see --critic-warmup) and the action std of --reset-std (else --init-std)",
    )
    p.add_argument(
        "--critic-warmup",
        type=int,
        default=None,
        metavar="N",
        help="with --init-from: the first N of --iterations train only the critic (actor and action std "
        "frozen, fixed rate --critic-warmup-lr), so that a fresh critic's first advantages do not move a "
        "trained actor; default 100 for an .onnx warm start, else 0",
    )
    p.add_argument(
        "--critic-warmup-lr",
        type=float,
        default=None,
        help="learning rate of the critic warm-up (default --critic-lr, else 1e-3)",
    )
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
    p.add_argument(
        "--nproc",
        type=int,
        default=1,
        metavar="N",
        help="train in N processes on this machine (torchrun --standalone, gloo backend): each runs --envs "
        "envs seeded --seed + rank, the gradients are averaged over them, rank 0 writes the run "
        "(python/README.md: several machines)",
    )
    p.add_argument(
        "--rank-seeds",
        choices=["offset", "same"],
        default="offset",
        help="with several processes: process r seeds its env, torch and NumPy with --seed + r (offset, "
        "default), or every process with --seed (same: identical rollouts, so N processes reproduce the "
        "1-process run; a check, not a way to train)",
    )
    p.add_argument(
        "--threads", type=int, default=0, help="Rust env threads (0 = all cores, shared out among --nproc processes)"
    )
    p.add_argument(
        "--torch-threads", type=int, default=None, help="torch intra-op threads (default: --threads, or all cores)"
    )
    p.add_argument(
        "--export", default=None, metavar="ONNX", help="where to export the final policy (default OUT/policy.onnx)"
    )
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
    p.add_argument(
        "--lr",
        type=float,
        default=None,
        help="learning rate: the adaptive schedule's start, or the --schedule fixed rate; default 1e-3, "
        "or with --grow-obs the loaded optimizer's; on --resume it replaces the loaded rate",
    )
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
        metavar="LAP_JSON",
        help="reverse curriculum from a reference lap: a point-mass result (`slung plan --model pointmass "
        "--json`) whose trajectory samples become training starts, or a "
        "`slung plan` full-model result whose nodes (whole states) do (race tasks; see --demo-fraction, "
        "--demo-laps for point-mass files)",
    )
    p.add_argument(
        "--demo-fraction",
        type=float,
        default=0.25,
        help="fraction of training resets that start on a demo sample (with --demo)",
    )
    p.add_argument(
        "--demo-laps",
        nargs="+",
        choices=["first", "flying"],
        default=["first", "flying"],
        help="which of the demo file's laps to draw starts from",
    )
    p.add_argument(
        "--demo-gates",
        nargs="+",
        type=int,
        default=None,
        metavar="GATE",
        help="keep only the demo samples flying toward these gates (1-based, as in the reports; default all)",
    )
    p.add_argument("--hidden", type=int, nargs="+", default=[128, 128], help="MLP hidden sizes (actor and critic)")
    p.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations")
    p.add_argument("--no-random-ep-len", action="store_true", help="do not randomize initial episode lengths")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="print only the final summary JSON on stdout: no per-iteration log, no notes, no progress bar. "
        "Without it: a progress bar on stderr when stderr is a terminal, rsl-rl's per-iteration block on "
        "stdout otherwise (and when stdout is a file)",
    )
    return p


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line of `python -m slung_train.train`, parsed (not yet validated: `validate`)."""
    return build_parser().parse_args(argv)


def validate(args: argparse.Namespace) -> None:
    """Checks the parsed options against each other, raising `SystemExit` with a message that
    names the option, and fills in the defaults that depend on others: `args.lr_given` (whether
    `--lr` was given), `--lr` (1e-3), `--critic-warmup` (100 for an `.onnx` warm start, else 0)
    and `--critic-warmup-lr` (`--critic-lr`, else 1e-3). Checks that need the env or a loaded
    checkpoint (sizes, `--demo`) are made where those are loaded."""
    if args.recipe is not None:
        raise SystemExit(
            "--recipe must be the first argument "
            "(python -m slung_train.train --recipe NAME [--out DIR] [--export FILE])"
        )
    args.lr_given = args.lr is not None
    if args.lr is None:
        args.lr = 1e-3
    if not args.lr > 0:
        raise SystemExit(f"--lr must be positive, got {args.lr}")
    if args.resume and args.init_from:
        raise SystemExit("--resume and --init-from exclude each other")
    if args.grow_obs and not args.init_from:
        raise SystemExit("--grow-obs needs --init-from")
    init_onnx = is_onnx(args.init_from)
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
    distributed.check_nproc(args.nproc)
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


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Runs training; returns the summary written to `train_summary.json`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "--recipe":
        # `slung train --recipe NAME [--out DIR] [--export FILE]`: a whole recipe (slung_train.recipe).
        from slung_train import recipe

        return {"exit": recipe.main(argv[1:])}
    args = parse_args(argv)
    validate(args)
    if args.nproc > 1 and not distributed.under_torchrun():
        # `--nproc N`: the same command line in N processes under torchrun (which then train).
        code = distributed.launch(argv, args.nproc)
        if code != 0:
            raise SystemExit(f"training in {args.nproc} processes failed (torchrun exit code {code})")
        return {"exit": code, "processes": args.nproc}
    command = shlex.join(["python", "-m", "slung_train.train", *argv])
    return train(args, command)
