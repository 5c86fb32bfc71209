"""(a) `SlungVecEnv` honours rsl-rl-lib 5.5.1's `VecEnv` contract."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from conftest import SLUNG_MISSING

pytest.importorskip("slung", reason=SLUNG_MISSING)
torch = pytest.importorskip("torch")
from rsl_rl.env import VecEnv  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from slung_train.env import SlungVecEnv  # noqa: E402

N = 8


@pytest.fixture
def env() -> SlungVecEnv:
    return SlungVecEnv("hover1", num_envs=N, seed=1, threads=1)


def hover(env: SlungVecEnv) -> Any:  # a torch.Tensor (torch is imported by importorskip)
    a = torch.zeros(env.num_envs, env.num_actions)
    a[:, 3::4] = -0.25
    return a


def test_is_an_rsl_rl_vecenv(env):
    assert isinstance(env, VecEnv)
    assert env.num_envs == N and env.num_actions == 4 and env.num_obs == 18
    assert isinstance(env.max_episode_length, int) and env.max_episode_length > 0
    assert env.device == "cpu"
    assert isinstance(env.cfg, dict) and env.cfg["task_name"] == "hover1"


def test_observations_tensordict(env):
    obs = env.get_observations()
    assert isinstance(obs, TensorDict)
    assert list(obs.keys()) == ["policy"]
    assert tuple(obs.batch_size) == (N,)
    assert obs["policy"].shape == (N, 18) and obs["policy"].dtype == torch.float32
    np.testing.assert_array_equal(obs["policy"].numpy(), env.raw.observations())


def test_step_outputs(env):
    obs, rewards, dones, extras = env.step(hover(env))
    assert isinstance(obs, TensorDict) and tuple(obs.batch_size) == (N,)
    assert obs["policy"].shape == (N, 18) and obs["policy"].dtype == torch.float32
    assert rewards.shape == (N,) and rewards.dtype == torch.float32
    assert dones.shape == (N,) and dones.dtype == torch.long
    assert set(dones.unique().tolist()) <= {0, 1}
    t = extras["time_outs"]
    assert t.shape == (N,) and t.dtype == torch.bool
    assert torch.all(dones[t] == 1)
    assert isinstance(extras["log"], dict)
    assert all("/" in k and isinstance(v, float) for k, v in extras["log"].items())
    assert extras["log"]["env/steps"] == N


def test_returned_tensors_do_not_alias_the_rust_buffers(env):
    """rsl-rl keeps obs of step t until after step t+1: they must not change under it."""
    obs1, rew1, _, _ = env.step(hover(env))
    keep_obs, keep_rew = obs1["policy"].clone(), rew1.clone()
    env.step(hover(env))
    torch.testing.assert_close(obs1["policy"], keep_obs, rtol=0, atol=0)
    torch.testing.assert_close(rew1, keep_rew, rtol=0, atol=0)
    first = env.get_observations()["policy"]
    env.step(hover(env))
    assert not torch.equal(first, env.get_observations()["policy"])


def test_time_outs_and_episode_length_buf(env):
    buf = env.episode_length_buf
    assert buf.shape == (N,) and buf.dtype == torch.long and torch.all(buf == 0)
    # rsl-rl's init_at_random_ep_len does exactly this:
    env.episode_length_buf = torch.randint_like(env.episode_length_buf, high=int(env.max_episode_length))
    np.testing.assert_array_equal(env.episode_length_buf.numpy(), env.raw.episode_lengths())
    # Honoured: at max - 1 the next step hits the time limit.
    env.episode_length_buf = torch.full((N,), env.max_episode_length - 1, dtype=torch.long)
    _, _, dones, extras = env.step(hover(env))
    terminated = torch.from_numpy(env.raw.terminated().astype(bool))
    assert torch.all(dones == 1)
    assert torch.equal(extras["time_outs"], ~terminated)
    assert extras["time_outs"].any()
    assert torch.all(env.episode_length_buf == 0)  # auto-reset
    # Numpy also accepted; bad lengths are refused.
    env.episode_length_buf = np.arange(N)
    np.testing.assert_array_equal(env.episode_length_buf.numpy(), np.arange(N))
    with pytest.raises(ValueError):
        env.episode_length_buf = torch.zeros(N + 1, dtype=torch.long)


def test_actions_are_converted(env):
    env.step(hover(env).double())  # float64 -> float32
    env.step(hover(env)[:, [0, 1, 2, 3]].t().contiguous().t())  # non-contiguous
    with pytest.raises(TypeError):
        env.step(np.zeros((N, 4), np.float32))
    with pytest.raises(ValueError):
        env.step(torch.zeros(N, 5))


def test_nan_actions_terminate_only_their_envs(env):
    a = hover(env)
    a[2, 1] = float("nan")
    _, _, dones, extras = env.step(a)
    assert dones[2] == 1 and not extras["time_outs"][2]
    assert env.take_log()["env/invalid_actions"] == 0.0  # already reported in extras["log"]
    assert extras["log"]["env/invalid_actions"] == 1.0


def test_log_interval(env):
    env = SlungVecEnv("hover1", num_envs=N, seed=1, threads=1, log_interval=3)
    logs = [env.step(hover(env))[3].get("log") for _ in range(6)]
    assert [log is not None for log in logs] == [False, False, True, False, False, True]
    assert logs[2]["env/steps"] == 3 * N


def test_step_time_is_measured(env):
    for _ in range(3):
        env.step(hover(env))
    assert env.step_count == 3 and env.step_time > 0
