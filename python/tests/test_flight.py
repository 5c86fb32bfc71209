"""`python -m slung_train.flight`: gate passages and thrust use, read off a shipped race policy."""

from __future__ import annotations

import json

import pytest

from conftest import REPO, SLUNG_MISSING

pytest.importorskip("slung", reason=SLUNG_MISSING)
pytest.importorskip("onnx")

from slung_train import flight  # noqa: E402


def test_race1_passes_inside_the_openings_with_one_aligned_thrust(tmp_path, capsys):
    out = tmp_path / "flight.json"
    assert (
        flight.main([str(REPO / "policies" / "race1.onnx"), "--episodes", "2", "--seconds", "3", "--json", str(out)])
        == 0
    )
    r = json.loads(out.read_text())
    assert r["system"] == "race1" and r["episodes"] == 2
    # The shipped race1 passes gates 0 and 1 within 3 s (first lap 7.4 s), inside the openings.
    assert {"0", "1"} <= set(r["passages"])
    times = [r["passages"][k]["time_s"] for k in sorted(r["passages"], key=int)]
    assert times == sorted(times) and 0.5 < times[0] < 2.0
    for g in r["passages"].values():
        assert g["count"] == 2
        assert g["offset_abs_m"] <= 0.75 and g["speed_mps"] > 1.0
    # One quad: its thrust is the system's, so the alignment is 1.
    assert r["thrust_alignment"] == pytest.approx(1.0, abs=1e-4)
    # The rotation matrix comes as f32 in the observation, so |b3| = 1 to about 1e-7.
    assert 0.0 < r["net_thrust_to_weight"] <= r["max_thrust_to_weight"] * (1 + 1e-6)
    assert r["max_thrust_to_weight"] == pytest.approx(2.70, abs=0.01)
    assert len(r["thrust_fraction"]) == 1 and 0.0 <= r["thrust_at_max"][0] <= 1.0
    assert "thrust alignment" in capsys.readouterr().out


def test_race3_thrusts_partly_cancel(tmp_path):
    r = flight.fly(str(REPO / "policies" / "race3.onnx"), None, 1, 0, 1.0)
    assert len(r["thrust_fraction"]) == 3
    assert 0.5 < r["thrust_alignment"] < 1.0
    assert r["max_thrust_to_weight"] == pytest.approx(3.68, abs=0.01)


def test_refuses_a_missing_policy_and_bad_episodes(capsys):
    with pytest.raises(SystemExit):
        flight.main(["no/such.onnx"])
    assert "not found" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        flight.main([str(REPO / "policies" / "race1.onnx"), "--episodes", "0"])
    assert "--episodes" in capsys.readouterr().err


def test_refuses_a_hover_policy():
    with pytest.raises(ValueError, match="race layout"):
        flight.fly(str(REPO / "policies" / "hover1.onnx"), None, 1, 0, 0.1)
