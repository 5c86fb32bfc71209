"""`SlungDistributedRunner`: `SlungRunner` with rsl-rl's multi-process mode on the gloo backend (CPU).

rsl-rl-lib 5.5.1's `OnPolicyRunner._configure_multi_gpu` opens an nccl process group and puts
each process on `cuda:LOCAL_RANK`; everything after it is backend-neutral: `learn` broadcasts
rank 0's networks at the start (`PPO.broadcast_parameters`), `PPO.update` all-reduces each
mini-batch's gradients (`reduce_parameters`, the mean over the processes) and the KL that the
adaptive rate reads (rank 0 decides the rate and broadcasts it), the observation normalizers
all-reduce their batch statistics, and the logger writes from rank 0 only. So this runner only
replaces `_configure_multi_gpu`: the process group is gloo (opened by
`distributed.Processes.init`) and the device stays "cpu".

`SlungDistributedPPO` checks after every update that all processes hold bit-identical
networks (a SHA-256 of every actor and critic tensor, normalizers and action std included,
gathered from all ranks): a process that drifted would train another policy unnoticed.
"""

from __future__ import annotations

import hashlib
import os
from typing import Any

import torch
import torch.distributed as dist

from slung_train.train.runner import SlungPPO, SlungRunner


def network_digest(modules: list[torch.nn.Module]) -> torch.Tensor:
    """SHA-256 of the names and bytes of every tensor in the modules' state dicts, as 4 int64."""
    h = hashlib.sha256()
    for module in modules:
        for name, tensor in module.state_dict().items():
            h.update(name.encode())
            h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return torch.frombuffer(bytearray(h.digest()), dtype=torch.int64).clone()


class SlungDistributedPPO(SlungPPO):
    """`SlungPPO` that checks, after each update, that every process has the same networks."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        #: Updates after which the processes' networks were found identical.
        self.synced_updates = 0

    def update(self) -> dict[str, float]:
        losses = super().update()
        if self.is_multi_gpu:
            self.check_in_sync()
        return losses

    def check_in_sync(self) -> None:
        """Raises `RuntimeError` unless every rank's actor and critic are bit-identical."""
        mine = network_digest([self._raw_actor, self._raw_critic])
        every = [torch.empty_like(mine) for _ in range(self.gpu_world_size)]
        dist.all_gather(every, mine)
        differ = [r for r, d in enumerate(every) if not torch.equal(d, every[0])]
        if differ:
            raise RuntimeError(
                f"after update {self.synced_updates + 1} the networks of ranks {differ} differ from rank 0's"
            )
        self.synced_updates += 1


#: `SlungDistributedPPO` as rsl-rl's `resolve_callable` reads a class name.
SLUNG_DISTRIBUTED_PPO = f"{__name__}:SlungDistributedPPO"


class SlungDistributedRunner(SlungRunner):
    """`SlungRunner` for torchrun's processes: gloo on CPU instead of nccl on `cuda:LOCAL_RANK`.

    The gloo process group must be open (`distributed.Processes.init`) before construction."""

    algorithm_class = SLUNG_DISTRIBUTED_PPO
    alg: SlungDistributedPPO

    def _configure_multi_gpu(self) -> None:
        # rsl-rl's names ("gpu_*", cfg["multi_gpu"]) kept: PPO and the logger read them.
        self.gpu_world_size = int(os.getenv("WORLD_SIZE", "1"))
        self.is_distributed = self.gpu_world_size > 1
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.gpu_global_rank = int(os.getenv("RANK", "0"))
        if not self.is_distributed:
            self.gpu_local_rank = self.gpu_global_rank = 0
            self.cfg["multi_gpu"] = None
            return
        if self.device != "cpu":
            raise ValueError(f"SlungDistributedRunner runs on the CPU, got device {self.device!r}")
        if not dist.is_initialized():
            raise RuntimeError("open the gloo process group first (slung_train.train.distributed.Processes.init)")
        if dist.get_world_size() != self.gpu_world_size or dist.get_rank() != self.gpu_global_rank:
            raise RuntimeError(
                f"the process group (rank {dist.get_rank()} of {dist.get_world_size()}) disagrees with "
                f"RANK={self.gpu_global_rank}, WORLD_SIZE={self.gpu_world_size}"
            )
        self.cfg["multi_gpu"] = {
            "global_rank": self.gpu_global_rank,
            "local_rank": self.gpu_local_rank,
            "world_size": self.gpu_world_size,
        }
