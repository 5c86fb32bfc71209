"""What the training tests share (`test_round_trip.py`, `test_warm_start.py`): the tests' small
hover1 batch, a two-iteration training run with its export, real observations, the checkpoint's
own actions, and a resume. Import it after `pytest.importorskip("torch")`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from slung_train import export as slung_export
from slung_train import train as slung_train
from slung_train.env import SlungVecEnv

TOL = 1e-5
ARGS = [
    "--task",
    "hover1",
    "--envs",
    "8",
    "--steps-per-env",
    "16",
    "--seed",
    "0",
    "--threads",
    "1",
    "--save-interval",
    "1",
]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("run")
    onnx_path = out / "exported" / "hover1.onnx"
    summary = slung_train.main([*ARGS, "--iterations", "2", "--out", str(out), "--export", str(onnx_path)])
    return {"out": out, "onnx": onnx_path, "summary": summary}


def observations(num: int = 64) -> np.ndarray:
    """Real observations from a few steps of random play, plus some far out of distribution."""
    env = SlungVecEnv("hover1", num_envs=num // 2, seed=5, threads=1)
    rows = [env.get_observations()["policy"].numpy()]
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        step_obs, _, _, _ = env.step(torch.rand(env.num_envs, env.num_actions, generator=gen) * 2 - 1)
    rows.append(step_obs["policy"].numpy())
    obs = np.concatenate(rows)[:num]
    obs[-4:] *= 10.0
    return np.ascontiguousarray(obs, dtype=np.float32)


def torch_actions(checkpoint: Path, obs: np.ndarray) -> np.ndarray:
    """The actor's deterministic output (mean, normalizer included) the way rsl-rl computes it."""
    actor, _ = slung_export.load_checkpoint(checkpoint)
    with torch.no_grad():
        td = TensorDict({"policy": torch.from_numpy(obs)}, batch_size=[obs.shape[0]])
        return actor(td).numpy()


def resume(ckpt: Path, out: Path, *extra: str, iterations: int = 1) -> dict:
    """`slung_train.main` resuming `ckpt` into `out` for `iterations` on the tests' small batch
    (8 envs × 16 steps, one thread), with `extra` arguments; returns the run's summary."""
    return slung_train.main(
        [
            "--resume",
            str(ckpt),
            "--iterations",
            str(iterations),
            "--out",
            str(out),
            "--envs",
            "8",
            "--steps-per-env",
            "16",
            "--threads",
            "1",
            *extra,
        ]
    )
