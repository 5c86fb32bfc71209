"""`mppi` (experiments/tools: a sampling planner on the exact simulator) and `distill`
(fitting a policy to the planner's actions), on the PPO race3 policy (`race3n-b` 31900, shipped
before the ES stage)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path[:0] = [str(Path(__file__).resolve().parents[2] / "python" / "tests"),
                str(Path(__file__).resolve().parents[1] / "tools")]
from conftest import REPO, SLUNG_MISSING  # noqa: E402

slung = pytest.importorskip("slung", reason=SLUNG_MISSING)
pytest.importorskip("onnx")

import distill  # noqa: E402
import mppi  # noqa: E402
from slung_train.onnx_import import read_policy  # noqa: E402

# The PPO race3 policy shipped before the ES stage (72 observations), with the critic of
# the critic run race3an-03 (scripts/train-policies.sh race3) fitted to it.
RACE3 = str(REPO / "policies" / "checkpoints" / "race3n-b_31900.onnx")


def _task_file(tmp_path, policy: mppi.NumpyPolicy) -> str:
    path = tmp_path / "task.toml"
    path.write_text(policy.task_spec)
    return str(path)


def test_numpy_policy_is_the_onnx_graph():
    from onnx.reference import ReferenceEvaluator

    pol = mppi.NumpyPolicy(RACE3)
    obs = np.random.default_rng(0).normal(size=(5, pol.obs_dim)).astype(np.float32)
    sess = ReferenceEvaluator(RACE3)
    np.testing.assert_allclose(pol(obs), sess.run(None, {"obs": obs})[0], atol=1e-5)


def test_one_sample_flies_the_policy_itself(tmp_path):
    """With one sample (copy 0 carries no perturbation) the planner's actions are the policy's,
    so the planned flight is the policy's own flight from the same start."""
    pol = mppi.NumpyPolicy(RACE3)
    task = _task_file(tmp_path, pol)
    planner = mppi.Planner(pol, task, mppi.PlannerConfig(samples=1, horizon=5, tail=5))
    starts = slung.VecEnv(task, num_envs=2, seed=3, threads=1, mode="eval", auto_reset=False)
    start = starts.snapshot(1)
    data: list = []
    fig = mppi.plan_episode(planner, task, start, 0.6, data)
    assert fig["steps"] == 30 and not fig["crashed"] and fig["mean_gain"] == 0.0
    plain = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    plain.restore(0, start)
    for k, (obs, action, base, t, gate, nominal_crashed, flown) in enumerate(data):
        assert not nominal_crashed
        np.testing.assert_array_equal(flown, action)
        np.testing.assert_array_equal(obs, plain.observations()[0])
        np.testing.assert_array_equal(action, base)
        assert t == pytest.approx(k * 0.02) and gate == plain.snapshot(0).next_gate
        plain.step(pol(plain.observations()).astype(np.float32))
    assert plain.snapshot(0).time == pytest.approx(0.6)


def test_scores_rank_a_crash_below_the_policy(tmp_path):
    pol = mppi.NumpyPolicy(RACE3)
    task = _task_file(tmp_path, pol)
    cfg = mppi.PlannerConfig(samples=2, horizon=60, tail=5, crash_cost=100.0)
    planner = mppi.Planner(pol, task, cfg)
    start = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False).snapshot(0)
    delta = np.zeros((2, 60, pol.act_dim), np.float32)
    delta[1, :, 3::4] = -10.0  # every quad's thrust command to its minimum: the payload falls
    r = planner.scores(start, delta)
    assert r[0] > 0 and r[1] < r[0] - 100.0


def test_danger_average_replans_only_where_the_policy_alone_crashes(tmp_path, monkeypatch):
    """`danger_average` K: where the unperturbed sample crashes the plan is the mean of K
    updates (K × `iterations` scorings), elsewhere one; `nominal_crashed` says which."""
    pol = mppi.NumpyPolicy(RACE3)
    task = _task_file(tmp_path, pol)
    planner = mppi.Planner(pol, task, mppi.PlannerConfig(samples=4, horizon=5, tail=0, warm_start=0,
                                                         iterations=2, danger_average=3))
    start = slung.VecEnv(task, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    snap, obs = start.snapshot(0), start.observations()[0]
    calls = []
    real = planner.scores

    def scores(snap, delta, crashed_out=None, nominal_crashes=False):
        calls.append(1)
        r = real(snap, delta, crashed_out)
        if crashed_out is not None:
            crashed_out[0] = nominal_crashes
        return r

    monkeypatch.setattr(planner, "scores", scores)
    _, _, st = planner.act(snap, obs)
    assert len(calls) == 2 and not st["nominal_crashed"]
    calls.clear()
    monkeypatch.setattr(planner, "scores", lambda s, d, c=None: scores(s, d, c, nominal_crashes=True))
    _, _, st = planner.act(snap, obs)
    assert len(calls) == 6 and st["nominal_crashed"]
    with pytest.raises(ValueError, match="danger_average must be >= 1"):
        mppi.PlannerConfig(danger_average=0).validate()


def test_planner_settings_are_checked():
    with pytest.raises(ValueError, match="samples must be >= 1"):
        mppi.PlannerConfig(samples=0).validate()
    with pytest.raises(ValueError, match="iterations must be >= 1"):
        mppi.PlannerConfig(iterations=0).validate()
    with pytest.raises(ValueError, match="sigma must be finite and > 0"):
        mppi.PlannerConfig(sigma=float("nan")).validate()
    with pytest.raises(SystemExit):
        mppi.main([RACE3, "--policy-share", "1.5"])
    with pytest.raises(ValueError, match="antithetic must be 0 or 1"):
        mppi.PlannerConfig(antithetic=2).validate()
    with pytest.raises(ValueError, match="warm_start must be 0, 1 or 2"):
        mppi.PlannerConfig(warm_start=3).validate()


def test_warm_start_2_carries_only_the_flown_offset(tmp_path):
    """`warm_start` 2: after each step the plan is the flown action's offset from the policy's
    (clipped as the env clips), at every step of the horizon, whatever the planner planned;
    with `warm_start` 1 the step's own plan is carried, shifted, and the flown action is ignored."""
    pol = mppi.NumpyPolicy(RACE3)
    task = _task_file(tmp_path, pol)
    start = slung.VecEnv(task, num_envs=1, seed=3, threads=1, mode="eval", auto_reset=False)
    snap, obs = start.snapshot(0), start.observations()[0].copy()
    flown = np.linspace(-1.5, 1.5, 12).astype(np.float32)
    for warm in (1, 2):
        planner = mppi.Planner(pol, task, mppi.PlannerConfig(samples=4, horizon=6, tail=2, knot=3, warm_start=warm))
        action, base, _ = planner.act(snap, obs)
        carried = planner.plan.copy()
        planner.flown(flown, base)
        if warm == 2:
            np.testing.assert_allclose(planner.plan, np.broadcast_to(np.clip(flown, -1, 1) - base, (6, 12)))
        else:
            np.testing.assert_array_equal(planner.plan, carried)
            assert np.abs(carried[:-1]).max() > 0 and not carried[-1].any()


def test_antithetic_perturbations_come_in_opposite_pairs():
    """With `antithetic`, sample i and sample i + m are ±z (m = (samples - 1) // 2), so their
    plain mean is zero; sample 0 (the unperturbed mean) stays zero, and the odd one out is drawn."""
    cfg = mppi.PlannerConfig(samples=8, horizon=20, knot=5, sigma=0.3, antithetic=1)
    z = mppi._smooth_noise(np.random.default_rng(0), cfg, 4)
    m = 3
    assert z.shape == (8, 20, 4)
    assert np.all(z[0] == 0.0)
    np.testing.assert_array_equal(z[1 + m:1 + 2 * m], -z[1:1 + m])
    assert np.abs(z[1:1 + 2 * m].sum(axis=0)).max() < 1e-6
    assert np.abs(z[7]).max() > 0.0
    plain = mppi._smooth_noise(np.random.default_rng(0), mppi.PlannerConfig(samples=8, horizon=20, knot=5, sigma=0.3), 4)
    assert np.abs(plain[1:7].sum(axis=0)).max() > 1e-3


def test_planned_dataset_distils_into_a_policy(tmp_path, capsys):
    """A short planned flight writes a dataset; fitting the policy to it lowers the loss on it
    and writes an ONNX policy with the same normalizer and a resumable checkpoint."""
    data = tmp_path / "d.npz"
    out = mppi.main([RACE3, "--episodes", "2", "--seconds", "0.3", "--samples", "8", "--horizon", "10",
                     "--tail", "5", "--dataset", str(data), "--json", str(tmp_path / "f.json")])
    assert len(out["episodes"]) == 2 and out["crashes"] == 0
    with np.load(data) as d:
        assert d["obs"].shape == (30, 72) and d["action"].shape == (30, 12)
        assert list(np.unique(d["episode"])) == [0, 1] and not d["crashed"].any()
        assert d["nominal_crashed"].shape == (30,) and not d["nominal_crashed"].any()  # the policy hovers safely
        assert np.abs(d["action"] - d["policy_action"]).max() > 0  # the planner did change something
    assert json.loads((tmp_path / "f.json").read_text())["planner"]["samples"] == 8
    fig = distill.main([RACE3, str(data), "--out", str(tmp_path / "bc.onnx"), "--epochs", "40", "--val", "0",
                        "--lr", "1e-3", "--batch", "10"])
    assert fig["train_loss"] < 0.5 * fig["train_loss_initial"]
    a, b = read_policy(RACE3), read_policy(tmp_path / "bc.onnx")
    np.testing.assert_array_equal(a["mean"], b["mean"])
    np.testing.assert_allclose(a["std"], b["std"], rtol=1e-6)
    assert not np.array_equal(a["layers"][0][0], b["layers"][0][0])
    from slung_train.export import load_checkpoint

    actor, infos = load_checkpoint(tmp_path / "bc.pt")
    assert infos["distill"]["steps"] == 30 and "python -m distill" in infos["train_command"]


def test_danger_only_keeps_the_policy_where_its_own_flight_is_safe(tmp_path):
    """`--danger-only`: the target is the planned action where the unperturbed sample crashed,
    the policy's own elsewhere; a dataset without `nominal_crashed` is refused."""
    n = 6
    rng = np.random.default_rng(0)
    fields = dict(obs=rng.normal(size=(n, 72)).astype(np.float32), action=rng.normal(size=(n, 12)).astype(np.float32),
                  policy_action=rng.normal(size=(n, 12)).astype(np.float32), time=np.arange(n) * 0.02,
                  next_gate=np.zeros(n, np.int64), episode=np.zeros(n, np.int64), crashed=np.zeros(n, np.uint8))
    old = tmp_path / "old.npz"
    np.savez(old, **fields)
    with pytest.raises(ValueError, match="no nominal_crashed"):
        distill.load_datasets([str(old)], danger_only=True)
    new = tmp_path / "new.npz"
    danger = np.array([0, 1, 0, 0, 1, 0], np.uint8)
    np.savez(new, **fields, nominal_crashed=danger)
    got = distill.load_datasets([str(new)], danger_only=True)["action"]
    np.testing.assert_allclose(got[danger == 1], fields["action"][danger == 1], rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(got[danger == 0], fields["policy_action"][danger == 0])
    half = distill.load_datasets([str(new)], label_scale=0.5)["action"]
    np.testing.assert_allclose(half, 0.5 * (fields["action"] + fields["policy_action"]), rtol=1e-6)


def test_distill_refuses_what_is_not_a_dataset(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, obs=np.zeros((3, 72), np.float32), action=np.zeros((3, 12), np.float32))
    with pytest.raises(ValueError, match="not an mppi dataset"):
        distill.load_datasets([str(bad)])


def test_distill_into_a_fresh_network_keeps_the_normalizer(tmp_path):
    pol = mppi.NumpyPolicy(RACE3)
    rng = np.random.default_rng(1)
    obs = (pol.mean + pol.denom * rng.normal(size=(64, pol.obs_dim))).astype(np.float32)
    data = {"obs": obs, "action": np.clip(pol(obs), -1, 1), "episode": np.repeat(np.arange(4), 16)}
    actor, ckpt, fig = distill.fit(RACE3, data, epochs=3, lr=1e-3, batch=16, val=0.25, seed=0, hidden=[32, 16],
                                   log=lambda m: None)
    assert [m.out_features for m in actor.mlp if hasattr(m, "out_features")] == [32, 16, 12]
    np.testing.assert_array_equal(actor.obs_normalizer._mean.numpy()[0], pol.mean)
    assert fig["val_steps"] == 16 and fig["train_loss_initial"] > 0
    with pytest.raises(ValueError, match="hidden sizes"):
        distill.fit(RACE3, data, epochs=1, lr=1e-3, batch=16, val=0.0, seed=0, hidden=[0])


def test_previous_actions_are_the_flown_ones_of_the_step_before():
    """Zeros at each episode's first step, then the step before's flown action, clipped."""
    flown = np.array([[2.0, -0.5], [0.1, -3.0], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]], np.float32)
    data = {"action": flown + 1, "flown": flown, "episode": np.array([0, 0, 0, 1, 1])}
    want = np.array([[0, 0], [1, -0.5], [0.1, -1], [0, 0], [0.5, 0.6]], np.float32)
    np.testing.assert_array_equal(distill.previous_actions(data), want)
    del data["flown"]  # recorded before `flown_action`: the planned action was flown
    np.testing.assert_array_equal(distill.previous_actions(data)[1], [1, 0.5])


def test_planner_around_a_policy_on_a_task_that_observes_the_previous_action(tmp_path):
    """The planner's policy reads its own prefix of a task with extra observation terms; the
    dataset records the longer observation, whose tail is the action flown at the step before,
    and the flown actions. Distilled with `--previous-action`, the grown init computes exactly
    what the policy did (same initial loss as the policy on its own observations), and the
    written policy observes the term: its task builds an env with the longer observation."""
    pol = mppi.NumpyPolicy(RACE3)
    task = tmp_path / "task.toml"
    task.write_text(pol.task_spec + distill.PREVIOUS_ACTION_TOML)
    data = tmp_path / "d.npz"
    mppi.main([RACE3, "--task", str(task), "--episodes", "1", "--seconds", "0.2", "--samples", "4", "--horizon", "5",
               "--tail", "2", "--dataset", str(data)])
    with np.load(data) as d:
        obs, flown, planned, base = d["obs"], d["flown_action"], d["action"], d["policy_action"]
    assert obs.shape == (10, 84) and flown.shape == (10, 12)
    np.testing.assert_array_equal(flown, planned)
    np.testing.assert_array_equal(obs[0, 72:], 0.0)
    np.testing.assert_allclose(obs[1:, 72:], np.clip(flown[:-1], -1, 1), atol=1e-7)
    np.testing.assert_allclose(base, pol(obs[:, :72]), atol=1e-6)

    old = tmp_path / "old.npz"  # the same flight recorded without the term
    with np.load(data) as d:
        np.savez(old, **{k: d[k] for k in d.files if k not in ("obs", "flown_action")}, obs=obs[:, :72])
    mixed = distill.load_datasets([str(data), str(old)], append_previous_action_to=72)
    np.testing.assert_array_equal(mixed["obs"][:10], mixed["obs"][10:])
    with pytest.raises(ValueError, match="84 wide"):
        distill.load_datasets([str(old), str(data)])
    plain = {"obs": obs[:, :72], "action": planned, "flown": flown, "episode": np.zeros(10, int)}
    _, ckpt, fig = distill.fit(RACE3, plain, epochs=1, lr=1e-9, batch=10, val=0.0, seed=0, previous_action=True,
                               log=lambda m: None)
    want = float(((np.clip(pol(obs[:, :72]), -1, 1) - np.clip(planned, -1, 1)) ** 2).mean())
    assert fig["train_loss_initial"] == pytest.approx(want, rel=1e-5)
    assert ckpt["infos"]["slung"]["obs_dim"] == 84
    out = tmp_path / "pa.onnx"
    distill.main([RACE3, str(data), "--out", str(out), "--epochs", "2", "--val", "0", "--previous-action"])
    grown = mppi.NumpyPolicy(str(out))
    assert grown.obs_dim == 84 and "previous_action = true" in grown.task_spec
    env = slung.VecEnv(str(task), num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    assert env.num_obs == 84
    with pytest.raises(SystemExit):
        distill.main([RACE3, str(data), "--out", str(out), "--previous-action", "--critic", "x.pt"])
    with pytest.raises(SystemExit):
        distill.main([RACE3, str(data), "--out", str(out), "--previous-action-noise", "0.1"])
    with pytest.raises(ValueError, match="noise must be finite"):
        distill.fit(RACE3, plain, epochs=1, lr=1e-3, batch=10, val=0.0, seed=0, previous_action=True,
                    previous_action_noise=float("nan"), log=lambda m: None)
    # With noise on the previous action the fit still starts from the policy itself.
    _, _, fig = distill.fit(RACE3, plain, epochs=1, lr=1e-9, batch=10, val=0.0, seed=0, previous_action=True,
                            previous_action_noise=0.3, log=lambda m: None)
    assert fig["train_loss_initial"] == pytest.approx(want, rel=1e-5)
