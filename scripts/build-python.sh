#!/usr/bin/env bash
# Installs the `slung` and `slung_train` packages into slung's venv, editable, with maturin
# (`maturin develop` on the root pyproject.toml: the extension built from crates/python lands in
# python/train/slung/, and the venv's path file points at python/train). Installs the venv first
# when needed (scripts/bootstrap-python.sh). Prints the venv path last.
# Cargo target directory: $CARGO_TARGET_DIR, default the checkout's target/ (the one `cargo run`
# and `cargo test` use, so nothing is compiled twice).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$("$here/scripts/bootstrap-python.sh" | tail -n 1)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
export VIRTUAL_ENV="$venv"
(cd "$here" && "$venv/bin/maturin" develop --release --quiet >&2)
echo "$venv"
