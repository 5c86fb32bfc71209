"""Turns an exported slung policy (ONNX) back into a trainable `slung_train` checkpoint.

A shipped policy is an ONNX file (`slung_train.export`): the actor's observation normalizer
and MLP, with the task it was trained on in the metadata. Its training checkpoint (`.pt`) may be
gone, and with it every later fine-tune would have to start from scratch. This module reads the
actor back, exactly (the file is read by `slung_train.policy.read_policy`, which this module
re-exports with `NORMALIZER_EPS` and `task_file`):

* normalizer: the graph's ``(obs - mean) / denom`` gives ``_mean`` and ``_std = denom - eps``
  (rsl-rl's ``EmpiricalNormalization``, eps 0.01), ``_var = _std**2``, and a sample count of
  `NORMALIZER_COUNT` so that new rollouts move the statistics as little as they would move those
  of a long-trained checkpoint;
* MLP: the Gemm layers (with their ELU activations) in graph order, as ``mlp.0``, ``mlp.2``, …;
* action std: not in the graph (the export writes the deterministic mean), so it is set from
  the caller's `std`.

The critic is not in the file: the checkpoint gets a freshly initialized critic of the same
hidden sizes, with the actor's normalizer statistics (both see the same observation). Train it
before the actor moves (`python -m slung_train.train --init-from POLICY.onnx --critic-warmup N`).

Only graphs of the exported form are accepted (Sub, Div, then Gemm/Elu pairs ending in a Gemm);
anything else is refused with a `ValueError` naming what differs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from slung_train.export import INFOS_KEY, build_actor
from slung_train.policy import NORMALIZER_EPS, read_policy, task_file

__all__ = ["NORMALIZER_COUNT", "NORMALIZER_EPS", "checkpoint_from_onnx", "model_cfgs", "read_policy", "task_file"]

#: Sample count given to the imported normalizers (about what 30 000 iterations of 100 envs ×
#: 64 steps leave): new rollouts then barely move the statistics the actor was trained with.
NORMALIZER_COUNT = 100_000_000


def model_cfgs(hidden: list[int], activation: str, std: float) -> dict[str, dict]:
    """The `actor`/`critic` entries of a train config for an MLP with these hidden sizes (as
    `slung_train.train.make_train_cfg` writes them)."""
    actor = {
        "class_name": "MLPModel",
        "hidden_dims": list(hidden),
        "activation": activation,
        "obs_normalization": True,
        "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": float(std), "std_type": "scalar"},
    }
    critic = {
        "class_name": "MLPModel",
        "hidden_dims": list(hidden),
        "activation": activation,
        "obs_normalization": True,
    }
    return {"actor": actor, "critic": critic}


def checkpoint_from_onnx(path: str | os.PathLike, std: float | Sequence[float], seed: int = 0) -> dict[str, Any]:
    """A `slung_train` checkpoint dict (as `torch.save` would store it; no optimizer state, iteration
    0) whose actor computes exactly what the ONNX policy does, with action std `std` (one value for
    every action dimension, or one per dimension: an exported file does not store the std), and
    whose critic is freshly initialized (seeded with `seed`) with the actor's normalizer statistics."""
    values = np.asarray(std, dtype=np.float64)
    stds = [float(values)] if values.ndim == 0 else [float(v) for v in values.ravel()]
    if not stds or not all(math.isfinite(v) and v > 0 for v in stds):
        raise ValueError(f"action std must be finite and positive, got {std}")
    pol = read_policy(path)
    if len(stds) not in (1, pol["act_dim"]):
        raise ValueError(f"{len(stds)} action std values for a policy with {pol['act_dim']} action dimensions")
    hidden = [int(w.shape[0]) for w, _ in pol["layers"][:-1]]
    cfgs = model_cfgs(hidden, pol["activation"], stds[0])
    torch.manual_seed(seed)
    actor = build_actor(pol["obs_dim"], pol["act_dim"], cfgs["actor"])
    critic = build_actor(pol["obs_dim"], 1, {**cfgs["critic"]})
    sd = actor.state_dict()
    linear_keys = sorted(
        {k.rsplit(".", 1)[0] for k in sd if k.startswith("mlp.") and k.endswith(".weight")},
        key=lambda k: int(k.split(".")[1]),
    )
    if len(linear_keys) != len(pol["layers"]):
        raise ValueError(f"{path}: {len(pol['layers'])} layers, the rsl-rl actor has {len(linear_keys)}")
    for key, (w, b) in zip(linear_keys, pol["layers"]):
        sd[f"{key}.weight"] = torch.from_numpy(w.copy())
        sd[f"{key}.bias"] = torch.from_numpy(b.copy())
    csd = critic.state_dict()
    for target in (sd, csd):
        target["obs_normalizer._mean"] = torch.from_numpy(pol["mean"].copy()).unsqueeze(0)
        target["obs_normalizer._std"] = torch.from_numpy(pol["std"].copy()).unsqueeze(0)
        target["obs_normalizer._var"] = torch.from_numpy((pol["std"] ** 2).astype(np.float32)).unsqueeze(0)
        target["obs_normalizer.count"] = torch.tensor(NORMALIZER_COUNT, dtype=torch.long)
    for k in sd:
        if k.startswith("distribution."):
            name = k.rsplit(".", 1)[1]
            std_t = torch.tensor(stds, dtype=sd[k].dtype).expand(sd[k].shape)
            sd[k] = torch.log(std_t).clone() if "log" in name else std_t.clone()
    actor.load_state_dict(sd)
    critic.load_state_dict(csd)
    infos = {
        "task_name": pol["task_name"],
        "task_spec": pol["task_spec"],
        "obs_dim": pol["obs_dim"],
        "act_dim": pol["act_dim"],
        "train_cfg": {"actor": cfgs["actor"], "critic": cfgs["critic"]},
        "train_command": pol["train_command"],
        "onnx_source": str(path),
        "onnx_iterations": pol["iterations"],
    }
    return {
        "actor_state_dict": actor.state_dict(),
        "critic_state_dict": critic.state_dict(),
        "optimizer_state_dict": None,
        "iter": 0,
        "infos": {INFOS_KEY: infos},
    }
