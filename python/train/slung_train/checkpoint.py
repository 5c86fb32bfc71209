"""slung_train's training checkpoints: rsl-rl checkpoints (`model_<it>.pt`) with slung's infos,
read back with those infos checked, and files written atomically.

A checkpoint is the dict rsl-rl's `OnPolicyRunner.save` writes (`actor_state_dict`,
`critic_state_dict`, `optimizer_state_dict`, `iter`: the last finished iteration) whose
`infos[INFOS_KEY]` holds slung's own data: the task TOML (`task_spec`), `task_name`,
`obs_dim`, `act_dim`, the rsl-rl configuration (`train_cfg`), the command line, `iterations`
run and the env's step counter (`env_steps_taken`, the race curriculum's clock).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from slung_train.export import INFOS_KEY, default_file_mode

__all__ = ["INFOS_KEY", "atomic_write_bytes", "atomic_write_text", "read_checkpoint"]


def atomic_write_bytes(path: Path, write: Callable[[str], Any]) -> None:
    """Calls `write(tmp_path)` then renames the temporary file onto `path`, with the mode a plain
    `open()` would give it: a reader never sees a partial file."""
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


def atomic_write_text(path: Path, text: str) -> None:
    """Writes `text` (UTF-8) to `path` atomically (`atomic_write_bytes`)."""
    atomic_write_bytes(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def read_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, Any]]:
    """The checkpoint dict at `path` (on the CPU) and its slung infos; exits naming the file when
    it carries none (not written by `slung_train.train`)."""
    saved = torch.load(path, map_location="cpu", weights_only=False)
    infos = (saved.get("infos") or {}).get(INFOS_KEY)
    if infos is None:
        raise SystemExit(f"{path}: not a slung_train checkpoint (no infos['{INFOS_KEY}'])")
    return saved, infos
