"""The retired hand-written point-mass solver (`experiments/tools/pointmass_lbfgs`): minimum-time
point-mass laps, checked against closed forms. Not in the default test run; from the repository
root: `python -m pytest experiments/tests` (python/tests' conftest supplies the helpers)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

import pytest

sys.path[:0] = [str(Path(__file__).resolve().parents[2] / "python" / "tests"),
                str(Path(__file__).resolve().parents[1] / "tools")]
from conftest import REPO, SLUNG_MISSING  # noqa: E402

pytest.importorskip("slung", reason=SLUNG_MISSING)

import slung  # noqa: E402
import pointmass_lbfgs as pointmass  # noqa: E402

# A gate 10 m straight above the start, passed upwards (its x axis rotated onto world +z).
VERTICAL_TRACK = """
name = "vertical"
[start]
position = [0.0, 0.0, 1.0]
[arena]
min = [-10.0, -10.0, 0.0]
max = [10.0, 10.0, 20.0]
[defaults]
opening = [1.5, 1.5]
frame = 0.25
[[gates]]
position = [0.0, 0.0, 11.0]
orientation = [0.7071067811865476, 0.0, -0.7071067811865476, 0.0]
"""


def _vertical_task(tmp_path):
    track = tmp_path / "vertical.toml"
    track.write_text(VERTICAL_TRACK)
    text = (REPO / "crates" / "tasks" / "configs" / "race1.toml").read_text()
    assert 'track = "split_s"' in text
    task = tmp_path / "race1_vertical.toml"
    task.write_text(text.replace('track = "split_s"', f'track = "{track}"'))
    return task


def test_the_track_getter_gives_the_resolved_gates():
    env = slung.VecEnv("race3", num_envs=1)
    t = env.track
    assert t["name"] == "split_s" and len(t["gates"]) == 7 and t["start"] == [-5.0, 4.5, 1.2]
    g = t["gates"][2]  # yaw -130 deg: passing direction (cos, sin, 0) of it
    yaw = math.radians(-130.0)
    assert g["centre"] == [9.2, -4.0, 1.2] and g["half_size"] == [0.75, 0.75]
    assert g["axes"][0] == pytest.approx([math.cos(yaw), math.sin(yaw), 0.0])
    assert g["axes"][2] == pytest.approx([0.0, 0.0, 1.0])
    assert slung.VecEnv("hover1", num_envs=1).track is None


def test_straight_climb_takes_the_closed_form_time(tmp_path):
    """From rest, 10 m straight up to the gate: full thrust upwards, t = sqrt(2 d / (a_max - g))."""
    prob = pointmass.problem_from_task(str(_vertical_task(tmp_path)))
    assert prob.twr == pytest.approx(2.70, abs=0.01)
    r = pointmass.solve(prob, "first", nodes=10, iterations=300)
    expected = math.sqrt(2 * 10.0 / (prob.a_max - prob.gravity))
    assert r["max_violation"] < 1e-4
    # The discretised optimum can only be slower than the continuous one, and only slightly.
    assert expected * (1 - 1e-3) <= r["time_s"] <= expected * 1.01
    (q,) = r["passages"]
    assert q["gate"] == 1 and q["speed_mps"] == pytest.approx((prob.a_max - prob.gravity) * expected, rel=0.02)
    # A policy that passed the gate 0.5 s later lost 0.5 s on the only segment; no flying lap
    # to compare without a second lap.
    seg = pointmass.compare({"laps": {"first": r}}, {"passages": {"0": {"time_s": r["time_s"] + 0.5}}})
    assert [row["segment"] for row in seg["first"]] == ["start-1"]
    assert seg["first"][0]["lost_s"] == pytest.approx(0.5)
    flying = {"lap": "flying", "passages": [{"gate": 1, "time_s": 1.0}]}
    assert pointmass.compare({"laps": {"flying": flying}}, {"passages": {"0": {"time_s": 2.0}}}) == {}
    seg = pointmass.compare({"laps": {"flying": flying}},
                            {"passages": {"0": {"time_s": 2.0}, "1": {"time_s": 3.5}, "2": {"time_s": 5.0}}})
    assert seg["flying"] == [{"segment": "1-1", "policy_s": 1.5, "pointmass_s": 1.0, "lost_s": 0.5}]


def test_cli_writes_json_and_refuses_a_hover_task(tmp_path, capsys):
    out = tmp_path / "pm.json"
    pointmass.main([str(_vertical_task(tmp_path)), "--lap", "first", "--nodes", "8", "--iterations", "200",
                    "--through", "centre", "--json", str(out)])
    r = json.loads(out.read_text())
    assert r["through"] == "centre" and set(r["laps"]) == {"first"}
    assert abs(r["laps"]["first"]["passages"][0]["offset_y_m"]) < 1e-3
    assert "first lap through the centres" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    with pytest.raises(SystemExit, match="not a flight JSON"):
        pointmass.main(["race1", "--compare", str(bad)])
    with pytest.raises(SystemExit, match="not a race task"):
        pointmass.main(["hover1"])
    with pytest.raises(SystemExit, match="--nodes"):
        pointmass.main(["race1", "--nodes", "2"])


def test_lap_progress_under_the_seed_credit_depends_on_the_line():
    """Σ_k d_{k+1}(x_k): crossing the split-S's first gate (gate 4) low, nearer gate 5 below it,
    earns less progress under the seed's passage credit than crossing at its centre; the
    continuous credit's lap is the centre line's for every line."""
    prob = pointmass.problem_from_task("race1")
    c = prob.centres[3]
    assert pointmass.distance_to_opening(prob, 3, c) == 0.0
    assert pointmass.distance_to_opening(prob, 3, c + prob.axes[3][0]) == pytest.approx(1.0)
    # 1 m outside the opening's edge in its plane: 1 m from the rectangle.
    assert pointmass.distance_to_opening(prob, 3, c + (prob.half[3][0] + 1.0) * prob.axes[3][1]) == pytest.approx(1.0)
    centres = {k: (0.0, 0.0) for k in range(len(prob.centres))}
    low = dict(centres)
    low[3] = (0.0, -0.75)
    assert pointmass.lap_progress(prob, low) < pointmass.lap_progress(prob, centres) - 0.3
    flying = {"lap": "flying", "passages": [{"gate": k + 1, "offset_y_m": 0.0, "offset_z_m": -0.75 if k == 3 else 0.0}
                                            for k in range(7)]}
    policy = {"passages": {str(i): {"offset_y_m": 0.0, "offset_z_m": 0.0} for i in range(14)}}
    p = pointmass.compare_progress(prob, {"laps": {"flying": flying}}, policy)
    assert p["policy_m"] == pytest.approx(p["continuous_m"]) and p["pointmass_m"] < p["policy_m"]
    assert pointmass.compare_progress(prob, {"laps": {"flying": flying}}, {"passages": {"0": {}}}) is None


def test_a_turn_rate_bound_costs_nothing_on_a_climb(tmp_path):
    """Thrust straight up from the start needs no turn: the bounded solve keeps the closed form."""
    prob = pointmass.problem_from_task(str(_vertical_task(tmp_path)))
    r = pointmass.solve(prob, "first", nodes=10, iterations=300, max_turn_rate=2.0)
    expected = math.sqrt(2 * 10.0 / (prob.a_max - prob.gravity))
    assert r["max_violation"] < 1e-4 and r["max_turn_rate"] == 2.0
    assert expected * (1 - 1e-3) <= r["time_s"] <= expected * 1.01
    assert r["turn_rate_reached"] <= 2.0 + 1e-9


def test_a_turn_rate_bound_slows_a_sideways_dash(tmp_path):
    """A gate 8 m to the side at the start's height: the free point mass tilts its thrust at once,
    the bounded one must turn it from vertical first, and a slower turn costs more."""
    track = tmp_path / "side.toml"
    track.write_text(VERTICAL_TRACK.split("[[gates]]")[0] + "[[gates]]\nposition = [8.0, 0.0, 1.0]\nyaw_deg = 0.0\n")
    text = (REPO / "crates" / "tasks" / "configs" / "race1.toml").read_text()
    task = tmp_path / "race1_side.toml"
    task.write_text(text.replace('track = "split_s"', f'track = "{track}"'))
    prob = pointmass.problem_from_task(str(task))
    free = pointmass.solve(prob, "first", nodes=10, iterations=300)
    times = []
    for w in (8.0, 2.0):
        r = pointmass.solve(prob, "first", nodes=10, iterations=300, max_turn_rate=w)
        assert r["max_violation"] < 1e-4 and r["turn_rate_reached"] <= w + 1e-9
        times.append(r["time_s"])
    assert free["time_s"] < times[0] < times[1]
    with pytest.raises(SystemExit, match="--max-turn-rate must be finite and > 0"):
        pointmass.main(["race1", "--max-turn-rate", "0"])


def test_the_trajectory_samples_become_demo_starts(tmp_path):
    """The climb's trajectory: `nodes` samples from rest at the start, thrust straight up, ending
    where the closed form puts it; `--thrust-scale` scales the closed form's thrust; the samples
    load as demo starts of a VecEnv, and bad files or arguments are refused by name."""
    task = str(_vertical_task(tmp_path))
    out = tmp_path / "pm.json"
    pointmass.main([task, "--lap", "first", "--nodes", "8", "--iterations", "300", "--thrust-scale", "0.9",
                    "--margin", "0.2", "--json", str(out)])
    r = json.loads(out.read_text())
    assert r["thrust_scale"] == 0.9 and r["margin_m"] == 0.2
    lap = r["laps"]["first"]
    prob = pointmass.problem_from_task(task)
    a = 0.9 * prob.a_max - prob.gravity
    assert lap["time_s"] == pytest.approx(math.sqrt(2 * 10.0 / a), rel=0.01)
    samples = lap["trajectory"]
    assert len(samples) == 8 and samples[0]["position_m"] == pytest.approx([0.0, 0.0, 1.0])
    assert samples[0]["velocity_mps"] == pytest.approx([0.0, 0.0, 0.0]) and samples[0]["time_s"] == 0.0
    for q in samples:
        assert q["next_gate"] == 0
        assert q["thrust_acc_mps2"][2] == pytest.approx(0.9 * prob.a_max, rel=0.01)
        # Constant acceleration from rest: z = 1 + a t²/2, v = a t.
        assert q["position_m"][2] == pytest.approx(1.0 + 0.5 * a * q["time_s"] ** 2, rel=0.02, abs=1e-6)
        assert q["velocity_mps"][2] == pytest.approx(a * q["time_s"], rel=0.02, abs=1e-6)
    demo = pointmass.load_demo_starts(str(out), ("first",))
    assert demo["positions"].shape == (8, 3) and demo["next_gates"].tolist() == [0] * 8
    env = slung.VecEnv(task, num_envs=4)
    env.set_demo_starts(**demo, fraction=1.0)
    with pytest.raises(ValueError, match="no `flying` lap"):
        pointmass.load_demo_starts(str(out), ("flying",))
    with pytest.raises(ValueError, match="next gate 3"):
        env.set_demo_starts(**{**demo, "next_gates": demo["next_gates"] + 3}, fraction=1.0)
    with pytest.raises(ValueError, match="demo_fraction"):
        env.set_demo_starts(**demo, fraction=2.0)
    with pytest.raises(ValueError, match=r"shape \(K, 3\)"):
        env.set_demo_starts(**{**demo, "velocities": demo["velocities"][:, :2]}, fraction=1.0)
    with pytest.raises(ValueError, match="finite"):
        bad = demo["positions"].copy()
        bad[2, 1] = float("nan")
        env.set_demo_starts(**{**demo, "positions": bad}, fraction=1.0)
    old = tmp_path / "old.json"
    del r["laps"]["first"]["trajectory"]
    old.write_text(json.dumps(r))
    with pytest.raises(ValueError, match="no `trajectory`"):
        pointmass.load_demo_starts(str(old), ("first",))
    with pytest.raises(SystemExit, match="--thrust-scale"):
        pointmass.main([task, "--thrust-scale", "1.5"])
    with pytest.raises(SystemExit, match="closes the smallest opening"):
        pointmass.main([task, "--margin", "0.75"])


def test_reference_writes_a_loadable_task_around_the_line(tmp_path, capsys):
    """`python -m reference` (experiments/tools): the base task plus a `[task.race.reference]` table
    holding the point-mass line; the env then logs the payload's excess distance; refuses a base
    that already has one, and bad arguments."""
    import tomllib

    import reference

    task = _vertical_task(tmp_path)
    pm = tmp_path / "pm.json"
    pointmass.main([str(task), "--lap", "first", "--nodes", "8", "--iterations", "200", "--json", str(pm)])
    out = tmp_path / "ref.toml"
    assert reference.main([str(pm), str(task), "--weight", "0.2", "--tube", "0.3", "--laps", "first",
                           "--out", str(out)]) == 0
    cfg = tomllib.loads(out.read_text())
    rf = cfg["task"]["race"]["reference"]
    assert rf["weight"] == 0.2 and rf["tube_m"] == 0.3 and len(rf["lines"]) == 1 and len(rf["lines"][0]) == 8
    assert rf["lines"][0][0] == pytest.approx([0.0, 0.0, 1.0])
    assert all(abs(q[0]) < 0.05 and abs(q[1]) < 0.05 for q in rf["lines"][0]), rf["lines"][0]
    env = slung.VecEnv(str(out), num_envs=2, threads=1)
    for _ in range(60):  # no thrust: the payload falls below the line's start and crashes
        env.step(-np.ones((2, env.num_actions), np.float32))
    log = env.take_log()
    assert log["episode/crash_ground"] >= 1 and log["reward/reference_excess"] > 0.0, log
    with pytest.raises(SystemExit, match="already has"):
        reference.main([str(pm), str(out), "--weight", "0.2", "--tube", "0.3", "--laps", "first", "--out",
                        str(tmp_path / "x.toml")])
    with pytest.raises(SystemExit, match="--tube must be"):
        reference.main([str(pm), str(task), "--weight", "0.2", "--tube", "-1", "--out", str(tmp_path / "y.toml")])
    with pytest.raises(SystemExit, match="no `flying` lap"):
        reference.main([str(pm), str(task), "--weight", "0.2", "--tube", "0.3", "--out", str(tmp_path / "z.toml")])
