"""The `slung` extension module: zero-copy buffers, argument checking, invalid actions."""

from __future__ import annotations

import gc
from typing import Any

import numpy as np
import pytest

from conftest import REPO, SLUNG_MISSING

slung = pytest.importorskip("slung", reason=SLUNG_MISSING)

N = 6


def make_env(**kw) -> Any:  # a slung.VecEnv (slung is imported by importorskip)
    kw.setdefault("num_envs", N)
    kw.setdefault("seed", 3)
    kw.setdefault("threads", 1)
    return slung.VecEnv(kw.pop("task", "hover1"), **kw)


def hover_actions(env, value: float = -0.25) -> np.ndarray:
    """Near-hover actions: no body rates, thrust a bit below half."""
    a = np.zeros((env.num_envs, env.num_actions), np.float32)
    a[:, 3::4] = value
    return a


def test_module_metadata():
    assert isinstance(slung.__version__, str) and slung.__version__.count(".") == 2
    env = make_env()
    assert (env.num_envs, env.num_obs, env.num_actions) == (N, 18, 4)
    assert env.max_episode_length > 0 and env.control_dt > 0
    assert env.task_name == "hover1"
    assert 'name = "hover1"' in env.task_spec
    assert env.mode == "train" and env.auto_reset
    assert "hover1" in repr(env)
    env3 = make_env(task="hover3", num_envs=2)
    assert (env3.num_obs, env3.num_actions) == (48, 12)


# -- (b) zero-copy -------------------------------------------------------------------------


def test_views_are_zero_copy_and_updated_in_place():
    env = make_env()
    obs = env.observations()
    rew, term, trunc, lens = env.rewards(), env.terminated(), env.truncated(), env.episode_lengths()
    assert obs.shape == (N, 18) and obs.dtype == np.float32 and obs.flags.c_contiguous
    assert rew.shape == (N,) and rew.dtype == np.float32
    assert term.dtype == np.uint8 and trunc.dtype == np.uint8 and lens.dtype == np.uint32
    before = obs.copy()
    env.step(hover_actions(env))
    # The old view shows the new observations without re-fetching.
    assert not np.array_equal(obs, before)
    np.testing.assert_array_equal(obs, env.observations())
    assert np.all(lens == 1)
    for old, new in (
        (obs, env.observations()),
        (rew, env.rewards()),
        (term, env.terminated()),
        (trunc, env.truncated()),
        (lens, env.episode_lengths()),
    ):
        assert np.shares_memory(old, new)
        assert old.ctypes.data == new.ctypes.data
        assert old.base is env  # the env owns the memory


def test_views_are_read_only():
    env = make_env()
    for view in (env.observations(), env.rewards(), env.terminated(), env.truncated(), env.episode_lengths()):
        assert not view.flags.writeable
        with pytest.raises(ValueError):
            view[0] = 1


def test_views_keep_the_env_alive():
    env = make_env()
    obs = env.observations()
    expected = obs.copy()
    del env
    gc.collect()
    np.testing.assert_array_equal(obs, expected)  # still valid memory


def test_torch_from_numpy_shares_memory():
    torch = pytest.importorskip("torch")
    env = make_env()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        t = torch.from_numpy(env.observations())
    env.step(hover_actions(env))
    np.testing.assert_array_equal(t.numpy(), env.observations())
    assert t.data_ptr() == env.observations().ctypes.data


def test_reset_returns_the_observation_view():
    env = make_env()
    env.step(hover_actions(env))
    obs = env.reset()
    assert np.shares_memory(obs, env.observations())
    assert np.all(env.episode_lengths() == 0)


# -- (c) bad actions -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "actions, error, words",
    [
        ([[0.0] * 4] * N, TypeError, "numpy.ndarray"),
        (np.zeros((N, 4)), TypeError, "float32"),
        (np.zeros((N, 4), np.float16), TypeError, "float32"),
        (np.zeros((N, 4), np.int32), TypeError, "float32"),
        (np.zeros((N - 1, 4), np.float32), ValueError, "shape"),
        (np.zeros((N, 5), np.float32), ValueError, "shape"),
        (np.zeros(N * 4, np.float32), ValueError, "shape"),
        (np.zeros((N, 4, 1), np.float32), ValueError, "shape"),
        (None, TypeError, "numpy.ndarray"),
    ],
)
def test_bad_actions_raise(actions, error, words):
    env = make_env()
    with pytest.raises(error, match=words):
        env.step(actions)
    env.step(hover_actions(env))  # still usable


def test_torch_tensor_is_not_an_ndarray():
    torch = pytest.importorskip("torch")
    env = make_env()
    with pytest.raises(TypeError, match="Tensor"):
        env.step(torch.zeros(N, 4))


def test_non_contiguous_actions_are_copied():
    a, b = make_env(), make_env()
    wide = np.zeros((N, 8), np.float32)
    wide[:, 0::2] = hover_actions(a)
    strided = wide[:, 0::2]
    assert not strided.flags.c_contiguous
    for _ in range(3):
        a.step(np.ascontiguousarray(strided))
        b.step(strided)
    np.testing.assert_array_equal(a.observations(), b.observations())
    fortran = np.asfortranarray(hover_actions(a))
    a.step(np.ascontiguousarray(fortran))
    b.step(fortran)
    np.testing.assert_array_equal(a.observations(), b.observations())


def test_nan_and_inf_actions_terminate_only_their_envs():
    bad, ref = make_env(), make_env()
    actions = hover_actions(bad)
    poisoned = actions.copy()
    poisoned[1, 0] = np.nan
    poisoned[4, 3] = np.inf
    bad.take_log()
    bad.step(poisoned)
    ref.step(actions)
    term = bad.terminated().copy()
    assert term[1] == 1 and term[4] == 1
    ok = [i for i in range(N) if i not in (1, 4)]
    np.testing.assert_array_equal(term[ok], ref.terminated()[ok])
    np.testing.assert_array_equal(bad.observations()[ok], ref.observations()[ok])
    np.testing.assert_array_equal(bad.rewards()[ok], ref.rewards()[ok])
    assert np.all(np.isfinite(bad.observations()))
    assert bad.take_log()["env/invalid_actions"] == 2.0


def test_set_episode_lengths_checks_its_argument():
    env = make_env()
    env.set_episode_lengths(np.arange(N, dtype=np.int64))
    np.testing.assert_array_equal(env.episode_lengths(), np.arange(N))
    env.set_episode_lengths(np.full(N, 7, np.uint32))
    assert np.all(env.episode_lengths() == 7)
    # Beyond the limit: clamped to the last step.
    env.set_episode_lengths(np.full(N, 10**9))
    assert np.all(env.episode_lengths() == env.max_episode_length - 1)
    with pytest.raises(ValueError, match="shape"):
        env.set_episode_lengths(np.zeros(N + 1, np.int64))
    with pytest.raises(TypeError, match="integer"):
        env.set_episode_lengths(np.zeros(N, np.float32))
    with pytest.raises(TypeError):
        env.set_episode_lengths([0] * N)
    with pytest.raises(ValueError, match="out of range"):
        env.set_episode_lengths(np.full(N, -1, np.int64))


def test_steps_taken_drives_the_curriculum_and_checks_its_argument():
    # The built-in race1's curriculum: level = 0 + steps_taken / 20000, capped at 1.
    env = make_env(task="race1")
    assert env.steps_taken == 0 and env.take_log()["train/curriculum_level"] == 0.0
    for _ in range(3):
        env.step(hover_actions(env))
    assert env.steps_taken == 3  # one per step() call (each env's count, not a sum over the envs)
    env.steps_taken = 5000
    assert env.take_log()["train/curriculum_level"] == pytest.approx(0.25)
    env.steps_taken = 10**9
    assert env.take_log()["train/curriculum_level"] == 1.0
    for bad, words in [(-1, ">= 0"), (1.5, "integer"), ("7", "integer")]:
        with pytest.raises(ValueError, match=words):
            env.steps_taken = bad
    assert env.steps_taken == 10**9  # a refused value changes nothing


def test_take_log_is_a_dict_of_floats():
    env = make_env()
    for _ in range(5):
        env.step(hover_actions(env))
    log = env.take_log()
    assert isinstance(log, dict) and log
    assert all(isinstance(k, str) and isinstance(v, float) for k, v in log.items())
    assert log["env/steps"] == 5 * N
    assert env.take_log()["env/steps"] == 0.0  # cleared


def test_constructor_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        slung.VecEnv("no_such_task")
    with pytest.raises(FileNotFoundError):
        slung.VecEnv(str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="mode"):
        slung.VecEnv("hover1", mode="test")
    with pytest.raises(ValueError, match="num_envs"):
        slung.VecEnv("hover1", num_envs=0)
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 3\n")
    with pytest.raises(ValueError):
        slung.VecEnv(str(bad))


def test_task_spec_round_trips_through_a_file(tmp_path):
    env = make_env()
    path = tmp_path / "task.toml"
    path.write_text(env.task_spec)
    again = slung.VecEnv(str(path), num_envs=N, seed=3, threads=1)
    assert again.task_spec == env.task_spec
    for _ in range(3):
        env.step(hover_actions(env))
        again.step(hover_actions(again))
    np.testing.assert_array_equal(env.observations(), again.observations())


def test_results_do_not_depend_on_threads():
    a, b = make_env(num_envs=37, threads=1), make_env(num_envs=37, threads=2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        acts = rng.uniform(-1, 1, size=(37, 4)).astype(np.float32)
        a.step(acts)
        b.step(acts)
    np.testing.assert_array_equal(a.observations(), b.observations())
    np.testing.assert_array_equal(a.rewards(), b.rewards())


def test_eval_mode_and_no_auto_reset():
    env = make_env(mode="eval", auto_reset=False)
    assert env.mode == "eval" and not env.auto_reset
    env.set_episode_lengths(np.full(N, env.max_episode_length - 1))
    env.step(hover_actions(env))
    assert np.all((env.truncated() | env.terminated()) == 1)
    frozen = env.observations().copy()
    env.step(hover_actions(env))
    np.testing.assert_array_equal(env.observations(), frozen)  # finished envs stay frozen
    assert np.all(env.rewards() == 0)


def test_system_figures_come_from_the_model():
    """Masses and thrust limit as in reference.md §2: m0 0.5 kg, m_i 0.752 kg, 4 × 8.299 N."""
    env = slung.VecEnv("race3", num_envs=1, threads=1)
    assert env.total_mass_kg == pytest.approx(0.5 + 3 * 0.752)
    assert env.max_quad_thrust_n == pytest.approx(4 * 8.299)
    assert env.gravity_mps2 == pytest.approx(9.81)
    assert slung.VecEnv("hover1", num_envs=1, threads=1).total_mass_kg == pytest.approx(1.252)


def test_snapshots_restore_an_env_exactly():
    """A restored snapshot steps on exactly as the original env, also in another VecEnv."""
    a = slung.VecEnv("race3", num_envs=2, seed=4, threads=1, mode="eval", auto_reset=False)
    b = slung.VecEnv("race3", num_envs=3, seed=9, threads=1, mode="eval", auto_reset=False)
    rng = np.random.default_rng(0)
    act = lambda n, row: np.repeat(row[None], n, axis=0).astype(np.float32)  # noqa: E731
    for _ in range(10):
        a.step(act(2, rng.uniform(-0.2, 0.2, a.num_actions)))
    snap = a.snapshot(0)
    assert (snap.task, snap.steps, snap.next_gate, snap.laps) == ("race3", 10, 0, 0)
    assert snap.time == pytest.approx(10 * a.control_dt)
    assert snap.state.shape == (13 + 13 * 3,) and np.isnan(snap.first_lap_time)
    b.restore([0, 2], snap)
    a.restore(1, snap)
    for _ in range(30):
        row = rng.uniform(-0.3, 0.3, a.num_actions)
        a.step(act(2, row))
        b.step(act(3, row))
        np.testing.assert_array_equal(a.observations()[0], b.observations()[0])
        np.testing.assert_array_equal(a.observations()[1], b.observations()[2])
        np.testing.assert_array_equal(a.rewards()[0], b.rewards()[2])
    assert not np.array_equal(a.observations()[0], b.observations()[1])
    np.testing.assert_array_equal(a.snapshot(0).state, b.snapshot(2).state)
    assert a.snapshot(0).episode_return == b.snapshot(0).episode_return != snap.episode_return


def test_previous_action_term_through_the_bindings(tmp_path):
    """`[observation] previous_action`: 12 more observations for race3, zeros after a reset, then
    the last step's action clipped to [-1, 1]; `Snapshot.previous_action` shows it and a restore
    into a fresh env brings it back into the observation."""
    text = (REPO / "crates/tasks/configs/race3.toml").read_text() + "\n[observation]\nprevious_action = true\n"
    path = tmp_path / "race3_prev.toml"
    path.write_text(text)
    a = slung.VecEnv(str(path), num_envs=2, seed=1, threads=1, mode="eval", auto_reset=False)
    b = slung.VecEnv(str(path), num_envs=1, seed=2, threads=1, mode="eval", auto_reset=False)
    assert a.num_obs == 60 + 12
    np.testing.assert_array_equal(a.observations()[:, 60:], 0.0)
    action = np.tile(np.linspace(-1.6, 1.6, 12, dtype=np.float32), (2, 1))
    a.step(action)
    clipped = np.clip(action[0], -1, 1)
    np.testing.assert_array_equal(a.observations()[1, 60:], clipped)
    snap = a.snapshot(1)
    np.testing.assert_array_equal(snap.previous_action, clipped)
    b.restore(0, snap)
    np.testing.assert_array_equal(b.observations()[0], a.observations()[1])
    assert slung.VecEnv("race3", num_envs=1, threads=1).snapshot(0).previous_action.shape == (12,)


def test_snapshot_errors_name_the_problem():
    a = slung.VecEnv("race3", num_envs=2, seed=0, threads=1)
    h = slung.VecEnv("hover1", num_envs=2, seed=0, threads=1)
    with pytest.raises(IndexError, match="env index 2 out of range"):
        a.snapshot(2)
    snap = a.snapshot(0)
    with pytest.raises(IndexError, match="env index 7 out of range"):
        a.restore([0, 7], snap)
    with pytest.raises(TypeError, match="envs must be an int"):
        a.restore("0", snap)
    with pytest.raises(ValueError, match="state has 52 values, task `hover1` has 26"):
        h.restore(0, snap)


def test_snapshot_training_flag_selects_the_training_margin():
    """An eval snapshot marked as training flies against the shrunk openings of a task with a
    training gate margin: its progress, measured to the shrunk opening, differs from the eval's."""
    from conftest import REPO

    margin = str(REPO / "policies" / "recipes" / "race3" / "cont2.toml")
    ev = slung.VecEnv(margin, num_envs=1, seed=0, threads=1, mode="eval", auto_reset=False)
    snap = ev.snapshot(0)
    assert snap.training is False and snap.with_training(True).training is True
    assert snap.training is False  # a copy: the original is unchanged
    env = slung.VecEnv(margin, num_envs=2, seed=0, threads=1, mode="eval", auto_reset=False)
    env.restore(0, snap)
    env.restore(1, snap.with_training(True))
    assert env.snapshot(1).training and not env.snapshot(0).training
    env.step(np.zeros((2, env.num_actions), np.float32))
    r = env.rewards()
    assert r[0] != r[1]


def test_overrides_set_fields_of_the_task_and_bad_ones_are_named():
    """`overrides=["key.path=value"]` is `slung eval --set`: applied after loading (and after an
    `extends` chain), carried in the resolved task_spec; unknown keys, the other kind's fields
    and malformed overrides are refused by name."""
    env = slung.VecEnv("race1", num_envs=1, overrides=["sim.substeps=8", "task.race.train_gate_margin_m=0.05"])
    assert "substeps = 8" in env.task_spec and "train_gate_margin_m = 0.05" in env.task_spec
    assert "substeps = 4" in slung.VecEnv("race1", num_envs=1).task_spec
    with pytest.raises(ValueError, match="substepz"):
        slung.VecEnv("race1", num_envs=1, overrides=["sim.substepz=8"])
    with pytest.raises(ValueError, match="reward.attitude: means nothing for a race task"):
        slung.VecEnv("race1", num_envs=1, overrides=["reward.attitude=1.0"])
    with pytest.raises(ValueError, match="key.path=value"):
        slung.VecEnv("race1", num_envs=1, overrides=["nonsense"])
