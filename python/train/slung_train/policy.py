"""The one Python evaluator of an exported slung policy: reading the ONNX file, and its forward pass.

An exported policy (`slung_train.export`) is the graph ``Sub(obs, mean)``, ``Div(·, denom)``,
then ``Gemm`` layers with an ``Elu`` (alpha 1) between them, ending in a ``Gemm``: the actor's
observation normalizer and MLP, the deterministic action mean, not clipped (the env clips to
[-1, 1]). `read_policy` reads those constants back (refusing any other graph with a
`ValueError` naming what differs) and `Mlp` runs them in float32:

    x = (obs - mean) / denom;   x = elu(x @ W_i.T + b_i) for each hidden layer;   x @ W_L.T + b_L

with ``elu(x) = x`` for x > 0, else ``expm1(x)``. Observations and actions are in the task's
units as the env gives and takes them (actions normalized to [-1, 1] per entry).

The arithmetic is `slung.ExactMlp`'s (Rust, `slung_policy_runtime::ExactMlp`): every product
and sum rounded to float32 in one fixed order (the products of a layer summed in input order,
then the bias), ``expm1`` from musl's libm, no CPU-dispatched kernel. So a policy gives the same
bits on every CPU; numpy's matmul (OpenBLAS picks its kernels by CPU) and ``np.expm1`` (SIMD
variants by CPU) did not, and the ES stage's search went elsewhere from one machine to the next
(experiments/results/exact-mlp/).

Users: `OnnxPolicy` is the deterministic policy of a file (the research planner `mppi` of experiments/tools, the
flight report `slung_train.flight`); `Mlp` also runs a critic read from a checkpoint
(`mppi.load_critic`); `members` / `forward_members` run one set of weights per member
at once (the ES population, `slung_train.es`). All of them are this arithmetic, so a member with
the policy's own weights computes bit for bit what `OnnxPolicy` does.

The Rust runtime (tract, `slung eval`) computes the same function to float32 rounding
(python/tests/test_policy.py holds them within 1e-5).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import onnx
from onnx import numpy_helper

import slung

#: rsl-rl's `EmpiricalNormalization` default epsilon, added to the std in the exported graph:
#: the graph divides by ``std + NORMALIZER_EPS``.
NORMALIZER_EPS = 1e-2

#: Weights and bias of one linear layer: W (out, in), b (out,), float32 (torch's Linear layout).
Layer = tuple[np.ndarray, np.ndarray]


def elu(x: np.ndarray) -> np.ndarray:
    """ELU with alpha 1, as the exported graph's ``Elu``: x for x > 0, else expm1(x) (numpy's;
    a reference for tests: the evaluator's own is `slung.ExactMlp`'s)."""
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0)))


def members(mean: np.ndarray, denom: np.ndarray, layers: Sequence[Layer]) -> slung.ExactMlp:
    """The exact MLP (`slung.ExactMlp`) of P members' `layers` [(W (P, out, in), b (P, out))]
    behind the shared normalizer ``(obs - mean) / denom``; its ``forward(obs)`` maps
    (P, K, obs_dim) float32 to (P, K, out_dim), member p running its own weights on obs[p].
    Build it once per set of weights: it transposes them."""
    return slung.ExactMlp(
        np.asarray(mean, np.float32).reshape(-1),
        np.asarray(denom, np.float32).reshape(-1),
        [np.asarray(w, np.float32) for w, _ in layers],
        [np.asarray(b, np.float32) for _, b in layers],
    )


def _rows(net: slung.ExactMlp, obs: np.ndarray) -> np.ndarray:
    """`net` (one member) on observations (..., obs_dim): outputs (..., out_dim) float32."""
    obs = np.asarray(obs, np.float32)
    if obs.ndim == 0 or obs.shape[-1] != net.obs_dim:
        raise ValueError(f"observations must have shape (..., {net.obs_dim}), got {obs.shape}")
    lead = obs.shape[:-1]
    return net.forward(obs.reshape(1, -1, net.obs_dim)).reshape(*lead, net.act_dim)


def forward(mean: np.ndarray, denom: np.ndarray, layers: Sequence[Layer], obs: np.ndarray) -> np.ndarray:
    """The MLP on observations `obs` (..., obs_dim): ``(obs - mean) / denom``, then the linear
    `layers` [(W (out, in), b (out,))] with ELU between them (none after the last). Returns
    (..., out_dim) float32, in `slung.ExactMlp`'s arithmetic."""
    return _rows(members(mean, denom, [(w[None], np.asarray(b)[None]) for w, b in layers]), obs)


def forward_members(mean: np.ndarray, denom: np.ndarray, layers: Sequence[Layer], obs: np.ndarray) -> np.ndarray:
    """The MLP with one set of weights per member: `layers` [(W (P, out, in), b (P, out))],
    observations (P, K, obs_dim), actions (P, K, out_dim); member p runs its own weights on its
    own K observations (the normalizer is shared). `members(...)` once, then its ``forward``,
    is the same without rebuilding."""
    return members(mean, denom, layers).forward(np.asarray(obs, np.float32))


class Mlp:
    """`(obs - mean) / denom`, then Linear layers with ELU between them, in float32 (`forward`).

    Args:
        mean, denom: the normalizer, (obs_dim,) each (reshaped to 1-D; `denom` > 0).
        layers: [(W (out, in), b (out,))] in order.
    """

    def __init__(self, mean: np.ndarray, denom: np.ndarray, layers: Sequence[Layer]):
        self.mean = np.asarray(mean, np.float32).reshape(-1)
        self.denom = np.asarray(denom, np.float32).reshape(-1)
        self.layers = [(np.asarray(w, np.float32), np.asarray(b, np.float32)) for w, b in layers]
        self.obs_dim, self.out_dim = self.layers[0][0].shape[1], self.layers[-1][0].shape[0]
        self._net = members(self.mean, self.denom, [(w[None], b[None]) for w, b in self.layers])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Outputs (..., out_dim) of observations (..., obs_dim)."""
        return _rows(self._net, obs)


class OnnxPolicy(Mlp):
    """The deterministic actor of an exported ONNX policy (`read_policy`), with its metadata:
    `task_spec` (the task TOML), `task_name`, `obs_dim`, `act_dim`, `iterations`."""

    def __init__(self, path: str | os.PathLike):
        p = read_policy(path)
        super().__init__(p["mean"], p["std"] + np.float32(NORMALIZER_EPS), p["layers"])
        self.task_spec = p["task_spec"]
        self.task_name = p["task_name"]
        self.act_dim = p["act_dim"]
        self.iterations = p["iterations"]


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
    the observation size; the graph divides by ``std + NORMALIZER_EPS``), the linear layers as
    ``[(weight [out, in], bias [out]), …]`` in order, the activation's name, and the slung
    metadata (task spec, name, sizes, iterations, training command). Raises `ValueError` naming
    what differs from the exported form."""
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
    if (
        sub.input[0] != obs_name
        or sub.input[1] not in inits
        or div.input[0] != sub.output[0]
        or div.input[1] not in inits
    ):
        raise ValueError(f"{path}: the normalizer nodes do not read the observation and two constants")
    mean = np.asarray(inits[sub.input[1]], dtype=np.float32).reshape(-1)
    std = np.asarray(inits[div.input[1]], dtype=np.float32).reshape(-1) - NORMALIZER_EPS
    if not np.all(np.isfinite(mean)) or not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise ValueError(f"{path}: normalizer statistics are not finite and positive")
    layers: list[Layer] = []
    activation = None
    prev = div.output[0]
    rest = nodes[2:]
    for i, node in enumerate(rest):
        if i % 2 == 0:
            if node.op_type != "Gemm" or node.input[0] != prev or node.input[1] not in inits:
                raise ValueError(
                    f"{path}: node {i + 2} is {node.op_type} on {list(node.input)}, expected a Gemm on {prev}"
                )
            attrs = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
            w = np.asarray(inits[node.input[1]], dtype=np.float32)
            if attrs.get("transA", 0) != 0 or attrs.get("alpha", 1.0) != 1.0 or attrs.get("beta", 1.0) != 1.0:
                raise ValueError(f"{path}: Gemm node {i + 2} has attributes {attrs} that the export does not write")
            if attrs.get("transB", 0) == 0:
                w = w.T  # Gemm computes x @ B; torch's Linear keeps [out, in]
            b = (
                np.asarray(inits[node.input[2]], dtype=np.float32)
                if len(node.input) > 2
                else np.zeros(w.shape[0], np.float32)
            )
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
