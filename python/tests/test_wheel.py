"""The wheel: `pip install .`'s build (maturin, abi3) installs `slung` and `slung_train` together.

Builds the wheel from the repository root with the venv's maturin (the PEP 517 backend that
`pip install .` runs), installs it into a fresh venv that has nothing else (pip pulls numpy, the
wheel's one dependency), and, from a directory outside the checkout with no PYTHONPATH, imports
both packages from that venv and steps the environment.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

REPO = Path(__file__).resolve().parents[2]

PROBE = r"""
import json, sys
from pathlib import Path
import numpy as np
import slung, slung_train
# The training modules import torch (not in this venv): installed beside the package, not imported.
here = Path(slung_train.__file__).parent
missing = [m for m in ("train/cli.py", "recipe.py", "gym.py", "demo.py") if not (here / m).is_file()]
assert not missing, missing
env = slung.VecEnv("hover1", num_envs=3, seed=0, mode="eval")
env.reset()
env.step(np.zeros((3, env.num_actions), dtype=np.float32))
print(json.dumps({
    "slung": slung.__file__, "extension": slung.slung.__file__, "slung_train": slung_train.__file__,
    "version": slung.__version__, "obs_shape": list(env.observations().shape),
    "finite": bool(np.isfinite(env.observations()).all()), "prefix": sys.prefix,
}))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    maturin = shutil.which("maturin", path=str(Path(sys.executable).parent))
    if maturin is None:
        pytest.fail(f"maturin is not installed beside {sys.executable} (python/requirements.txt pins it)")
    out = tmp_path_factory.mktemp("wheels")
    cmd = [maturin, "build", "--release", "--quiet", "--interpreter", sys.executable, "--out", str(out)]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    wheels = sorted(out.glob("slung-*.whl"))
    assert len(wheels) == 1, f"expected one wheel in {out}, found {wheels}"
    return wheels[0]


def test_wheel_is_abi3_and_holds_both_packages(wheel: Path) -> None:
    assert "-abi3-" in wheel.name, wheel.name
    names = zipfile.ZipFile(wheel).namelist()
    assert "slung/__init__.py" in names
    assert any(n.startswith("slung/slung.") and n.endswith(".so") for n in names), names
    assert "slung/slung.pyi" in names and "slung/py.typed" in names
    assert "slung_train/__init__.py" in names and "slung_train/train/cli.py" in names
    assert "slung_train/demo.py" in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names), "byte code in the wheel"


def test_wheel_installs_into_a_fresh_venv_and_imports_both(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    install = subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", str(wheel)], env=env, capture_output=True, text=True, timeout=900
    )
    assert install.returncode == 0, (
        f"pip install {wheel.name} failed:\n{install.stdout[-3000:]}\n{install.stderr[-3000:]}"
    )
    probe = subprocess.run([str(py), "-c", PROBE], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0, f"import in the fresh venv failed:\n{probe.stderr[-3000:]}"
    got = json.loads(probe.stdout.strip().splitlines()[-1])
    site = Path(got["prefix"]).resolve()
    assert site == venv.resolve()
    for key in ("slung", "extension", "slung_train"):
        path = Path(got[key]).resolve()
        assert site in path.parents, f"{key} imported from {path}, not from the fresh venv"
        assert REPO not in path.parents, f"{key} imported from the checkout: {path}"
    assert got["obs_shape"] == [3, 18]
    assert got["finite"]
    cargo = tomllib.loads((REPO / "Cargo.toml").read_text())
    assert got["version"] == cargo["workspace"]["package"]["version"]
