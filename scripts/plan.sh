#!/usr/bin/env bash
# `slung plan ARGS…` / `scripts/plan.sh ARGS…`: installs the Python stack if needed, builds the
# `slung` module, and runs `python -m slung_plan ARGS…` (docs/plan.md).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$("$here/scripts/build-python.sh" | tail -n 1)"
cd "$here"
exec "$venv/bin/python" -m slung_plan "$@"
