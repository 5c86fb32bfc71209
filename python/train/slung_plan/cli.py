"""`python -m slung_plan --task TASK` (`slung plan --task TASK`): the minimum-time first or flying
lap of a race task, of the full model or of the point mass.

    slung plan --task race1_circle --no-pointmass --intervals 8 --json out.json
    slung plan --task race3 --cables --max-tension 100 --pointmass pm.json --json out.json
    slung plan --task race1 --lap flying --pointmass pm.json --intervals 20 --json out.json
    slung plan --task race1 --model pointmass --lap flying --intervals 20 --json out.json

`--model full` (default, `slung_plan.ocp`): the warm start is a point-mass lap (`--pointmass
FILE`: a `--model pointmass --json` result, or one of the retired hand-written solver's,
holding the lap asked for, `laps.first` or `laps.flying`), else one is solved here first (the
point mass on this solver, its thrust turning at most 11.3 rad/s, 20 intervals a phase), else
(`--no-pointmass`) straight lines through the gate centres. `--model pointmass`
(`slung_plan.pointmass`): the point mass on the same grid, from straight lines
(`--speed`), optionally with `--max-turn-rate` and `--thrust-scale` (a demo line flown below
the full thrust; its `laps` are training demo starts: `python -m slung_train.train --demo`).
Exit code 0 only when IPOPT reports success; a
solve that did not converge says so (its status, on stderr too) and reports no lap time
(`lap_time_s` null; the unconverged iterate's in `unconverged_lap_time_s`). The JSON has
`"lap"` ("first" or "flying") and `"model"` ("full" or "pointmass").
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from dataclasses import replace

import numpy as np

import slung
from slung_plan import clearance, ocp, pointmass, report, warm_start
from slung_plan.model import params_of

#: The warm start's bound on how fast the point mass's thrust turns [rad/s]: 8 rad/s about
#: both tilt axes at once (8√2).
WARM_START_TURN_RATE = 11.3


def _pointmass_lap(dyn: slung.Dynamics, task: str, path: str | None, opt: ocp.Options) -> dict:
    """The `opt.lap` ("first" or "flying") of a point-mass result file, or one solved now by
    the point mass on this solver (`slung_plan.pointmass`, the thrust direction turning at
    most 11.3 rad/s, 20 intervals a phase, the same margin)."""
    lap = opt.lap
    if path is not None:
        try:
            with open(path) as f:
                laps = json.load(f)["laps"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise SystemExit(f"--pointmass {path}: not a point-mass result with `laps` ({e!r})") from None
        if lap not in laps:
            raise SystemExit(
                f"--pointmass {path}: has no `{lap}` lap (has: {', '.join(laps) or 'none'}); solve "
                f"one with `slung plan --task {task} --model pointmass --lap {lap} --max-turn-rate 11.3 "
                f"--intervals 20 --json FILE`"
            )
        return laps[lap]
    pm = pointmass.PointMass.of(params_of(dyn))
    pm_opt = ocp.Options(intervals=20, lap=lap, margin=opt.margin, max_turn_rate=WARM_START_TURN_RATE)
    sol, _ = pointmass.plan(pm, ocp.track_of(dyn), pm_opt, 5.0)
    if not sol.success:
        raise SystemExit(
            f"the point-mass warm start did not converge ({sol.status}); pass --pointmass FILE or --no-pointmass"
        )
    return pointmass.result(pm, ocp.track_of(dyn), sol, pm_opt)["laps"][lap]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m slung_plan", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", required=True, help="race task: built-in name or task TOML path")
    p.add_argument(
        "--lap",
        choices=list(ocp.LAPS),
        default="first",
        help="first lap from the nominal start at rest, or the flying (periodic) lap from gate 1 to gate 1",
    )
    p.add_argument(
        "--model",
        choices=["full", "pointmass"],
        default="full",
        help="the full model (payload, links, quads) or the point mass "
        "(the system's mass and summed thrust, no attitude)",
    )
    p.add_argument(
        "--max-turn-rate",
        type=float,
        default=None,
        metavar="RAD_S",
        help="point mass only: bound how fast the thrust direction turns [rad/s]",
    )
    p.add_argument(
        "--thrust-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="point mass only: its thrust bound is S times the system's (0 < S <= 1)",
    )
    p.add_argument("--intervals", type=int, default=10, help="shooting intervals per gate-to-gate phase")
    p.add_argument("--rk4-steps", type=int, default=4, help="RK4 steps per interval")
    p.add_argument("--margin", type=float, default=0.0, help="shrink every opening by M [m] per side")
    p.add_argument("--cables", action="store_true", help="every link tension ≥ 0")
    p.add_argument("--max-tension", type=float, default=None, help="every link tension ≤ N [N]")
    p.add_argument(
        "--tension-at",
        choices=list(ocp.TENSION_AT),
        default="nodes",
        help="where --cables and --max-tension hold: at the nodes, or at every RK4 step's start "
        "within each interval too (between nodes a node-bounded lap can still push)",
    )
    p.add_argument(
        "--clearance",
        type=float,
        default=None,
        metavar="R",
        help="quads (spheres of radius R [m]) and links (segments) through the openings, clear of every "
        "gate frame (solves the lap without it first, to fix where each quad crosses each gate)",
    )
    p.add_argument("--smoothing", type=float, default=0.0, help="weight of squared motor-thrust changes")
    p.add_argument("--max-iter", type=int, default=1000)
    p.add_argument("--time-scale", type=float, default=1.0, help="stretch the point-mass lap's times")
    p.add_argument("--pointmass", default=None, metavar="JSON", help="point-mass result to warm-start from")
    p.add_argument("--no-pointmass", action="store_true", help="warm-start from straight lines instead")
    p.add_argument("--speed", type=float, default=5.0, help="straight-line guess speed [m/s]")
    p.add_argument("--jit", action="store_true", help="compile the NLP to C with gcc (much faster iterations)")
    p.add_argument(
        "--expand",
        action="store_true",
        help="expand the NLP to one SX graph: about 2× faster iterations for n = 1, but memory grows "
        "fast with n (race3 at 16 intervals per phase took > 18 GB)",
    )
    p.add_argument("--print-level", type=int, default=5, help="IPOPT's print level")
    p.add_argument("--json", default=None, metavar="OUT", help="write the result (with every node) here")
    return p


def _check(args: argparse.Namespace) -> None:
    """Refuses option combinations that do not apply (SystemExit with the reason)."""
    if args.intervals < 1:
        raise SystemExit(f"--intervals must be at least 1, got {args.intervals}")
    if args.model == "pointmass":  # (--no-pointmass is what it does anyway: straight lines)
        full_only = {
            "--cables": args.cables,
            "--max-tension": args.max_tension is not None,
            "--tension-at": args.tension_at != "nodes",
            "--clearance": args.clearance is not None,
            "--smoothing": args.smoothing != 0.0,
            "--pointmass": args.pointmass is not None,
            "--time-scale": args.time_scale != 1.0,
            "--jit": args.jit,
            "--expand": args.expand,
        }
        bad = [k for k, v in full_only.items() if v]
        if bad:
            raise SystemExit(f"{', '.join(bad)}: only with --model full")
        w = args.max_turn_rate
        if w is not None and not (np.isfinite(w) and w > 0):
            raise SystemExit(f"--max-turn-rate must be finite and > 0, got {w}")
        if not 0.0 < args.thrust_scale <= 1.0:
            raise SystemExit(f"--thrust-scale must be in (0, 1], got {args.thrust_scale}")
    elif args.max_turn_rate is not None:
        raise SystemExit("--max-turn-rate: only with --model pointmass (the full model's body rates are bounded)")
    elif args.thrust_scale != 1.0:
        raise SystemExit("--thrust-scale: only with --model pointmass (the full model flies its motors' limits)")


def _options(args: argparse.Namespace) -> ocp.Options:
    return ocp.Options(
        intervals=args.intervals,
        lap=args.lap,
        rk4_steps=args.rk4_steps,
        margin=args.margin,
        cables=args.cables,
        max_tension=args.max_tension,
        tension_at=args.tension_at,
        smoothing=args.smoothing,
        max_iter=args.max_iter,
        print_level=args.print_level,
        jit=args.jit,
        expand=args.expand,
        max_turn_rate=args.max_turn_rate,
    )


Solved = tuple[dict, ocp.Solution, Callable[[], list]]


def _full(args: argparse.Namespace, dyn: slung.Dynamics, opt: ocp.Options) -> Solved:
    """Solves the full model's lap: (the result without nodes, the solution, the nodes' maker)."""
    p, start = params_of(dyn), np.array(dyn.nominal_start)
    if args.no_pointmass:
        guess = warm_start.straight_lines(
            p, start, ocp.gates_of(ocp.track_of(dyn)), args.intervals, args.speed, args.lap
        )
    else:
        lap = _pointmass_lap(dyn, args.task, args.pointmass, opt)
        guess = warm_start.from_pointmass(p, start, lap, args.intervals, args.time_scale, args.lap)
    track = ocp.track_of(dyn)
    reference = None
    if args.clearance is not None:
        # The lap without clearance fixes where each quad crosses each gate's plane and warm-starts
        # the lap with it (slung_plan.clearance).
        reference = ocp.solve(ocp.build(p, track, start, opt), guess, opt)
        if not reference.success:
            raise SystemExit(f"the reference lap (without --clearance) did not converge ({reference.status})")
        frames = [float(g["frame"]) for g in track["gates"]]
        crossings = clearance.find_crossings(p, ocp.gates_of(track), frames, reference.states, opt.intervals, opt.lap)
        opt = replace(opt, clearance=args.clearance, crossings=tuple(crossings))
        guess = warm_start.Guess(reference.durations, reference.states, reference.motors)
    prob = ocp.build(p, track, start, opt)
    sol = ocp.solve(prob, guess, opt)
    out = report.summary(dyn, p, sol, opt)
    if reference is not None:
        times = warm_start.node_times(sol.durations, opt.intervals)
        frames = [float(g["frame"]) for g in track["gates"]]
        measured = clearance.check(
            dyn, p, ocp.gates_of(track), frames, sol.states, sol.motors, times, list(opt.crossings)
        )
        out["clearance"] = {
            "radius_m": args.clearance,
            "quad_crossings": sum(len(c.quad_crossings) for c in opt.crossings),
            "link_straddles": sum(len(c.straddles) for c in opt.crossings),
            "reference_lap_time_s": reference.lap_time_s,
            "reference_wall_time_s": reference.wall_time_s,
            **measured,
            # Whether the lap as flown by the model (not only at the nodes) keeps every quad and
            # link off the frames near the gates.
            "holds": measured["quad_margin_min_m"] >= 0.0 and measured["link_margin_min_m"] >= 0.0,
        }
        if not out["clearance"]["holds"]:
            print(
                "slung plan: --clearance: between the nodes the lap touches a frame "
                f"(quads {measured['quad_margin_min_m']:.3f} m, links {measured['link_margin_min_m']:.3f} m "
                "inside the openings at their least); refine --intervals",
                file=sys.stderr,
            )
    final = opt
    return out, sol, lambda: report.nodes(dyn, p, sol, final)


def _pointmass(args: argparse.Namespace, dyn: slung.Dynamics, opt: ocp.Options) -> Solved:
    """Solves the point mass's lap: (the result without nodes, the solution, the nodes' maker)."""
    pm = pointmass.PointMass.of(params_of(dyn), args.thrust_scale)
    sol, free = pointmass.plan(pm, ocp.track_of(dyn), opt, args.speed)
    out = pointmass.result(pm, ocp.track_of(dyn), sol, opt)
    nodes = out.pop("nodes")
    if free is not None:
        out["free_lap_time_s"] = free.lap_time_s if free.success else None
    return out, sol, lambda: nodes


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    _check(args)
    dyn = slung.Dynamics(args.task)
    if dyn.track is None:
        raise SystemExit(f"{args.task} is not a race task")
    opt = _options(args)
    out = {"task": args.task, "model": args.model, "lap": args.lap, "options": vars(args)}
    solved, sol, nodes = (_full if args.model == "full" else _pointmass)(args, dyn, opt)
    out.update(solved)
    if not sol.success:
        out["unconverged_lap_time_s"], out["lap_time_s"] = out["lap_time_s"], None
        print(f"slung plan: IPOPT did not converge ({sol.status}); no lap time", file=sys.stderr)
    print(json.dumps({k: v for k, v in out.items() if k not in ("options", "laps")}, indent=1))
    if args.json:
        out["nodes"] = nodes()
        tmp = f"{args.json}.tmp"
        with open(tmp, "w") as f:
            json.dump(out, f, indent=1)
        os.replace(tmp, args.json)
    return 0 if sol.success else 1


if __name__ == "__main__":
    sys.exit(main())
