"""Export a trained policy (or a checkpoint) to one ONNX file that `slung` runs with tract.

The file:

* one input `obs` [batch, obs_dim] float32 and one output `actions` [batch, act_dim] float32,
  with a symbolic batch dimension named ``batch``;
* deterministic actions: the actor's mean (rsl-rl's Gaussian head), *not* clipped (the env
  clips to [-1, 1]), with the observation normalizer inside the graph;
* weights inside the file (no external data), checked with `onnx.checker`;
* `metadata_props`: `slung.task` (the task TOML), `slung.task_name`, `slung.obs_dim`,
  `slung.act_dim`, `slung.iterations`, `slung.train_command`, `slung.actions`.

Command line: ``python -m slung_train.export CHECKPOINT --out policies/NAME.onnx``.
"""

from __future__ import annotations

import argparse
import copy
import logging
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import torch
from torch import nn

#: Key of slung's own data in an rsl-rl checkpoint's ``infos``.
INFOS_KEY = "slung"


class DeterministicPolicy(nn.Module):
    """obs -> normalizer -> MLP -> distribution mean, as one plain module."""

    def __init__(self, actor: Any) -> None:  # rsl-rl's MLPModel (obs_normalizer, mlp, distribution)
        super().__init__()
        self.obs_normalizer = copy.deepcopy(actor.obs_normalizer).cpu().eval()
        self.mlp = copy.deepcopy(actor.mlp).cpu().eval()
        if getattr(actor, "distribution", None) is not None:
            self.output = actor.distribution.as_deterministic_output_module()
        else:
            self.output = nn.Identity()

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.output(self.mlp(self.obs_normalizer(obs)))


def build_actor(obs_dim: int, act_dim: int, actor_cfg: dict) -> nn.Module:
    """An rsl-rl actor model (untrained) for the given sizes and ``cfg["actor"]`` dict."""
    from rsl_rl.utils import resolve_class
    from tensordict import TensorDict

    actor_class, kwargs = resolve_class(actor_cfg)
    obs = TensorDict({"policy": torch.zeros(1, obs_dim)}, batch_size=[1])
    return actor_class(obs, {"actor": ["policy"]}, "actor", act_dim, **kwargs)


def load_checkpoint(path: str | os.PathLike) -> tuple[nn.Module, dict]:
    """The trained actor of a checkpoint written by `slung_train.train`, and its slung infos."""
    saved = torch.load(path, map_location="cpu", weights_only=False)
    infos = (saved.get("infos") or {}).get(INFOS_KEY)
    if infos is None:
        raise ValueError(f"{path}: not a slung_train checkpoint (no infos['{INFOS_KEY}'])")
    actor = build_actor(infos["obs_dim"], infos["act_dim"], infos["train_cfg"]["actor"])
    actor.load_state_dict(saved["actor_state_dict"])
    actor.eval()
    infos = dict(infos)
    infos["iterations"] = int(saved["iter"]) + 1
    return actor, infos


def default_file_mode() -> int:
    """The mode a plain `open()` would give a new file (mkstemp's files are 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _atomic_path(path: Path) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(tmp)


def export_onnx(
    actor: Any,
    path: str | os.PathLike,
    *,
    task_spec: str,
    task_name: str,
    iterations: int,
    train_command: str,
    verify: bool = True,
) -> Path:
    """Writes `actor`'s deterministic policy to `path` (atomically) and returns the path.

    With `verify`, the written graph is run with onnx's reference evaluator on random
    observations and compared with torch (max abs difference 1e-5).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    policy = DeterministicPolicy(actor)
    obs_dim = int(actor.obs_dim)
    dummy = torch.zeros(2, obs_dim)
    with torch.no_grad():
        act_dim = int(policy(dummy).shape[-1])

    tmp = _atomic_path(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # The exporter logs "torchvision is not installed" warnings: harmless, silenced.
            previous = logging.getLogger("torch.onnx").level
            logging.getLogger("torch.onnx").setLevel(logging.ERROR)
            try:
                torch.onnx.export(
                    policy,
                    (dummy,),
                    str(tmp),
                    input_names=["obs"],
                    output_names=["actions"],
                    dynamo=True,
                    external_data=False,
                    dynamic_shapes={"obs": {0: torch.export.Dim("batch", min=1)}},
                    optimize=True,
                    verbose=False,
                )
            finally:
                logging.getLogger("torch.onnx").setLevel(previous)
        model = onnx.load(str(tmp), load_external_data=False)
        _check_signature(model, obs_dim, act_dim)
        meta = {
            "slung.task": task_spec,
            "slung.task_name": task_name,
            "slung.obs_dim": str(obs_dim),
            "slung.act_dim": str(act_dim),
            "slung.iterations": str(iterations),
            "slung.train_command": train_command,
            "slung.actions": "deterministic actor mean, not clipped (the env clips to [-1, 1])",
        }
        del model.metadata_props[:]
        for key, value in meta.items():
            entry = model.metadata_props.add()
            entry.key, entry.value = key, value
        model.producer_name = "slung_train"
        onnx.checker.check_model(model, full_check=True)
        onnx.save_model(model, str(tmp), save_as_external_data=False)
        if verify:
            verify_onnx(policy, tmp)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    stray = path.with_name(path.name + ".data")
    if stray.exists():
        stray.unlink()
    return path


def _check_signature(model: onnx.ModelProto, obs_dim: int, act_dim: int) -> None:
    graph = model.graph
    for init in graph.initializer:
        if init.data_location == onnx.TensorProto.EXTERNAL:
            raise RuntimeError(f"initializer {init.name} is stored as external data")
    inputs = [i for i in graph.input if i.name not in {t.name for t in graph.initializer}]
    if [i.name for i in inputs] != ["obs"] or [o.name for o in graph.output] != ["actions"]:
        raise RuntimeError(
            f"unexpected signature: inputs {[i.name for i in inputs]}, outputs {[o.name for o in graph.output]}"
        )
    for value, width in ((inputs[0], obs_dim), (graph.output[0], act_dim)):
        tt = value.type.tensor_type
        dims = tt.shape.dim
        if tt.elem_type != onnx.TensorProto.FLOAT or len(dims) != 2:
            raise RuntimeError(f"{value.name}: expected a rank-2 float32 tensor")
        if not dims[0].dim_param or dims[0].HasField("dim_value"):
            raise RuntimeError(f"{value.name}: batch dimension is not symbolic")
        if dims[1].dim_value != width:
            raise RuntimeError(f"{value.name}: expected width {width}, got {dims[1]}")


def verify_onnx(policy: nn.Module, path: str | os.PathLike, tol: float = 1e-5) -> float:
    """Max abs difference between torch and onnx's reference evaluator on random obs; refuses
    the file when it exceeds `tol` relative to the largest action magnitude (at least 1)."""
    from onnx.reference import ReferenceEvaluator

    obs_dim = int(onnx.load(str(path)).graph.input[0].type.tensor_type.shape.dim[1].dim_value)
    rng = np.random.default_rng(0)
    obs = rng.normal(0.0, 2.0, size=(7, obs_dim)).astype(np.float32)
    with torch.no_grad():
        want = policy(torch.from_numpy(obs)).numpy()
    outputs: Any = ReferenceEvaluator(str(path)).run(None, {"obs": obs})
    got = outputs[0]
    err = float(np.max(np.abs(got - want)))
    scale = max(1.0, float(np.max(np.abs(want))))
    if not err <= tol * scale:
        raise RuntimeError(f"exported ONNX differs from torch by {err} (> {tol} × {scale})")
    return err


def export_checkpoint(checkpoint: str | os.PathLike, out: str | os.PathLike) -> Path:
    """Exports a `slung_train` checkpoint to ONNX."""
    actor, infos = load_checkpoint(checkpoint)
    return export_onnx(
        actor,
        out,
        task_spec=infos["task_spec"],
        task_name=infos["task_name"],
        iterations=infos["iterations"],
        train_command=infos["train_command"],
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m slung_train.export", description=__doc__.split("\n")[0])
    parser.add_argument("checkpoint", help="model_<it>.pt written by slung_train.train")
    parser.add_argument("--out", required=True, help="ONNX file to write")
    args = parser.parse_args(argv)
    path = export_checkpoint(args.checkpoint, args.out)
    print(f"exported {args.checkpoint} -> {path}")
    return 0


def summarize(path: str | os.PathLike) -> dict[str, Any]:
    """The slung metadata of an exported file, as a dict."""
    model = onnx.load(str(path), load_external_data=False)
    return {p.key: p.value for p in model.metadata_props}


if __name__ == "__main__":
    sys.exit(main())
