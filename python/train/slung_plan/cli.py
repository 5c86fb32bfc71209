"""`python -m slung_plan --task TASK` (`slung plan --task TASK`): the full model's minimum-time
first lap of a race task.

    slung plan --task race1_circle --no-pointmass --intervals 8 --json out.json
    slung plan --task race3 --cables --max-tension 100 --pointmass pm.json --json out.json

The warm start is a point-mass lap: `--pointmass FILE` (a `python -m slung_train.pointmass
--json` result with a first lap), else one is solved here (needs torch), else (`--no-pointmass`)
straight lines through the gate centres. Exit code 0 only when IPOPT reports success; a solve
that did not converge says so (its status, on stderr too) and reports no lap time
(`lap_time_s` null; the unconverged iterate's in `unconverged_lap_time_s`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

import slung
from slung_plan import ocp, report, warm_start
from slung_plan.model import params_of


def _pointmass_lap(task: str, path: str | None, margin: float) -> dict:
    """The first lap of a point-mass result file, or one solved now by slung_train.pointmass."""
    if path is not None:
        with open(path) as f:
            return json.load(f)["laps"]["first"]
    from slung_train import pointmass  # torch: only when no file is given

    return pointmass.main([task, "--lap", "first", "--max-turn-rate", "11.3", "--margin", str(margin)])["laps"]["first"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m slung_plan", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", required=True, help="race task: built-in name or task TOML path")
    p.add_argument("--intervals", type=int, default=10, help="shooting intervals per gate-to-gate phase")
    p.add_argument("--rk4-steps", type=int, default=4, help="RK4 steps per interval")
    p.add_argument("--margin", type=float, default=0.0, help="shrink every opening by M [m] per side")
    p.add_argument("--cables", action="store_true", help="every link tension ≥ 0")
    p.add_argument("--max-tension", type=float, default=None, help="every link tension ≤ N [N]")
    p.add_argument("--smoothing", type=float, default=0.0, help="weight of squared motor-thrust changes")
    p.add_argument("--max-iter", type=int, default=1000)
    p.add_argument("--time-scale", type=float, default=1.0, help="stretch the point-mass lap's times")
    p.add_argument("--pointmass", default=None, metavar="JSON", help="point-mass result to warm-start from")
    p.add_argument("--no-pointmass", action="store_true", help="warm-start from straight lines instead")
    p.add_argument("--speed", type=float, default=5.0, help="straight-line guess speed [m/s]")
    p.add_argument("--jit", action="store_true", help="compile the NLP to C with gcc (much faster iterations)")
    p.add_argument("--expand", action="store_true",
                   help="expand the NLP to one SX graph: about 2× faster iterations for n = 1, but memory grows "
                        "fast with n (race3 at 16 intervals per phase took > 18 GB)")
    p.add_argument("--print-level", type=int, default=5, help="IPOPT's print level")
    p.add_argument("--json", default=None, metavar="OUT", help="write the result (with every node) here")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    dyn = slung.Dynamics(args.task)
    if dyn.track is None:
        raise SystemExit(f"{args.task} is not a race task")
    p, start = params_of(dyn), np.array(dyn.nominal_start)
    opt = ocp.Options(intervals=args.intervals, rk4_steps=args.rk4_steps, margin=args.margin,
                      cables=args.cables, max_tension=args.max_tension, smoothing=args.smoothing,
                      max_iter=args.max_iter, print_level=args.print_level, jit=args.jit,
                      expand=args.expand)
    if args.no_pointmass:
        guess = warm_start.straight_lines(p, start, ocp.gates_of(dyn.track), args.intervals, args.speed)
    else:
        lap = _pointmass_lap(args.task, args.pointmass, args.margin)
        guess = warm_start.from_pointmass(p, start, lap, args.intervals, args.time_scale)
    prob = ocp.build(p, dyn.track, start, opt)
    sol = ocp.solve(prob, guess, opt)
    out = {"task": args.task, "model": "full", "lap": "first", "options": vars(args)}
    out.update(report.summary(dyn, p, sol, opt))
    if not sol.success:
        out["unconverged_lap_time_s"], out["lap_time_s"] = out["lap_time_s"], None
        print(f"slung plan: IPOPT did not converge ({sol.status}); no lap time", file=sys.stderr)
    print(json.dumps({k: v for k, v in out.items() if k != "options"}, indent=1))
    if args.json:
        out["nodes"] = report.nodes(dyn, p, sol, opt)
        tmp = f"{args.json}.tmp"
        with open(tmp, "w") as f:
            json.dump(out, f, indent=1)
        os.replace(tmp, args.json)
    return 0 if sol.success else 1


if __name__ == "__main__":
    sys.exit(main())
