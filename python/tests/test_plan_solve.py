"""`slung plan` end to end on a short problem (race1 on the circle track, 4 intervals per
phase of 8 RK4 steps, straight-line warm start; a few seconds): IPOPT converges; every planned interval is a
`slung sim` scenario that, integrated by the Rust model at a 0.1 ms step, ends on the next node
within 1 mm (positions) and 1 mrad (directions, attitudes); a solve cut short says so (its
status, exit code ≠ 0, no lap time); `--cables` keeps every link tension ≥ 0 at the nodes, and with `--tension-at steps`
at every RK4 step's start.

The flying lap (`--lap flying`) on the same short problem: it converges, its last node repeats
its first within 1e-6 (payload position and velocity, link directions and rates, thrust axes,
attitudes as rotations, body rates), its first node is on gate 1 inside the opening moving
forward, and its intervals replay in `slung sim` as the first lap's do. Bad option
combinations are refused.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SLUNG_MISSING, slung_bin

pytest.importorskip("casadi", reason="casadi is not installed (python/requirements.txt)")
pytest.importorskip("slung", reason=SLUNG_MISSING)

SHORT = ["--task", "race1_circle", "--no-pointmass", "--intervals", "4", "--rk4-steps", "8", "--print-level", "0"]


def plan(tmp_path: Path, *extra: str) -> tuple[subprocess.CompletedProcess[str], dict]:
    out = tmp_path / "plan.json"
    done = subprocess.run(
        [sys.executable, "-m", "slung_plan", *SHORT, *extra, "--json", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    return done, json.loads(out.read_text())


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> dict:
    done, result = plan(tmp_path_factory.mktemp("plan"))
    assert done.returncode == 0, done.stderr[-2000:]
    return result


def test_a_short_solve_converges_to_a_lap(solved: dict) -> None:
    s = solved["solver"]
    assert s["success"] and s["status"] == "Solve_Succeeded", s
    assert s["max_violation"] < 1e-6
    # Six gates on a 5 m circle: a lap of a few seconds, the phase times summing to it.
    assert 1.5 < solved["lap_time_s"] < 5.0
    assert abs(sum(solved["phase_times_s"]) - solved["lap_time_s"]) < 1e-9
    nodes = solved["nodes"]
    assert abs(nodes[-1]["t"] - solved["lap_time_s"]) < 1e-9
    assert all(n["dt"] > 0 for n in nodes[:-1]) and "input" not in nodes[-1]
    motors = np.array([n["motors"] for n in nodes[:-1]])
    assert motors.min() >= -1e-9 and motors.max() <= 8.299 + 1e-9


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def _quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(2.0 * np.arccos(np.clip(abs(np.dot(a, b)), -1.0, 1.0)))


def replay_worst(nodes: list[dict], tmp_path: Path) -> tuple[float, float]:
    """Largest payload position [m] and direction/attitude [rad] differences between every
    node and `slung sim` integrating the interval before it at 0.1 ms (skips without the binary)."""
    binary = slung_bin()
    if not binary.is_file():
        pytest.skip(f"no `slung` binary at {binary} (cargo build --release -p slung-cli, or set SLUNG_BIN)")
    worst_pos, worst_ang = 0.0, 0.0
    for j in range(len(nodes) - 1):
        sc = {
            "system": {"preset": "race1"},
            "state": nodes[j]["state"],
            "input": nodes[j]["input"],
            "duration": nodes[j]["dt"],
            "dt": 1e-4,
            "integrator": "rk4",
        }
        path = tmp_path / f"i{j}.json"
        path.write_text(json.dumps(sc))
        done = subprocess.run([str(binary), "sim", str(path)], capture_output=True, text=True, check=True)
        got, want = json.loads(done.stdout)["state"], nodes[j + 1]["state"]
        worst_pos = max(
            worst_pos, float(np.abs(np.subtract(got["payload"]["position"], want["payload"]["position"])).max())
        )
        angles = [_quat_angle(np.array(got["payload"]["attitude"]), np.array(want["payload"]["attitude"]))]
        for gl, wl in zip(got["links"], want["links"]):
            angles.append(_angle(np.array(gl["direction"]), np.array(wl["direction"])))
        for gq, wq in zip(got["quads"], want["quads"]):
            angles.append(_quat_angle(np.array(gq["attitude"]), np.array(wq["attitude"])))
        worst_ang = max(worst_ang, max(angles))
    return worst_pos, worst_ang


def test_every_interval_replays_in_slung_sim(solved: dict, tmp_path: Path) -> None:
    worst_pos, worst_ang = replay_worst(solved["nodes"], tmp_path)
    assert worst_pos < 1e-3, f"payload position off by {worst_pos} m"
    assert worst_ang < 1e-3, f"a direction or attitude off by {worst_ang} rad"


def test_a_solve_cut_short_says_so(tmp_path: Path) -> None:
    done, result = plan(tmp_path, "--max-iter", "3")
    assert done.returncode != 0
    assert not result["solver"]["success"] and result["solver"]["status"] != "Solve_Succeeded"
    assert result["lap_time_s"] is None and result["unconverged_lap_time_s"] > 0
    assert "did not converge" in done.stderr


def test_cables_keep_every_tension_non_negative(tmp_path: Path) -> None:
    done, result = plan(tmp_path, "--cables")
    assert done.returncode == 0, done.stderr[-2000:]
    assert result["link_tension_n"]["min"] >= -1e-6
    assert result["link_tension_steps_n"]["at"] == "nodes"


def test_cables_at_every_step_bound_the_tensions_between_nodes(tmp_path: Path) -> None:
    """`--tension-at steps`: the bounds hold at every RK4 step's start, as the summary's
    `link_tension_steps_n` (recomputed from the nodes) says; the bound is binding (the
    tension reaches it), so a constraint left out would show."""
    done, result = plan(tmp_path, "--cables", "--max-tension", "9", "--tension-at", "steps")
    assert done.returncode == 0, done.stderr[-2000:]
    steps = result["link_tension_steps_n"]
    assert steps["at"] == "steps"
    assert steps["min"] >= -1e-6 and steps["max"] <= 9.0 + 1e-6, steps
    assert steps["max"] > 9.0 - 1e-3, steps


@pytest.fixture(scope="module")
def flying(tmp_path_factory: pytest.TempPathFactory) -> dict:
    done, result = plan(tmp_path_factory.mktemp("flying"), "--lap", "flying")
    assert done.returncode == 0, done.stderr[-2000:]
    return result


def _rotation(q: list[float]) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_flying_lap_converges_and_repeats_its_first_node(flying: dict, solved: dict) -> None:
    assert flying["lap"] == "flying" and flying["model"] == "full" and solved["lap"] == "first"
    s = flying["solver"]
    assert s["success"] and s["status"] == "Solve_Succeeded" and s["max_violation"] < 1e-6, s
    assert 1.5 < flying["lap_time_s"] < 5.0
    first, last = flying["nodes"][0]["state"], flying["nodes"][-1]["state"]
    for key in ("position", "velocity"):
        np.testing.assert_allclose(last["payload"][key], first["payload"][key], rtol=0, atol=1e-6)
    for a, b in zip(first["links"], last["links"]):
        np.testing.assert_allclose(b["direction"], a["direction"], rtol=0, atol=1e-6)
        np.testing.assert_allclose(b["angular_velocity"], a["angular_velocity"], rtol=0, atol=1e-6)
    for a, b in zip(first["quads"], last["quads"]):
        ra, rb = _rotation(a["attitude"]), _rotation(b["attitude"])
        np.testing.assert_allclose(rb[:, 2], ra[:, 2], rtol=0, atol=1e-6)  # thrust axis
        np.testing.assert_allclose(rb, ra, rtol=0, atol=1e-6)  # the whole attitude
        np.testing.assert_allclose(b["angular_velocity"], a["angular_velocity"], rtol=0, atol=1e-6)
        assert abs(np.linalg.norm(a["attitude"]) - 1.0) < 1e-6


def test_flying_lap_starts_on_gate_one_moving_forward(flying: dict) -> None:
    import slung
    from slung_plan import ocp

    gate = ocp.track_of(slung.Dynamics("race1_circle"))["gates"][0]
    axes = np.array(gate["axes"])  # rows: passing direction x, y, z
    x0 = flying["nodes"][0]["state"]["payload"]
    local = axes @ (np.array(x0["position"]) - np.array(gate["centre"]))
    assert abs(local[0]) < 1e-6 and np.all(np.abs(local[1:]) <= np.array(gate["half_size"]) + 1e-6)
    assert axes[0] @ np.array(x0["velocity"]) > 0.0
    assert len(flying["phase_times_s"]) == len(ocp.track_of(slung.Dynamics("race1_circle"))["gates"])


def test_flying_lap_replays_in_slung_sim(flying: dict, tmp_path: Path) -> None:
    worst_pos, worst_ang = replay_worst(flying["nodes"], tmp_path)
    assert worst_pos < 1e-3, f"payload position off by {worst_pos} m"
    assert worst_ang < 1e-3, f"a direction or attitude off by {worst_ang} rad"


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--model", "pointmass", "--cables"], "only with --model full"),
        (["--max-turn-rate", "11.3"], "only with --model pointmass"),
        (["--model", "pointmass", "--max-turn-rate", "-1"], "must be finite and > 0"),
        (["--thrust-scale", "0.9"], "only with --model pointmass"),
        (["--model", "pointmass", "--thrust-scale", "1.5"], "must be in (0, 1]"),
        (["--model", "pointmass", "--tension-at", "steps"], "only with --model full"),
        (["--lap", "second"], "invalid choice"),
        (["--model", "rigid"], "invalid choice"),
    ],
)
def test_bad_options_are_refused(extra: list[str], message: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "slung_plan", *SHORT, *extra], cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert done.returncode != 0 and message in done.stderr, done.stderr[-2000:]


def test_pointmass_file_without_the_lap_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "pm.json"
    path.write_text(json.dumps({"laps": {"first": {}}}))
    args = [a for a in SHORT if a != "--no-pointmass"]
    done = subprocess.run(
        [sys.executable, "-m", "slung_plan", *args, "--lap", "flying", "--pointmass", str(path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode != 0 and "has no `flying` lap" in done.stderr, done.stderr[-2000:]


def test_the_default_warm_start_is_the_point_mass_on_this_solver(tmp_path: Path) -> None:
    """Without `--pointmass` or `--no-pointmass` the warm start is solved first by
    `slung_plan.pointmass` (no torch, no hand-written solver), and the full lap converges."""
    args = [a for a in SHORT if a != "--no-pointmass"] + ["--json", str(tmp_path / "plan.json")]
    code = (
        "import sys; from slung_plan import cli; rc = cli.main(sys.argv[1:]); "
        "assert 'torch' not in sys.modules and 'slung_train' not in sys.modules, 'imported the old solver'; "
        "sys.exit(rc)"
    )
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads((tmp_path / "plan.json").read_text())
    assert result["solver"]["success"] and 1.5 < result["lap_time_s"] < 5.0


def test_clearance_keeps_the_quads_and_links_inside_the_openings(tmp_path: Path) -> None:
    """`--clearance 0.15`: the quad's crossings of the gates' planes near the gates are
    constrained (one a gate but the last, which it crosses after the first lap's finish);
    measured on the Rust model between the nodes, the quad crosses at least about 0.15 m inside
    the opening (the constraint takes the path between nodes as straight: 2.5 cm off at this
    coarse grid of 4 intervals a phase, 1 m chords) and
    the link pierces the plane inside it; the lap is no faster than the one without clearance
    that fixed the crossings."""
    done, result = plan(tmp_path, "--clearance", "0.15")
    assert done.returncode == 0, done.stderr[-2000:]
    c = result["clearance"]
    assert c["radius_m"] == 0.15 and c["quad_crossings"] >= 5, c
    assert c["quad_margin_min_m"] > 0.15 - 0.03, c
    assert c["link_margin_min_m"] > -0.01, c
    assert c["holds"] == (c["quad_margin_min_m"] >= 0 and c["link_margin_min_m"] >= 0), c
    assert result["lap_time_s"] >= c["reference_lap_time_s"] - 1e-6
