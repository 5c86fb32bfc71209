"""Demonstration starts from a planned full-model lap (`slung_train.demo`): the nodes of a
`slung plan` result become whole-state training starts (`VecEnv.set_demo_states`), each flying
toward the right gate; an auto-reset lands on one (disturbed as every start is); bad states and
mismatched files are refused by name; `python -m slung_train.train --demo PLAN.json` uses them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SLUNG_MISSING

slung = pytest.importorskip("slung", reason=SLUNG_MISSING)
from slung_train import demo as demos  # noqa: E402

#: A converged first lap of race1 on the circle track (8 intervals a phase; docs/results/plan).
PLAN = REPO / "docs" / "results" / "plan" / "race1_circle.json"


def test_next_gates_follow_the_phases() -> None:
    # 2 phases of 2 intervals: nodes 0-1 fly toward gate 0, node 2 (on gate 0) and 3 toward
    # gate 1, node 4 (on gate 1, the lap's end) toward the next lap's gate 0.
    assert demos.plan_next_gates(5, 2, "first") == [0, 0, 1, 1, 0]
    # Flying: node 0 lies on gate 0, so phase 0 flies toward gate 1.
    assert demos.plan_next_gates(5, 2, "flying") == [1, 1, 0, 0, 1]
    with pytest.raises(ValueError, match="do not split"):
        demos.plan_next_gates(6, 2, "first")


def test_planned_nodes_become_training_starts() -> None:
    data = json.loads(PLAN.read_text())
    demo = demos.load(str(PLAN), ("first", "flying"), "race1_circle")
    assert demo.kind == "states" and len(demo) == len(data["nodes"])
    states, gates = demo.arrays["states"], demo.arrays["next_gates"]
    dyn = slung.Dynamics("race1_circle")
    assert states.shape == (len(data["nodes"]), dyn.state_dim)
    np.testing.assert_allclose(states[3, 0:3], data["nodes"][3]["state"]["payload"]["position"])
    env = slung.VecEnv("race1_circle", num_envs=16, seed=3, threads=1)
    demo.set_on(env, 1.0)
    env.reset()
    env.step(np.full((16, env.num_actions), np.nan, dtype=np.float32))  # every env ends: auto-reset
    for i in range(16):
        snap = env.snapshot(i)
        p = np.asarray(snap.state)[0:3]
        near = np.linalg.norm(states[:, 0:3] - p, axis=1) < 0.3
        assert near.any(), f"env {i} at {p} is on no planned node"
        assert snap.next_gate in set(gates[near].tolist()), (i, snap.next_gate, gates[near])
    toward = demo.keep_gates([2])
    assert set(toward.arrays["next_gates"].tolist()) == {2}
    with pytest.raises(ValueError, match="no sample flies toward gates"):
        demo.keep_gates([99])


def test_bad_plans_and_states_are_refused(tmp_path: Path) -> None:
    data = json.loads(PLAN.read_text())
    env = slung.VecEnv("race1_circle", num_envs=2)
    good = demos.load_plan_states(str(PLAN), slung.Dynamics("race1_circle"))
    bent = good["states"].copy()
    bent[1, 13] += 0.1  # link 0 off the unit sphere
    with pytest.raises(ValueError, match="state 1.*link 0"):
        env.set_demo_states(states=bent, next_gates=good["next_gates"], fraction=1.0)
    with pytest.raises(ValueError, match=r"shape \(K, 26\)"):
        env.set_demo_states(states=good["states"][:, :20], next_gates=good["next_gates"], fraction=1.0)
    with pytest.raises(ValueError, match="next gate"):
        env.set_demo_states(states=good["states"], next_gates=good["next_gates"] + 10, fraction=1.0)
    with pytest.raises(ValueError, match="through 6 gates.*has 7 gates"):
        demos.load_plan_states(str(PLAN), slung.Dynamics("race1"))
    with pytest.raises(ValueError):  # race3's state is longer than race1's
        demos.load(str(PLAN), (), "race3_circle")
    broken = tmp_path / "broken.json"
    data["nodes"][2]["state"]["links"][0]["direction"] = [2.0, 0.0, 0.0]
    broken.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"nodes\[2\].*links\[0\].direction"):
        demos.load_plan_states(str(broken), slung.Dynamics("race1_circle"))
    data["lap_time_s"] = None
    broken.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="did not converge"):
        demos.load_plan_states(str(broken), slung.Dynamics("race1_circle"))


def test_training_takes_a_plan_as_demo(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "slung_train.train",
            "--task",
            "race1_circle",
            "--iterations",
            "1",
            "--envs",
            "4",
            "--steps-per-env",
            "4",
            "--threads",
            "1",
            "--hidden",
            "8",
            "--demo",
            str(PLAN),
            "--demo-fraction",
            "0.5",
            "--out",
            str(tmp_path / "run"),
            "--no-export",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO / "python" / "train")},
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    nodes = len(json.loads(PLAN.read_text())["nodes"])
    assert f"demo starts: {nodes} planned states of {PLAN}" in done.stdout
