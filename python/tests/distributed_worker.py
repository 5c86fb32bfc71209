"""Run by `test_distributed.py` under torchrun (one process per rank): one short training
through `slung_train.train.main` into `OUT/RUN`, with per-rank seeds (RUN `offset`: `--rank-seeds
offset`) or the same seed on every rank (RUN `same`). One training per launch: a second
`init_process_group` after `destroy_process_group` in the same torchrun workers hung (once in
session 22, at the second training's rendezvous), and the product never does it.

Each rank records, after every PPO update, the SHA-256 of its actor and critic
(`distributed_runner.network_digest`, computed here, independently of the runner's own
check) into `OUT/<run>/digests_rank<R>.json`, so the test can compare the ranks itself.

    python -m torch.distributed.run --standalone --nproc-per-node 2 distributed_worker.py OUT RUN ARGS...
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from slung_train.train import main
from slung_train.train.distributed_runner import SlungDistributedPPO, network_digest

out, run, args = Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
rank = int(os.environ["RANK"])
digests: list[str] = []
update = SlungDistributedPPO.update


def recording_update(self: SlungDistributedPPO) -> dict[str, float]:
    losses = update(self)
    digests.append(network_digest([self._raw_actor, self._raw_critic]).numpy().tobytes().hex())
    return losses


SlungDistributedPPO.update = recording_update  # type: ignore[method-assign]
main([*args, "--rank-seeds", run, "--out", str(out / run)])
(out / run / f"digests_rank{rank}.json").write_text(json.dumps(digests))
