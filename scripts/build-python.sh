#!/usr/bin/env bash
# Builds the `slung` Python extension (crates/python) into slung's venv with maturin.
# Installs the venv first when needed (scripts/bootstrap-python.sh). Prints the venv path last.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$("$here/scripts/bootstrap-python.sh" | tail -n 1)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/slung/target}"
export VIRTUAL_ENV="$venv"
(cd "$here/crates/python" && "$venv/bin/maturin" develop --release --quiet >&2)
echo "$venv"
