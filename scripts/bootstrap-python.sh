#!/usr/bin/env bash
# Creates (or reuses) slung's Python virtual environment and installs the pinned training stack.
# Idempotent: a venv whose stamp matches the requirement files is reused as it is.
# Location: $SLUNG_VENV, default ~/.cache/slung/venv. Prints the venv path on its last line.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${SLUNG_VENV:-$HOME/.cache/slung/venv}"
stamp_want="$(cat "$here/python/requirements.txt" "$here/python/requirements-nodeps.txt" | sha256sum | cut -d' ' -f1)"
if [[ -x "$venv/bin/python" && -f "$venv/.slung-stamp" && "$(cat "$venv/.slung-stamp")" == "$stamp_want" ]]; then
  echo "$venv"
  exit 0
fi
echo "bootstrap-python: installing the training stack into $venv (torch is ~4 GB, a few minutes)" >&2
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip >&2
"$venv/bin/python" -m pip install --quiet -r "$here/python/requirements.txt" >&2
"$venv/bin/python" -m pip install --quiet --no-deps -r "$here/python/requirements-nodeps.txt" >&2
"$venv/bin/python" -c "import torch, tensordict, rsl_rl, onnx, onnxscript; print('torch', torch.__version__)" >&2
echo "$stamp_want" > "$venv/.slung-stamp"
echo "$venv"
