"""Shared test helpers for slung's Python side.

Prerequisites: the `slung` package with its extension module installed into the venv
(``maturin develop --release`` at the repository root, as scripts/build-python.sh does); tests
that need it are skipped with that hint otherwise. `slung_train` is imported from
``python/train``.

The Rust side of the ONNX round trip runs the `slung` binary:

    $SLUNG_BIN policy-run --policy FILE.onnx --obs OBS.npy --out ACT.npy

`OBS.npy` is written by ``numpy.save``: dtype ``<f4``, C order, shape (batch, obs_dim);
the command must write `ACT.npy` the same way with shape (batch, act_dim): the policy's
actions for each observation row, exactly as the Rust runtime computes them (no clipping).
`SLUNG_BIN` defaults to what `slung_train.binary.find` finds (the release build under
``$CARGO_TARGET_DIR``, else the newest of the checkout's ``target/`` and ``~/.cache/slung/target``).
Tests that need it are
skipped, with the reason, when the binary or its `policy-run` subcommand is missing.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python" / "train"))

#: Skip reason of the tests that need the `slung` extension module.
SLUNG_MISSING = "the `slung` extension is not built: run `maturin develop --release` at the repository root in the venv"


def slung_bin() -> Path:
    """Path of the `slung` CLI binary: `slung_train.binary.find()` (the product's one lookup),
    or where it would be when there is none (tests needing it then skip)."""
    from slung_train import binary

    try:
        return binary.find()
    except binary.BinaryNotFound:
        return binary.candidates()[0]


def rust_actions(onnx_path: str | os.PathLike, obs_npy_path: str | os.PathLike) -> np.ndarray:
    """Actions of the Rust policy runtime for the observations in `obs_npy_path`.

    Runs ``$SLUNG_BIN policy-run --policy ONNX --obs OBS.npy --out ACT.npy`` and loads
    ``ACT.npy`` (written next to the observations). Skips the calling test when the binary
    or the subcommand is not available.
    """
    binary = slung_bin()
    if not binary.is_file():
        pytest.skip(
            f"Rust side of the round trip skipped: no `slung` binary at {binary} "
            "(build it with `cargo build --release -p slung-cli`, or set SLUNG_BIN)"
        )
    out = Path(obs_npy_path).with_name(Path(obs_npy_path).stem + "_actions.npy")
    cmd = [str(binary), "policy-run", "--policy", str(onnx_path), "--obs", str(obs_npy_path), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        text = proc.stderr + proc.stdout
        if "policy-run" in text and ("unrecognized" in text or "unexpected" in text or "invalid" in text):
            pytest.skip(f"Rust side of the round trip skipped: `{binary}` has no `policy-run` subcommand yet")
        raise AssertionError(f"{' '.join(cmd)} failed with {proc.returncode}:\n{text}")
    actions = np.load(out)
    assert actions.dtype == np.float32, f"policy-run wrote dtype {actions.dtype}, expected float32"
    return actions


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO
