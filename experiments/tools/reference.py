"""Writes a race task with a reference line: the point-mass line of a point-mass result (`slung plan --model pointmass --json`).

    python -m reference experiments/results/pointmass_race3_demo.json policies/recipes/race3/cont2.toml \\
        --weight 0.05 --tube 0.3 --out experiments/configs/race3_ref.toml

The output is the base task TOML with a `[task.race.reference]` table appended: every control
step of the task then costs `weight` per metre that the payload is farther than `tube` [m] from
the line (the first lap's samples as one polyline, the flying lap's closed into a loop as
another). The gate progress still drives the policy; the tube pulls it onto the line's geometry
(`crates/tasks/src/config.rs`, `ReferenceConfig`). The task is checked by loading it into a
`slung.VecEnv` before it is written.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tomllib

import slung
from slung_train.demo import load_demo_starts


def reference_lines(pointmass_json: str, laps: tuple[str, ...]) -> list[list[list[float]]]:
    """One polyline [m, world] per lap of the point-mass result; the flying lap closed into a loop."""
    lines = []
    for lap in laps:
        pts = load_demo_starts(pointmass_json, (lap,))["positions"].tolist()
        if lap == "flying":
            pts.append(pts[0])
        lines.append(pts)
    return lines


def reference_toml(lines: list[list[list[float]]], weight: float, tube: float) -> str:
    """The `[task.race.reference]` table as TOML text."""
    rows = []
    for line in lines:
        pts = ",\n".join(f"    [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}]" for p in line)
        rows.append(f"  [\n{pts},\n  ]")
    return (f"\n[task.race.reference]        # stay within tube_m of the line, or pay weight per metre per step\n"
            f"weight = {weight!r}\ntube_m = {tube!r}\nlines = [\n" + ",\n".join(rows) + ",\n]\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reference", description=__doc__.split("\n\n")[0])
    p.add_argument("pointmass_json", help="a point-mass result with trajectories (`slung plan --model pointmass --json`)")
    p.add_argument("base", help="the race task TOML to extend")
    p.add_argument("--weight", type=float, required=True, help="reward per control step per metre outside the tube")
    p.add_argument("--tube", type=float, required=True, help="tube radius [m]")
    p.add_argument("--laps", nargs="+", choices=["first", "flying"], default=["first", "flying"])
    p.add_argument("--out", required=True, help="where to write the new task TOML")
    args = p.parse_args(argv)
    for name, v in (("--weight", args.weight), ("--tube", args.tube)):
        if not (math.isfinite(v) and v >= 0):
            raise SystemExit(f"{name} must be finite and ≥ 0, got {v}")
    try:
        base = open(args.base).read()
    except OSError as e:
        raise SystemExit(f"{args.base}: cannot read it ({e})") from None
    if "reference" in tomllib.loads(base).get("task", {}).get("race", {}):
        raise SystemExit(f"{args.base}: already has a [task.race.reference] table")
    try:
        lines = reference_lines(args.pointmass_json, tuple(args.laps))
    except ValueError as e:
        raise SystemExit(str(e)) from None
    text = base.rstrip("\n") + "\n" + reference_toml(lines, args.weight, args.tube)
    tmp = f"{args.out}.tmp"
    with open(tmp, "w") as f:
        f.write(text)
    try:
        slung.VecEnv(tmp, num_envs=1, threads=1)
    except ValueError as e:
        os.unlink(tmp)
        raise SystemExit(f"the written task does not load: {e}") from None
    os.replace(tmp, args.out)
    print(f"{args.out}: {args.base} with {sum(len(q) for q in lines)} reference points in {len(lines)} lines, "
          f"tube {args.tube:g} m, weight {args.weight:g} per metre per step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
