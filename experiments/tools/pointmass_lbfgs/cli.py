"""The command line of `python -m pointmass_lbfgs`: solve the laps, print them, compare a
flight, write the JSON."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os

import torch

from pointmass_lbfgs.problem import problem_from_task
from pointmass_lbfgs.report import compare, compare_progress
from pointmass_lbfgs.solver import solve


def main(argv: list[str] | None = None) -> dict:
    """Runs the command line (`argv`, default `sys.argv[1:]`); returns the result it prints and
    writes with `--json`."""
    import pointmass_lbfgs as pointmass

    p = argparse.ArgumentParser(prog="python -m pointmass_lbfgs", description=pointmass.__doc__.split("\n\n")[0])
    p.add_argument("task", help="race task: built-in name (race1, race3, ...) or task TOML path")
    p.add_argument("--through", choices=["opening", "centre"], default="opening",
                   help="pass anywhere inside each opening (default) or through its centre")
    p.add_argument("--lap", choices=["first", "flying", "both"], default="both")
    p.add_argument("--nodes", type=int, default=20, help="piecewise-constant accelerations per segment")
    p.add_argument("--iterations", type=int, default=1500,
                   help="L-BFGS iterations per penalty stage (fewer stop in worse local optima: 300 gave 6.53 s "
                        "instead of 6.19 s on race1's first lap)")
    p.add_argument("--max-turn-rate", type=float, default=None, metavar="RAD_S",
                   help="bound the turn rate of the thrust direction [rad/s] (a quad's roll/pitch rate limit: "
                        "8, or 11.3 with both axes at 8); the first lap then starts with the thrust up")
    p.add_argument("--margin", type=float, default=0.0, metavar="M",
                   help="shrink every opening by M [m] on each side (a line for training demonstrations "
                        "should keep clear of the frames: the race task's training margin plus the start "
                        "disturbance)")
    p.add_argument("--thrust-scale", type=float, default=1.0, metavar="S",
                   help="use S times the summed thrust limit (0 < S ≤ 1; the quads of race3 cannot all "
                        "thrust in parallel: their best net thrust is about 0.95 of the sum)")
    p.add_argument("--compare", default=None, metavar="FLIGHT_JSON",
                   help="a `python -m slung_train.flight --json` result: print where the policy loses time, "
                        "segment by segment")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the result as JSON")
    args = p.parse_args(argv)
    flight = None
    if args.compare:
        try:
            with open(args.compare) as f:
                flight = json.load(f)
        except (OSError, ValueError) as e:
            raise SystemExit(f"--compare {args.compare}: cannot read it ({e})") from None
        if not isinstance(flight, dict) or not isinstance(flight.get("passages"), dict):
            raise SystemExit(f"--compare {args.compare}: not a flight JSON (no `passages`)")
    if args.nodes < 4:
        raise SystemExit(f"--nodes must be at least 4, got {args.nodes}")
    if args.iterations < 1:
        raise SystemExit(f"--iterations must be at least 1, got {args.iterations}")
    if args.max_turn_rate is not None and not (math.isfinite(args.max_turn_rate) and args.max_turn_rate > 0):
        raise SystemExit(f"--max-turn-rate must be finite and > 0, got {args.max_turn_rate}")
    if not (math.isfinite(args.thrust_scale) and 0 < args.thrust_scale <= 1):
        raise SystemExit(f"--thrust-scale must be in (0, 1], got {args.thrust_scale}")
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise SystemExit(f"--margin must be finite and ≥ 0, got {args.margin}")
    torch.set_num_threads(1)
    prob = problem_from_task(args.task)
    if args.margin >= float(prob.half.min()):
        raise SystemExit(f"--margin {args.margin} m closes the smallest opening (half size {float(prob.half.min())} m)")
    prob = dataclasses.replace(prob, half=prob.half - args.margin, a_max=prob.a_max * args.thrust_scale,
                               twr=prob.twr * args.thrust_scale)
    laps = ["first", "flying"] if args.lap == "both" else [args.lap]
    result = {"task": args.task, "thrust_to_weight": prob.twr, "through": args.through, "nodes": args.nodes,
              "iterations": args.iterations, "max_turn_rate": args.max_turn_rate, "margin_m": args.margin,
              "thrust_scale": args.thrust_scale, "laps": {}}
    for lap in laps:
        r = solve(prob, lap, through_centre=args.through == "centre", nodes=args.nodes, iterations=args.iterations,
                  max_turn_rate=args.max_turn_rate)
        result["laps"][lap] = r
        rate = "" if args.max_turn_rate is None else f", thrust turning ≤ {args.max_turn_rate:g} rad/s"
        print(f"{args.task}: {lap} lap through the {'centres' if args.through == 'centre' else 'openings'}, "
              f"thrust/weight {prob.twr:.2f}{rate}: {r['time_s']:.3f} s (largest violation {r['max_violation']:.1e} m)")
        print("  gate   time [s]  speed [m/s]  offset y [m]  offset z [m]")
        for q in r["passages"]:
            print(f"  {q['gate']:>4} {q['time_s']:>10.3f} {q['speed_mps']:>12.2f} {q['offset_y_m']:>13.2f} "
                  f"{q['offset_z_m']:>13.2f}")
    if flight is not None:
        result["compare"] = {"flight": args.compare, "policy": flight.get("policy"), "segments": compare(result, flight)}
        for lap, rows in result["compare"]["segments"].items():
            print(f"  {lap} lap, segment by segment: {flight.get('policy')} against the point mass")
            print("  segment   policy [s]  point mass [s]  lost [s]")
            for row in rows:
                print(f"  {row['segment']:>7} {row['policy_s']:>12.3f} {row['pointmass_s']:>15.3f} {row['lost_s']:>9.3f}")
            print(f"  {'total':>7} {sum(r['policy_s'] for r in rows):>12.3f} {sum(r['pointmass_s'] for r in rows):>15.3f} "
                  f"{sum(r['lost_s'] for r in rows):>9.3f}")
        progress = compare_progress(prob, result, flight)
        if progress is not None:
            result["compare"]["flying_lap_progress"] = progress
            print(f"  progress per flying lap with the seed's passage credit (to the openings): point mass "
                  f"{progress['pointmass_m']:.2f} m, policy {progress['policy_m']:.2f} m; any line with "
                  f"progress_at_passage = \"continuous\": {progress['continuous_m']:.2f} m")
    if args.json:
        tmp = f"{args.json}.tmp"
        with open(tmp, "w") as f:
            json.dump(result, f, indent=2)
        os.replace(tmp, args.json)
    return result


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
