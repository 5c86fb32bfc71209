"""The one lookup of the `slung` binary that every Python caller uses (the recipe's selection
evals, `slung_train.scan`, the tests' Rust round trips).

Order: an explicit path (a caller's `--slung`), then `$SLUNG_BIN`; then the release build under
`$CARGO_TARGET_DIR` when that is set; else the newest of the release builds the README's
commands and `.ci/run` make — the checkout's `target/release/slung` (`cargo run --release`,
`scripts/test.sh`) and `~/.cache/slung/target/release/slung` (`.ci/run`, `scripts/train.sh`
with the CI cache); then `slung` on `PATH`. A miss names every place looked at.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

#: The repository root (this file is python/train/slung_train/binary.py).
ROOT = Path(__file__).resolve().parents[3]


class BinaryNotFound(RuntimeError):
    """No `slung` binary anywhere the lookup looks (the message lists the places)."""


def candidates() -> list[Path]:
    """The release builds the lookup considers, in order: `$CARGO_TARGET_DIR`'s when set, else
    the checkout's `target/` and the CI cache's."""
    explicit = os.environ.get("CARGO_TARGET_DIR")
    if explicit:
        return [Path(explicit) / "release" / "slung"]
    return [ROOT / "target" / "release" / "slung", Path.home() / ".cache" / "slung" / "target" / "release" / "slung"]


def find(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The `slung` binary: `explicit`, else `$SLUNG_BIN`, else the newest existing of
    `candidates()`, else `slung` on `PATH`. Raises `BinaryNotFound` naming where it looked."""
    given = explicit or os.environ.get("SLUNG_BIN")
    if given:
        path = Path(given)
        if not path.is_file():
            raise BinaryNotFound(
                f"the slung binary {path} (from {'--slung' if explicit else '$SLUNG_BIN'}) does not exist"
            )
        return path
    looked = candidates()
    found = [p for p in looked if p.is_file()]
    if found:
        return max(found, key=lambda p: p.stat().st_mtime)
    on_path = shutil.which("slung")
    if on_path:
        return Path(on_path)
    raise BinaryNotFound(
        "no slung binary: build it with `cargo build --release -p slung-cli` (or run the README's first command), "
        f"or set SLUNG_BIN; looked at {', '.join(map(str, looked))} and PATH"
    )
