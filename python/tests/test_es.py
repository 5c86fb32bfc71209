"""`slung_train.es`: evolution strategies on an exported policy's weights, on the PPO race3
policy shipped before the ES stage (short flights, small populations)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import REPO, SLUNG_MISSING

slung = pytest.importorskip("slung", reason=SLUNG_MISSING)
pytest.importorskip("onnx")

from slung_train import es  # noqa: E402
from slung_train.policy import OnnxPolicy  # noqa: E402

# The PPO race3 policy shipped before the ES stage (72 observations), with the critic of
# the critic run race3an-03 (scripts/train-policies.sh race3) fitted to it.
RACE3 = str(REPO / "policies" / "checkpoints" / "race3n-b_31900.onnx")


def _task_file(tmp_path, spec: str) -> str:
    path = tmp_path / "task.toml"
    path.write_text(spec)
    return str(path)


def test_population_rows_compute_the_policy_with_their_own_weights():
    pop = es.Population(RACE3)
    pol = OnnxPolicy(RACE3)
    obs = np.random.default_rng(0).normal(size=(3, 5, pop.obs_dim)).astype(np.float32)
    bumped = pop.theta0.copy()
    bumped[-1] += 0.5  # the last action entry's bias
    acts = pop.act(pop.members(np.stack([pop.theta0, bumped, pop.theta0])), obs)
    np.testing.assert_allclose(acts[0], pol(obs[0]), atol=1e-5)
    np.testing.assert_allclose(acts[2], pol(obs[2]), atol=1e-5)
    diff = acts[1] - pol(obs[1])
    np.testing.assert_allclose(diff[:, -1], 0.5, atol=1e-5)
    np.testing.assert_allclose(diff[:, :-1], 0.0, atol=1e-5)


def test_identical_members_fly_identical_flights_and_a_perturbed_one_does_not(tmp_path):
    """Every member flies each start in its own env, from the start's exact snapshot: members
    with the same weights fly bit for bit the same; the unperturbed one flies the policy's
    own flight."""
    pop = es.Population(RACE3)
    task = _task_file(tmp_path, pop.task_spec)
    starts_env = slung.VecEnv(task, num_envs=2, seed=5, threads=1, mode="eval", auto_reset=False)
    starts = [starts_env.snapshot(j) for j in range(2)]
    env = slung.VecEnv(task, num_envs=3 * 2, seed=0, threads=1, mode="eval", auto_reset=False)
    rng = np.random.default_rng(1)
    other = pop.theta0 + 0.05 * pop.scale * rng.standard_normal(pop.theta0.size).astype(np.float32)
    f = es.fly(pop, np.stack([pop.theta0, other, pop.theta0]), env, starts, 1.0)
    np.testing.assert_array_equal(f["return"][0], f["return"][2])
    assert not np.array_equal(f["return"][0], f["return"][1])
    # The policy alone, stepped here, from the first start.
    pol = OnnxPolicy(RACE3)
    plain = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    plain.restore(0, starts[0])
    ret = 0.0
    for _ in range(50):
        plain.step(pol(plain.observations()).astype(np.float32))
        ret += float(plain.rewards()[0])
    assert f["return"][0, 0] == pytest.approx(ret, rel=1e-4)
    assert not f["crashed"].any()
    np.testing.assert_array_equal(f["gates"][0], f["gates"][2])


def test_scores_and_ranks():
    cfg = es.EsConfig(seconds=7.0, crash_cost=2.0, objective="first-lap")
    flights = {
        "return": np.zeros((3, 2)),
        "crashed": np.array([[False, False], [True, False], [False, False]]),
        "first_lap": np.array([[6.0, 6.2], [np.nan, 6.0], [5.9, 5.9]]),
    }
    # A crash before the lap scores the flight's whole length plus the crash cost.
    np.testing.assert_allclose(es.scores(cfg, flights), [-6.1, -(9.0 + 6.0) / 2, -5.9])
    ret = es.EsConfig(crash_cost=50.0)
    flights["return"] = np.array([[80.0, 90.0], [100.0, 100.0], [70.0, 70.0]])
    np.testing.assert_allclose(es.scores(ret, flights), [85.0, 75.0, 70.0])
    # A lap slower than the target (or none) costs the lap weight per second over it.
    hinge = es.EsConfig(seconds=7.0, crash_cost=50.0, lap_target=6.0, lap_weight=100.0)
    np.testing.assert_allclose(es.scores(hinge, flights), [85.0 - 10.0, 75.0 - 50.0, 70.0])
    # Likewise a flying lap slower than its target (or none), with its own weight.
    flights["flying_lap"] = np.array([[6.5, np.nan], [6.0, 6.0], [6.1, 6.3]])
    flying = es.EsConfig(seconds=7.0, crash_cost=50.0, flying_target=6.2, flying_weight=10.0)
    np.testing.assert_allclose(es.scores(flying, flights), [85.0 - (3.0 + 8.0) / 2, 75.0, 70.0 - 0.5])
    both = es.EsConfig(
        seconds=7.0, crash_cost=50.0, lap_target=6.0, lap_weight=100.0, flying_target=6.2, flying_weight=10.0
    )
    np.testing.assert_allclose(es.scores(both, flights), [85.0 - 10.0 - 5.5, 75.0 - 50.0, 70.0 - 0.5])
    r = es.centred_ranks(np.array([3.0, -1.0, 7.0, 0.0]))
    np.testing.assert_allclose(r, [1 / 6, -0.5, 0.5, -1 / 6])


def test_a_flight_past_the_first_gate_twice_reports_its_flying_lap(tmp_path):
    """The flights report each one's latest flying lap (first gate to first gate): NaN in a
    flight too short for one, and in a longer one the time between the two passages, which
    the snapshot's own clock brackets."""
    pop = es.Population(RACE3)
    task = _task_file(tmp_path, pop.task_spec)
    starts = [slung.VecEnv(task, num_envs=1, seed=5, threads=1, mode="eval", auto_reset=False).snapshot(0)]
    env = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    short = es.fly(pop, pop.theta0[None], env, starts, 3.0)
    assert np.isnan(short["flying_lap"][0, 0])
    long = es.fly(pop, pop.theta0[None], env, starts, 10.0)
    snap = env.snapshot(0)
    assert snap.flying_laps == 1 and not long["crashed"][0, 0]
    assert long["flying_lap"][0, 0] == snap.last_flying_lap
    # race3's flying lap is about 6.5 s; it ended before the flight did.
    assert 5.5 < snap.last_flying_lap < min(7.5, snap.time)


def test_settings_are_checked():
    for bad in (
        dict(population=3),
        dict(population=0),
        dict(starts=0),
        dict(sigma=0.0),
        dict(lr=float("nan")),
        dict(crash_cost=-1.0),
        dict(lap_weight=-1.0),
        dict(lap_target=float("inf")),
        dict(flying_weight=-1.0),
        dict(flying_target=float("nan")),
        dict(objective="lap"),
        dict(openings="none"),
        dict(layers="first"),
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            es.EsConfig(**bad).validate()


def test_last_layer_mask_leaves_the_hidden_layers_alone():
    pop = es.Population(RACE3)
    m = pop.mask("last")
    w, b = pop.layers[-1]
    assert m.sum() == w.size + b.size and m[-1] == 1 and m[0] == 0


def test_a_run_resumes_where_it_stopped_and_exports_what_it_flies(tmp_path, capsys):
    common = [
        "--population",
        "4",
        "--starts",
        "2",
        "--seconds",
        "0.6",
        "--sigma",
        "0.02",
        "--lr",
        "0.01",
        "--export-every",
        "3",
    ]
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    es.main([RACE3, "--out", str(straight), "--generations", "3", *common])
    es.main([RACE3, "--out", str(resumed), "--generations", "2", *common])
    assert "resuming" not in capsys.readouterr().out
    es.main([RACE3, "--out", str(resumed), "--generations", "3", *common])
    assert "resuming" in capsys.readouterr().out
    a, b = np.load(straight / "state.npz"), np.load(resumed / "state.npz")
    np.testing.assert_array_equal(a["z"], b["z"])
    assert int(a["generation"]) == 3 and np.abs(a["z"]).max() > 0
    logs = [json.loads(line) for line in (resumed / "log.jsonl").read_text().splitlines()]
    assert [g["generation"] for g in logs] == [1, 2, 3]
    # The exported policy is the run's weights, read back exactly.
    pop = es.Population(RACE3)
    exported = es.Population(str(straight / "es_3.onnx"))
    np.testing.assert_allclose(exported.theta0, pop.theta0 + pop.scale * a["z"].astype(np.float32), atol=1e-6)
    np.testing.assert_array_equal(exported.mean, pop.mean)
    # `scan` evaluates a run's exported policies as they are.
    from conftest import slung_bin
    from slung_train import scan

    if not slung_bin().is_file():
        pytest.skip(f"no slung binary at {slung_bin()}")
    results = scan.main([str(straight), "--every", "3", "--episodes", "1", "--slung", str(slung_bin()), "--best"])
    assert [it for it, _ in results] == [3] and results[0][1]["episodes"] == 1
    assert results[0][1]["policy"].endswith("es_3.onnx")
    assert f"best: {straight / 'es_3.onnx'}" in capsys.readouterr().out


def test_threads_change_nothing_but_the_wall_time(tmp_path):
    """Two threads (the flights' env and the population's actions split in two groups) give the
    same scores, state and exported weights as one, bit for bit."""
    common = [
        "--population",
        "6",
        "--starts",
        "3",
        "--seconds",
        "0.6",
        "--sigma",
        "0.02",
        "--lr",
        "0.01",
        "--export-every",
        "2",
    ]
    one, two = tmp_path / "one", tmp_path / "two"
    es.main([RACE3, "--out", str(one), "--generations", "2", *common])
    es.main([RACE3, "--out", str(two), "--generations", "2", "--threads", "2", *common])
    a, b = np.load(one / "state.npz"), np.load(two / "state.npz")
    np.testing.assert_array_equal(a["z"], b["z"])
    assert np.abs(a["z"]).max() > 0

    def scores(d):
        return [
            {k: v for k, v in json.loads(line).items() if k != "wall_s"}
            for line in (d / "log.jsonl").read_text().splitlines()
        ]

    assert scores(one) == scores(two)
    np.testing.assert_array_equal(
        es.Population(str(one / "es_2.onnx")).theta0, es.Population(str(two / "es_2.onnx")).theta0
    )
    pop = es.Population(RACE3)
    theta = np.stack([pop.theta0, pop.theta0 * 1.01, pop.theta0 * 0.99])
    obs = np.random.default_rng(0).normal(size=(3, 4, pop.obs_dim)).astype(np.float32)
    np.testing.assert_array_equal(pop.act(pop.members(theta, 3), obs), pop.act(pop.members(theta), obs))


def test_a_policy_for_another_task_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="obs 72"):
        es.main([RACE3, "--out", str(tmp_path / "x"), "--generations", "1", "--task", "race1"])


def test_a_bad_task_override_is_refused_by_name(tmp_path):
    with pytest.raises(SystemExit, match="train_gate_margin_m"):
        es.main(
            [RACE3, "--out", str(tmp_path / "x"), "--generations", "1", "--set", "task.race.train_gate_margin_m=-1"]
        )


def test_a_task_override_changes_the_flights(tmp_path):
    """`--set task.race.train_gate_margin_m=0.7` with `--openings train`: the first gate is a wall."""
    common = ["--population", "2", "--starts", "1", "--seconds", "1.0", "--export-every", "1", "--openings", "train"]
    es.main([RACE3, "--out", str(tmp_path / "a"), "--generations", "1", *common])
    es.main(
        [
            RACE3,
            "--out",
            str(tmp_path / "b"),
            "--generations",
            "1",
            *common,
            "--set",
            "task.race.train_gate_margin_m=0.7",
        ]
    )
    rows = [json.loads((tmp_path / d / "log.jsonl").read_text()) for d in ("a", "b")]
    assert rows[0]["centre_crashes"] == 0 and rows[0]["centre_gates_mean"] >= 1
    assert rows[1]["centre_crashes"] == 1 and rows[1]["centre_gates_mean"] == 0
    assert json.loads((tmp_path / "b" / "config.json").read_text())["overrides"] == [
        "task.race.train_gate_margin_m=0.7"
    ]


def test_train_openings_make_a_near_miss_a_crash(tmp_path):
    """With `openings = "train"` the flights fly as training episodes, against openings shrunk by
    the task's margin: a margin wider than half the opening turns the first gate into a wall."""
    pop = es.Population(RACE3)
    spec = pop.task_spec.replace("train_gate_margin_m = 0.1", "train_gate_margin_m = 0.7")
    assert spec != pop.task_spec
    task = _task_file(tmp_path, spec)
    starts_env = slung.VecEnv(task, num_envs=2, seed=5, threads=1, mode="eval", auto_reset=False)
    env = slung.VecEnv(task, num_envs=2, seed=0, threads=1, mode="eval", auto_reset=False)
    flights = {}
    for openings in ("eval", "train"):
        starts = [starts_env.snapshot(j).with_training(openings == "train") for j in range(2)]
        flights[openings] = es.fly(pop, pop.theta0[None], env, starts, 1.0)
    assert not flights["eval"]["crashed"].any() and (flights["eval"]["gates"] >= 1).all()
    assert flights["train"]["crashed"].all() and (flights["train"]["gates"] == 0).all()


def test_an_export_lost_to_a_kill_is_written_on_resume(tmp_path):
    """A kill between saving a generation's state and exporting its weights: the rerun
    exports them before going on (a recipe's candidates are those exports)."""
    common = ["--population", "2", "--starts", "1", "--seconds", "0.3", "--export-every", "2"]
    out = tmp_path / "run"
    es.main([RACE3, "--out", str(out), "--generations", "2", *common])
    first = es.Population(str(out / "es_2.onnx")).theta0
    (out / "es_2.onnx").unlink()
    es.main([RACE3, "--out", str(out), "--generations", "2", *common])
    np.testing.assert_array_equal(es.Population(str(out / "es_2.onnx")).theta0, first)


def test_resuming_from_another_starting_policy_is_refused(tmp_path):
    common = ["--population", "2", "--starts", "1", "--seconds", "0.3", "--export-every", "1"]
    out = tmp_path / "run"
    es.main([RACE3, "--out", str(out), "--generations", "1", *common])
    with pytest.raises(SystemExit, match="another starting policy"):
        es.main([str(out / "es_1.onnx"), "--out", str(out), "--generations", "2", *common])
