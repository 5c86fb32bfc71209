#!/usr/bin/env bash
# `slung train ARGS…` / `scripts/train.sh ARGS…`: installs the training stack if needed, builds
# the `slung` module, and runs `python -m slung_train.train ARGS…` (see python/README.md).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$("$here/scripts/build-python.sh" | tail -n 1)"
cd "$here"
exec "$venv/bin/python" -m slung_train.train "$@"
