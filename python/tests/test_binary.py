"""The one lookup of the `slung` binary (`slung_train.binary.find`): it finds the build the
README's commands make (the checkout's `target/`) and the one `.ci/run` makes
(`~/.cache/slung/target`), the newer when both are there; `$SLUNG_BIN` and `$CARGO_TARGET_DIR`
take precedence; a miss names every place looked at. And a short recipe, whose selection runs
`slung eval`, finds the binary with no `SLUNG_BIN` set."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO
from slung_train import binary


def _fake(path: Path, mtime: float) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\n")
    os.utime(path, (mtime, mtime))
    return path


@pytest.fixture
def places(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    """A fake checkout and home; no SLUNG_BIN, CARGO_TARGET_DIR or `slung` on PATH."""
    checkout, home = tmp_path / "checkout", tmp_path / "home"
    monkeypatch.setattr(binary, "ROOT", checkout)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("SLUNG_BIN", raising=False)
    monkeypatch.delenv("CARGO_TARGET_DIR", raising=False)
    return checkout / "target" / "release" / "slung", home / ".cache" / "slung" / "target" / "release" / "slung"


def test_the_readme_build_and_the_ci_build_are_found_the_newer_first(places: tuple[Path, Path]) -> None:
    readme, ci = places
    with pytest.raises(binary.BinaryNotFound) as e:
        binary.find()
    assert str(readme) in str(e.value) and str(ci) in str(e.value)
    _fake(readme, 1000.0)
    assert binary.find() == readme
    _fake(ci, 2000.0)
    assert binary.find() == ci
    os.utime(readme, (3000.0, 3000.0))
    assert binary.find() == readme


def test_explicit_settings_come_first(
    places: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    readme, _ = places
    _fake(readme, 1000.0)
    custom = _fake(tmp_path / "custom" / "release" / "slung", 1.0)
    monkeypatch.setenv("CARGO_TARGET_DIR", str(tmp_path / "custom"))
    assert binary.find() == custom
    own = _fake(tmp_path / "own" / "slung", 1.0)
    monkeypatch.setenv("SLUNG_BIN", str(own))
    assert binary.find() == own
    assert binary.find(custom) == custom
    monkeypatch.setenv("SLUNG_BIN", str(tmp_path / "missing"))
    with pytest.raises(binary.BinaryNotFound, match=r"missing \(from \$SLUNG_BIN\) does not exist"):
        binary.find()


def test_a_recipe_selects_without_slung_bin_set(tmp_path: Path) -> None:
    """A two-iteration hover recipe with a selection (one `slung eval`), run with SLUNG_BIN
    removed from the environment, ends with its policy exported."""
    pytest.importorskip("slung", reason="the `slung` extension is not built")
    try:
        binary.find()
    except binary.BinaryNotFound as e:
        pytest.skip(str(e))
    recipe = tmp_path / "recipe.toml"
    recipe.write_text("""\
description = "test: one stage, one selection"
budget_s = 60
segment = 2
[defaults]
envs = 4
steps-per-env = 4
epochs = 1
mini-batches = 1
threads = 1
hidden = [8]
[[stage]]
name = "a"
task = "hover1"
iterations = 2
[select]
rule = "hover"
episodes = 2
seed = 1000
stages = ["a"]
""")
    env = {k: v for k, v in os.environ.items() if k != "SLUNG_BIN"}
    env.update(PYTHONPATH=str(REPO / "python" / "train"), OMP_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-m", "slung_train.recipe", str(recipe), "--out", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert (tmp_path / "out" / "policy.onnx").is_file()
