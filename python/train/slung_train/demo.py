"""Demonstration starts for training (`python -m slung_train.train --demo FILE`) from either
kind of reference lap:

- a point-mass line (a `slung plan --model pointmass --json` result, or one of the retired
  hand-written solver's, `experiments/tools/pointmass_lbfgs`): its `trajectory` samples, payload
  position, velocity and thrust
  direction, as `slung.VecEnv.set_demo_starts` takes them (`load_demo_starts`); the env builds
  the formation around each;
- a full-model lap (a `slung plan --json` result, `"model": "full"`): its nodes as whole
  states, payload, links and quads as planned, as `slung.VecEnv.set_demo_states` takes them
  (`load_plan_states`), each with the gate it flies toward.

`load` tells the two apart by the file's content.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any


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


def _read(path: str) -> Any:
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: cannot read it ({e})") from None


def is_plan(data: Any) -> bool:
    """Whether a parsed JSON file is a `slung plan` full-model result (nodes with states)."""
    return isinstance(data, dict) and data.get("model") == "full" and isinstance(data.get("nodes"), list)


def plan_next_gates(n_nodes: int, n_phases: int, lap: str) -> list[int]:
    """The gate each node of a planned lap flies toward (0-based): a phase of a first lap flies
    toward its own gate (phase j ends on gate j), a flying lap's phase j toward gate j + 1
    (node 0 lies on gate 0); the last node toward the next lap's first."""
    intervals = n_nodes - 1
    if n_phases < 1 or intervals % n_phases:
        raise ValueError(f"{intervals} intervals do not split into {n_phases} phases")
    per = intervals // n_phases
    shift = 0 if lap == "first" else 1
    return [(j // per + shift) % n_phases for j in range(n_nodes)]


def load_plan_states(path: str, dynamics: Any) -> dict:
    """Whole-state demonstration starts from a `slung plan` full-model result: `states` (K,
    state_dim) float64 (each node's `state` through `dynamics.flat_state`, `dynamics` a
    `slung.Dynamics` of the training task) and `next_gates` (K,) int64. Raises ValueError naming
    what is wrong (not a converged full-model plan, a node's state not of the training task's
    system, another number of gates than its track's)."""
    import numpy as np

    data = _read(path)
    if not is_plan(data):
        raise ValueError(f"{path}: not a `slung plan` full-model result (no `model: full` with `nodes`)")
    if data.get("lap_time_s") is None:
        raise ValueError(f"{path}: the plan did not converge (`lap_time_s` is null)")
    phases = len(data.get("phase_times_s") or [])
    track = dynamics.track
    if track is None or len(track["gates"]) != phases:
        have = "no track" if track is None else f"{len(track['gates'])} gates"
        raise ValueError(
            f"{path}: a lap through {phases} gates (task {data.get('task')!r}); the training task has {have}"
        )
    nodes = data["nodes"]
    gates = plan_next_gates(len(nodes), phases, data.get("lap", "first"))
    states = []
    for j, node in enumerate(nodes):
        try:
            states.append(np.asarray(dynamics.flat_state(json.dumps(node["state"]))))
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{path}: nodes[{j}]: {e}") from None
    return {"states": np.stack(states), "next_gates": np.array(gates, dtype=np.int64)}


@dataclass(frozen=True)
class Demo:
    """Demonstration starts read from a file: `kind` is "line" (`arrays` as
    `set_demo_starts` takes them) or "states" (`arrays` as `set_demo_states` takes them)."""

    kind: str
    arrays: dict

    def keep_gates(self, gates: list[int]) -> Demo:
        """Only the starts flying toward `gates` (0-based); ValueError when none is left."""
        import numpy as np

        keep = np.isin(self.arrays["next_gates"], gates)
        if not keep.any():
            raise ValueError(f"no sample flies toward gates {[g + 1 for g in gates]} (1-based)")
        return Demo(self.kind, {k: v[keep] for k, v in self.arrays.items()})

    def set_on(self, env: Any, fraction: float) -> None:
        """Sets them on a `slung.VecEnv` for a share `fraction` of its training resets."""
        if self.kind == "states":
            env.set_demo_states(**self.arrays, fraction=fraction)
        else:
            env.set_demo_starts(**self.arrays, fraction=fraction)

    def __len__(self) -> int:
        return len(self.arrays["next_gates"])


def load(path: str, laps: tuple[str, ...], task: str, overrides: tuple[str, ...] = ()) -> Demo:
    """The demonstration starts of `path` for training `task` (built-in name or task file, with
    `--set` `overrides`): a full-model plan's nodes as whole states, else a point-mass line's
    samples of `laps`."""
    if is_plan(_read(path)):
        import slung

        return Demo("states", load_plan_states(path, slung.Dynamics(task, list(overrides))))
    return Demo("line", load_demo_starts(path, laps))
