"""Training starts from a point-mass line: the `trajectory` samples of a `--json` result, as
`slung.VecEnv.set_demo_starts` takes them (`python -m slung_train.train --demo`)."""

from __future__ import annotations

import json


def load_demo_starts(path: str, laps: tuple[str, ...] = ("first", "flying")) -> dict:
    """Demonstration starts from a `--json` result: the `trajectory` samples of `laps`, as arrays
    for `slung.VecEnv.set_demo_starts` (`positions`, `velocities`, `thrust_dirs` (K, 3) float64,
    `next_gates` (K,) int64). Raises ValueError naming what is missing or malformed."""
    import numpy as np

    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: cannot read it ({e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("laps"), dict):
        raise ValueError(f"{path}: not a point-mass result (no `laps`)")
    rows = []
    for lap in laps:
        r = data["laps"].get(lap)
        if r is None:
            raise ValueError(f"{path}: has no `{lap}` lap (has: {', '.join(data['laps']) or 'none'})")
        samples = r.get("trajectory")
        if not samples:
            raise ValueError(f"{path}: the `{lap}` lap has no `trajectory` (solved before it was recorded?)")
        rows += samples
    try:
        out = {
            "positions": np.array([q["position_m"] for q in rows], dtype=np.float64),
            "velocities": np.array([q["velocity_mps"] for q in rows], dtype=np.float64),
            "thrust_dirs": np.array([q["thrust_acc_mps2"] for q in rows], dtype=np.float64),
            "next_gates": np.array([q["next_gate"] for q in rows], dtype=np.int64),
        }
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: malformed trajectory sample ({e!r})") from None
    for k in ("positions", "velocities", "thrust_dirs"):
        if out[k].shape != (len(rows), 3):
            raise ValueError(f"{path}: trajectory `{k}` has shape {out[k].shape}, expected ({len(rows)}, 3)")
    return out
