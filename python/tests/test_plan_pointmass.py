"""The point mass on CasADi/IPOPT (`slung_plan.pointmass`, `slung plan --model pointmass`)
against a known analytic case and against the hand-written L-BFGS solver's figures.

- Analytic: from rest straight up to a horizontal gate D above the start, the fastest lap is
  full thrust up all the way, T = sqrt(2 D / (a_max − g)) (the steps are integrated exactly,
  so any grid holds it), with or without a turn-rate bound (the thrust starts up).
- race1 (20 intervals a phase, as the hand-written solver's 20 nodes): first and flying laps
  within 0.5 % of `docs/results/pointmass_race1.json` (the retired `python -m pointmass_lbfgs race1
  --json …`, no turn-rate bound) and the first lap with `--max-turn-rate 11.3` within 0.5 % of
  `docs/results/plan/pm_race1.json`; IPOPT may be a little faster (a better optimum), not slower.
- The flying lap is periodic and starts on gate 1; the turn-rate bound holds; the CLI's JSON
  has `lap`, `model`, the nodes' position, velocity and thrust, and a `laps` entry that warm-
  starts the full model.
Each solve takes well under a second.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SLUNG_MISSING

pytest.importorskip("casadi", reason="casadi is not installed (python/requirements.txt)")
pytest.importorskip("slung", reason=SLUNG_MISSING)

import slung  # noqa: E402
from slung_plan import ocp, pointmass, warm_start  # noqa: E402
from slung_plan.model import params_of  # noqa: E402

REL = 0.005


def _pm(task: str) -> pointmass.PointMass:
    return pointmass.PointMass.of(params_of(slung.Dynamics(task)))


def vertical_track(d: float) -> dict:
    """A start at the origin and one horizontal gate d [m] above it, passed upwards."""
    axes = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # rows: passing direction, y, z
    gate = {"centre": [0.0, 0.0, d], "axes": axes, "half_size": [0.5, 0.5]}
    return {"start": [0.0, 0.0, 0.0], "arena_min": [-50.0] * 3, "arena_max": [50.0] * 3, "gates": [gate]}


@pytest.mark.parametrize("turn", [None, 11.3])
def test_straight_up_is_full_thrust(turn: float | None) -> None:
    pm, d = _pm("race1"), 5.0
    opt = ocp.Options(intervals=4, max_turn_rate=turn)
    sol, _ = pointmass.plan(pm, vertical_track(d), opt, 5.0)
    assert sol.success, sol.status
    want = np.sqrt(2.0 * d / (pm.a_max - pm.gravity))
    assert abs(sol.lap_time_s - want) < 1e-6 * want, (sol.lap_time_s, want)
    acc = pointmass.thrust_acc(sol, turn is not None)
    np.testing.assert_allclose(acc, np.tile([0.0, 0.0, pm.a_max], (len(acc), 1)), atol=1e-4)


def test_thrust_scale_scales_the_bound() -> None:
    """`--thrust-scale 0.9`: the straight climb at 0.9 a_max, T = sqrt(2 D / (0.9 a_max − g))."""
    full = _pm("race1")
    pm = pointmass.PointMass.of(params_of(slung.Dynamics("race1")), 0.9)
    assert pm.a_max == pytest.approx(0.9 * full.a_max)
    sol, _ = pointmass.plan(pm, vertical_track(5.0), ocp.Options(intervals=4), 5.0)
    assert sol.success, sol.status
    assert sol.lap_time_s == pytest.approx(np.sqrt(10.0 / (0.9 * full.a_max - full.gravity)), rel=1e-6)


def _solve(task: str, lap: str, turn: float | None) -> ocp.Solution:
    opt = ocp.Options(intervals=20, lap=lap, max_turn_rate=turn)
    sol, _ = pointmass.plan(_pm(task), ocp.track_of(slung.Dynamics(task)), opt, 5.0)
    assert sol.success and sol.max_violation < 1e-6, (sol.status, sol.max_violation)
    return sol


@pytest.mark.parametrize(
    "lap, turn, reference",
    [
        ("first", None, "docs/results/pointmass_race1.json"),
        ("flying", None, "docs/results/pointmass_race1.json"),
        ("first", 11.3, "docs/results/plan/pm_race1.json"),
    ],
)
def test_race1_against_the_handwritten_solver(lap: str, turn: float | None, reference: str) -> None:
    ref = json.loads((REPO / reference).read_text())
    assert ref.get("max_turn_rate") == turn and ref["nodes"] == 20 and ref.get("margin_m", 0.0) == 0.0
    want = ref["laps"][lap]["time_s"]
    got = _solve("race1", lap, turn).lap_time_s
    assert (1.0 - REL) * want < got < (1.0 + 1e-6) * want, (got, want)


def test_flying_lap_is_periodic_and_turns_within_the_bound() -> None:
    opt = ocp.Options(intervals=8, lap="flying", max_turn_rate=11.3)
    track = ocp.track_of(slung.Dynamics("race1_circle"))
    sol, free = pointmass.plan(_pm("race1_circle"), track, opt, 5.0)
    assert sol.success and free is not None and free.success
    np.testing.assert_allclose(sol.states[-1], sol.states[0], rtol=0, atol=1e-9)
    gate = ocp.gates_of(track)[0]
    local = gate.axes.T @ (sol.states[0, 0:3] - gate.centre)
    assert abs(local[0]) < 1e-9 and np.all(np.abs(local[1:]) <= gate.half + 1e-9)
    assert gate.axes[:, 0] @ sol.states[0, 3:6] > 0
    reached = pointmass.turn_rate_reached(sol, opt)
    assert reached is not None and reached <= 11.3 * (1 + 1e-6)
    assert sol.lap_time_s >= free.lap_time_s * (1 - 1e-6)  # up to IPOPT's tolerance
    norms = np.linalg.norm(pointmass.thrust_acc(sol, True), axis=1)
    assert norms.max() <= _pm("race1_circle").a_max * (1 + 1e-9)


def test_cli_writes_the_lap_and_warm_starts_the_full_model(tmp_path: Path) -> None:
    out = tmp_path / "pm.json"
    args = [
        "--task",
        "race1_circle",
        "--model",
        "pointmass",
        "--lap",
        "flying",
        "--intervals",
        "4",
        "--print-level",
        "0",
        "--json",
        str(out),
    ]
    done = subprocess.run(
        [sys.executable, "-m", "slung_plan", *args], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    r = json.loads(out.read_text())
    assert r["lap"] == "flying" and r["model"] == "pointmass" and r["solver"]["success"]
    assert r["lap_time_s"] > 0 and len(r["nodes"]) == 6 * 4 + 1
    assert set(r["nodes"][0]) == {"t", "dt", "state", "thrust_acc_mps2", "thrust_n"}
    assert set(r["nodes"][0]["state"]) == {"position", "velocity"}
    dyn = slung.Dynamics("race1_circle")
    p, start = params_of(dyn), np.array(dyn.nominal_start)
    guess = warm_start.from_pointmass(p, start, r["laps"]["flying"], 4, kind="flying")
    prob = ocp.build(p, ocp.track_of(dyn), start, ocp.Options(intervals=4, lap="flying"))
    w = prob.pack(guess)
    assert w.size == prob.lbx.size
    np.testing.assert_allclose(guess.states[0, 0:3], r["nodes"][0]["state"]["position"])
