"""Several training processes under torchrun: which process this is, and `--nproc`'s launch.

    python -m slung_train.train --nproc 2 --task hover3 --envs 100 ...       # this machine
    torchrun --standalone --nproc-per-node 2 -m slung_train.train --task hover3 ...   # the same
    torchrun --nnodes 2 --nproc-per-node 2 --node-rank R --rdzv-backend c10d \\
        --rdzv-endpoint HOST:29400 -m slung_train.train --task hover3 ...     # on each machine

Each process owns its own vectorized env of `--envs` envs, seeded `--seed + rank` (torch and
NumPy too), so the processes collect independent samples; rsl-rl's PPO averages the gradients
of each mini-batch over the processes (`all_reduce`, gloo backend on CPU), all-reduces its
observation normalizers' statistics and the KL of the adaptive rate, so every process holds the
same networks after every update (checked: `distributed_runner.SlungDistributedPPO`). One
update then learns from N x `--envs` x `--steps-per-env` samples. Only rank 0 writes the run
directory (checkpoints, TensorBoard, task.toml, train_cfg.json, the export, the summary).

`Processes` reads torchrun's environment (`RANK`, `LOCAL_RANK`, `WORLD_SIZE`,
`LOCAL_WORLD_SIZE`; one process of one when they are absent) and opens the gloo process group;
`launch` is what `--nproc N` does outside torchrun: it re-runs the same command line under
`python -m torch.distributed.run --standalone --nproc-per-node N` (a free local port).
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any, TypeVar

import torch.distributed as dist

T = TypeVar("T")


def under_torchrun() -> bool:
    """True in a process that torchrun (torch.distributed.run) started."""
    return "TORCHELASTIC_RUN_ID" in os.environ or "LOCAL_WORLD_SIZE" in os.environ


def _env_int(name: str, default: int) -> int:
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        return int(text)
    except ValueError:
        raise SystemExit(f"environment variable {name}={text!r} is not an integer (set by torchrun)") from None


@dataclass(frozen=True)
class Processes:
    """This process's place among the training processes (torchrun's ranks).

    `rank` in [0, world_size) over all machines, `local_rank` in [0, local_world_size) on
    this machine."""

    rank: int = 0
    local_rank: int = 0
    world_size: int = 1
    local_world_size: int = 1

    @classmethod
    def from_env(cls) -> Processes:
        """From torchrun's variables; one process of one without them. Exits on bad values."""
        p = cls(
            rank=_env_int("RANK", 0),
            local_rank=_env_int("LOCAL_RANK", 0),
            world_size=_env_int("WORLD_SIZE", 1),
            local_world_size=_env_int("LOCAL_WORLD_SIZE", 1),
        )
        if p.world_size < 1 or not 0 <= p.rank < p.world_size:
            raise SystemExit(f"RANK={p.rank} must be in [0, WORLD_SIZE={p.world_size})")
        if p.local_world_size < 1 or not 0 <= p.local_rank < p.local_world_size:
            raise SystemExit(f"LOCAL_RANK={p.local_rank} must be in [0, LOCAL_WORLD_SIZE={p.local_world_size})")
        return p

    @property
    def distributed(self) -> bool:
        """More than one process: gradients are averaged over them."""
        return self.world_size > 1

    @property
    def writes(self) -> bool:
        """Whether this process writes the run directory (rank 0 only)."""
        return self.rank == 0

    def init(self) -> None:
        """Opens the gloo process group (env:// rendezvous from torchrun's MASTER_ADDR/PORT) when
        distributed and not open yet."""
        if self.distributed and not dist.is_initialized():
            dist.init_process_group(backend="gloo", rank=self.rank, world_size=self.world_size)

    def close(self) -> None:
        """Waits for every process, then closes the process group (if this opened one)."""
        if self.distributed and dist.is_initialized():
            dist.barrier()
            dist.destroy_process_group()

    def agree(self, value: T) -> T:
        """Rank 0's `value` on every process (e.g. the default run directory, named after the
        time); `value` itself when not distributed."""
        if not self.distributed:
            return value
        box: list[Any] = [value]
        dist.broadcast_object_list(box, src=0)
        return box[0]

    def seed(self, base: int, same: bool = False) -> int:
        """This process's seed: `base + rank` (independent samples), or `base` with `same`."""
        return base if same else base + self.rank

    def threads(self, requested: int) -> int:
        """Rust env threads: `requested`, or with 0 (all cores) the cores shared out among this
        machine's processes (at least 1 each)."""
        if requested > 0 or self.local_world_size == 1:
            return requested
        return max(1, (os.cpu_count() or 1) // self.local_world_size)


def check_nproc(nproc: int) -> None:
    """Refuses an `--nproc` that disagrees with torchrun's `--nproc-per-node` (under torchrun,
    `--nproc` is 1 or the same number)."""
    if nproc < 1:
        raise SystemExit(f"--nproc must be at least 1, got {nproc}")
    if under_torchrun():
        local = _env_int("LOCAL_WORLD_SIZE", 1)
        if nproc not in (1, local):
            raise SystemExit(
                f"--nproc {nproc} under torchrun --nproc-per-node {local}: leave --nproc out under torchrun"
            )


def without_nproc(argv: list[str]) -> list[str]:
    """`argv` less its `--nproc N` / `--nproc=N` (torchrun's own parser would take `--nproc`
    for an abbreviation of its `--nproc-per-node`, wherever it stands)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == "--nproc":
            skip = True
        elif not arg.startswith("--nproc="):
            out.append(arg)
    return out


def launch(argv: list[str], nproc: int) -> int:
    """Runs `python -m slung_train.train ARGV` (less `--nproc`) in `nproc` processes on this
    machine under torchrun (`--standalone`: rendezvous on a free local port) and returns its
    exit code. The processes inherit this one's environment (PYTHONPATH, threads)."""
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        f"--nproc-per-node={nproc}",
        "-m",
        "slung_train.train",
        *without_nproc(argv),
    ]
    env = dict(os.environ)
    # torchrun sets OMP_NUM_THREADS=1 (and warns) unless given; the trainer sets torch's threads.
    env.setdefault("OMP_NUM_THREADS", "1")
    print(f"--nproc {nproc}: {' '.join(cmd[1:])}", flush=True)
    return subprocess.run(cmd, env=env).returncode


def default_backend() -> str:
    """The process group's backend ("gloo" on CPU), for the run's summary."""
    return str(dist.get_backend()) if dist.is_initialized() else "none"
