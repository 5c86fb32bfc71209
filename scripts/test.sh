#!/usr/bin/env bash
# The whole test suite, Rust and Python, from a fresh machine: installs what it needs.
#   Rust: cargo test (release profile: one build of tract serves tests, benches and the CLI).
#   Python: builds the venv (~/.cache/slung/venv) and the `slung` module, then pytest
#   (env contract, zero-copy, bad actions, train → export → Rust runtime round trip).
# Reuses the venv (~/.cache/slung/venv) and the Cargo target directory ($CARGO_TARGET_DIR, default
# the checkout's target/, shared with `cargo run`) when present; builds them from nothing when absent.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
echo "== cargo test (the workspace's default members: all crates but crates/python; release)"
cargo test --release
echo "== python: venv + the slung and slung_train packages (maturin develop)"
venv="$("$here/scripts/build-python.sh" | tail -n 1)"
# `cargo test` built the `slung` binary for the CLI's integration tests; pytest uses that one
# (slung-cli asks for the test build's features too, so a plain build would not recompile tract
# either: docs/compile-time.md).
export SLUNG_BIN="$CARGO_TARGET_DIR/release/slung"
[[ -x "$SLUNG_BIN" ]] || cargo build --release --bin slung
echo "== pytest"
"$venv/bin/python" -m pytest -q python/tests
