"""Retired (session 34, issue 40): the hand-written point-mass solver (penalty method, L-BFGS in
torch) that gave the project's first lap-time bound and the recipes' demo lines
(`policies/recipes/race{1,3}/pointmass_demo.json`). The product's point mass is now
`slung plan --model pointmass` (CasADi + IPOPT, `python/train/slung_plan/pointmass.py`), which
reproduces these laps within 0.1 % (`python/tests/test_plan_pointmass.py`). Run this one from the
repository root with `PYTHONPATH=python/train:experiments/tools python -m pointmass_lbfgs …`;
its tests: `experiments/tests/test_pointmass_lbfgs.py`.

Minimum-time laps of a point mass on a race task's track: the bound a policy is measured against.

The point mass has the task's total mass and the sum of its quads' thrust limits; its thrust may
point anywhere (no attitude, no rate limit, no payload swing, no drag). It must cross each gate's
plane in the passing direction, inside the opening (or exactly through the centre with
`--through centre`), in order. Two laps are solved:

- `first`: from the track's start position at rest through every gate once, ending at the last
  gate (the eval's "first lap from rest");
- `flying`: a periodic lap from gate 1 back to gate 1 (the eval's flying lap).

With `--max-turn-rate W` [rad/s] the thrust's direction may turn no faster than W (a quad turns
its thrust axis with its roll and pitch rates: W = 8 rad/s about one axis, 8√2 ≈ 11.3 rad/s with
both at the seed's limit), and the first lap starts with the thrust pointing up. That is an
estimate of the cost of the rate limit, not a strict bound for the payload systems: it ignores
the rate controller's lag (which makes it optimistic) and treats the system as one body with
one thrust direction.

Method: each segment between gates has its own duration and `--nodes` piecewise-constant
accelerations (thrust acceleration bounded by construction: `a_max tanh|u| u/|u|`), integrated
exactly. With a turn-rate bound the controls are instead a thrust magnitude `a_max σ(s)` and a
rotation of the direction per node by at most `W h` (`h` the node's length), composed from the
start direction, so the bound holds by construction. The gate conditions are penalties whose
weight grows in stages to 1e7 while L-BFGS minimises the lap time; the result reports the
largest remaining violation [m]. A solution is a feasible trajectory up to that violation, so its
time is an upper bound on the optimum of the discretised problem (a local optimum: the problem is
not convex in the durations).

    python -m pointmass_lbfgs race1 --json out.json
    python -m pointmass_lbfgs policies/recipes/race3/opening.toml --through centre
    python -m pointmass_lbfgs race1 --compare experiments/results/flight_race1.json

Modules: `problem` (the track as tensors), `solver` (the lap's optimisation), `report` (a flight against the line), `cli` (the command line).
"""

from pointmass_lbfgs.cli import main
from slung_train.demo import load_demo_starts
from pointmass_lbfgs.problem import Problem, problem_from_task
from pointmass_lbfgs.report import compare, compare_progress, distance_to_opening, lap_progress
from pointmass_lbfgs.solver import solve, trajectory

__all__ = [
    "Problem",
    "compare",
    "compare_progress",
    "distance_to_opening",
    "lap_progress",
    "load_demo_starts",
    "main",
    "problem_from_task",
    "solve",
    "trajectory",
]
