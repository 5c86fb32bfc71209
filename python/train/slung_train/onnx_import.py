"""Turns an exported slung policy (ONNX) back into a trainable `slung_train` checkpoint.

A shipped policy is an ONNX file (`slung_train.export`): the actor's observation normalizer
and MLP, with the task it was trained on in the metadata. Its training checkpoint (`.pt`) may be
gone, and with it every later fine-tune would have to start from scratch. This module reads the
actor back, exactly:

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

import contextlib
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import onnx
import torch
from onnx import numpy_helper

from slung_train.export import INFOS_KEY, build_actor

#: Sample count given to the imported normalizers (about what 30 000 iterations of 100 envs ×
#: 64 steps leave): new rollouts then barely move the statistics the actor was trained with.
NORMALIZER_COUNT = 100_000_000

#: rsl-rl's `EmpiricalNormalization` default epsilon, added to the std in the exported graph.
NORMALIZER_EPS = 1e-2


@contextlib.contextmanager
def task_file(spec: str) -> Iterator[str]:
    """The path of a temporary `.toml` file holding the task TOML `spec` (a policy's
    `slung.task` metadata), for `slung.VecEnv`, which loads tasks by name or file; removed on exit."""
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as fh:
        fh.write(spec)
    try:
        yield fh.name
    finally:
        os.unlink(fh.name)


def _metadata(model: onnx.ModelProto) -> dict[str, str]:
    return {p.key: p.value for p in model.metadata_props}


def read_policy(path: str | os.PathLike) -> dict[str, Any]:
    """The actor inside an exported ONNX policy: normalizer mean and std (1-D float32 arrays of
    the observation size), the linear layers as ``[(weight [out, in], bias [out]), …]`` in order,
    the activation's name, and the slung metadata (task spec, name, sizes, iterations)."""
    model = onnx.load(str(path), load_external_data=False)
    meta = _metadata(model)
    for key in ("slung.task", "slung.obs_dim", "slung.act_dim"):
        if key not in meta:
            raise ValueError(f"{path}: not a slung policy (metadata '{key}' missing)")
    inits = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    nodes = list(model.graph.node)
    ops = [n.op_type for n in nodes]
    if len(nodes) < 3 or ops[0] != "Sub" or ops[1] != "Div":
        raise ValueError(f"{path}: expected the exported form Sub, Div, Gemm…; the graph has {ops}")
    obs_name = model.graph.input[0].name
    sub, div = nodes[0], nodes[1]
    if sub.input[0] != obs_name or sub.input[1] not in inits or div.input[0] != sub.output[0] or div.input[1] not in inits:
        raise ValueError(f"{path}: the normalizer nodes do not read the observation and two constants")
    mean = np.asarray(inits[sub.input[1]], dtype=np.float32).reshape(-1)
    std = np.asarray(inits[div.input[1]], dtype=np.float32).reshape(-1) - NORMALIZER_EPS
    if not np.all(np.isfinite(mean)) or not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise ValueError(f"{path}: normalizer statistics are not finite and positive")
    layers: list[tuple[np.ndarray, np.ndarray]] = []
    activation = None
    prev = div.output[0]
    rest = nodes[2:]
    for i, node in enumerate(rest):
        want = "Gemm" if i % 2 == 0 else None
        if want == "Gemm":
            if node.op_type != "Gemm" or node.input[0] != prev or node.input[1] not in inits:
                raise ValueError(f"{path}: node {i + 2} is {node.op_type} on {list(node.input)}, expected a Gemm on {prev}")
            attrs = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
            w = np.asarray(inits[node.input[1]], dtype=np.float32)
            if attrs.get("transA", 0) != 0 or attrs.get("alpha", 1.0) != 1.0 or attrs.get("beta", 1.0) != 1.0:
                raise ValueError(f"{path}: Gemm node {i + 2} has attributes {attrs} that the export does not write")
            if attrs.get("transB", 0) == 0:
                w = w.T  # Gemm computes x @ B; torch's Linear keeps [out, in]
            b = np.asarray(inits[node.input[2]], dtype=np.float32) if len(node.input) > 2 else np.zeros(w.shape[0], np.float32)
            layers.append((np.ascontiguousarray(w), b.reshape(-1)))
        else:
            if node.op_type not in ("Elu",) or node.input[0] != prev:
                raise ValueError(f"{path}: node {i + 2} is {node.op_type}, expected the ELU after a layer")
            alpha = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}.get("alpha", 1.0)
            if abs(alpha - 1.0) > 1e-6:
                raise ValueError(f"{path}: ELU with alpha {alpha}, expected 1")
            activation = "elu"
        prev = node.output[0]
    if len(rest) % 2 == 0:
        raise ValueError(f"{path}: the graph ends in an activation, not a layer")
    if prev != model.graph.output[0].name:
        raise ValueError(f"{path}: the last layer does not write the graph's output")
    obs_dim, act_dim = int(meta["slung.obs_dim"]), int(meta["slung.act_dim"])
    if mean.shape != (obs_dim,) or layers[0][0].shape[1] != obs_dim or layers[-1][0].shape[0] != act_dim:
        raise ValueError(f"{path}: layer sizes do not match the metadata's obs/act sizes ({obs_dim}, {act_dim})")
    for (w0, _), (w1, _) in zip(layers, layers[1:]):
        if w1.shape[1] != w0.shape[0]:
            raise ValueError(f"{path}: layer sizes do not chain ({w0.shape} then {w1.shape})")
    return {
        "mean": mean,
        "std": std,
        "layers": layers,
        "activation": activation or "elu",
        "task_spec": meta["slung.task"],
        "task_name": meta.get("slung.task_name", ""),
        "obs_dim": obs_dim,
        "act_dim": act_dim,
        "iterations": int(meta.get("slung.iterations", "0")),
        "train_command": meta.get("slung.train_command", ""),
    }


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
    critic = {"class_name": "MLPModel", "hidden_dims": list(hidden), "activation": activation, "obs_normalization": True}
    return {"actor": actor, "critic": critic}


def checkpoint_from_onnx(path: str | os.PathLike, std: float | Sequence[float], seed: int = 0) -> dict[str, Any]:
    """A `slung_train` checkpoint dict (as `torch.save` would store it; no optimizer state, iteration
    0) whose actor computes exactly what the ONNX policy does, with action std `std` (one value for
    every action dimension, or one per dimension: an exported file does not store the std), and
    whose critic is freshly initialized (seeded with `seed`) with the actor's normalizer statistics."""
    stds = [float(std)] if np.isscalar(std) else [float(v) for v in std]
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
            values = torch.tensor(stds, dtype=sd[k].dtype).expand(sd[k].shape)
            sd[k] = torch.log(values).clone() if "log" in name else values.clone()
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
