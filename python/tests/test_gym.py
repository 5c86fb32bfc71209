"""Gymnasium interfaces (`slung_train.gym`): Gymnasium's env checker, the SAME_STEP autoreset
contract against an env without auto-reset, seeding, clear errors, and a few PPO updates with
stable-baselines3 (a library other than rsl-rl)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
slung = pytest.importorskip("slung")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402

from slung_train.gym import ENV_ID, SlungEnv, SlungVectorEnv  # noqa: E402


def _check_quietly(env: Any) -> None:  # a gymnasium.Env (gymnasium is imported by importorskip)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test, except:
        # the observation Box is unbounded (the task's observations have no fixed bounds).
        warnings.filterwarnings("ignore", message=".*Box observation space m..imum value is .*infinity")
        check_env(env)


@pytest.mark.parametrize("task", ["hover1", "hover3"])
def test_single_env_passes_gymnasium_check_env(task):
    env = gym.make(ENV_ID, task=task)
    assert isinstance(env.unwrapped, SlungEnv)
    # Through gym.make the spec says deterministic, so the checker compares seeded resets and steps.
    assert env.unwrapped.spec is not None and env.unwrapped.spec.nondeterministic is False
    _check_quietly(env.unwrapped)


@pytest.mark.parametrize("task", ["hover1", "hover3"])
def test_spaces_come_from_the_task(task):
    raw = slung.VecEnv(task, num_envs=1)
    env = SlungEnv(task)
    assert env.observation_space.shape == (raw.num_obs,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (raw.num_actions,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    assert env.render_mode is None
    vec = gym.make_vec(ENV_ID, num_envs=5, task=task)
    assert isinstance(vec, SlungVectorEnv)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert vec.single_observation_space == env.observation_space
    assert vec.single_action_space == env.action_space
    assert vec.observation_space.shape == (5, raw.num_obs) and vec.action_space.shape == (5, raw.num_actions)
    obs, infos = vec.reset(seed=0)
    assert obs in vec.observation_space and infos == {}


def test_same_step_autoreset_matches_an_env_without_auto_reset():
    """Every env's first episode, stepped with the same actions in the vector env and in a
    `slung.VecEnv` without auto-reset: identical until it ends; at its end the vector env
    reports that env's frozen observation as `final_obs`, its reward and flags, and already
    returns the next episode's first observation."""
    n, seed, steps = 8, 3, 120
    vec = SlungVectorEnv("hover1", num_envs=n, threads=1)
    ref = slung.VecEnv("hover1", num_envs=n, seed=seed, threads=1, auto_reset=False)
    obs, _ = vec.reset(seed=seed)
    np.testing.assert_array_equal(obs, ref.observations())
    # Envs 0-3 reach the time limit within a few steps (truncation); 4-7 fly random actions (crashes).
    lengths = np.zeros(n, dtype=np.int64)
    lengths[:4] = vec.max_episode_length - 1 - np.arange(4)
    vec.raw.set_episode_lengths(lengths)
    ref.set_episode_lengths(lengths)
    rng = np.random.default_rng(0)
    open_ = np.ones(n, dtype=bool)  # envs still in their first episode
    kinds = set()
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, vec.single_action_space.shape[0])).astype(np.float32)
        actions[:4] *= 0.1
        obs, rewards, term, trunc, infos = vec.step(actions)
        ref.step(actions)
        assert obs.dtype == np.float32 and rewards.dtype == np.float64 and term.dtype == bool and trunc.dtype == bool
        assert np.isfinite(obs).all()
        ended = term | trunc
        for i in np.flatnonzero(open_):
            assert rewards[i] == ref.rewards()[i]
            assert term[i] == bool(ref.terminated()[i]) and trunc[i] == bool(ref.truncated()[i])
            if ended[i]:
                assert infos["_final_obs"][i] and infos["_final_info"][i]
                np.testing.assert_array_equal(infos["final_obs"][i], ref.observations()[i])
                assert not np.array_equal(obs[i], ref.observations()[i]), "the row is the next episode's start"
                assert infos["final_info"]["episode_length"][i] == ref.episode_lengths()[i]
                kinds.add("truncated" if trunc[i] else "terminated")
                open_[i] = False
            else:
                np.testing.assert_array_equal(obs[i], ref.observations()[i])
        if infos:
            assert np.array_equal(infos["_final_obs"], ended)
            assert all(infos["final_obs"][i] is None for i in np.flatnonzero(~ended))
        else:
            assert not ended.any()
        if not open_.any():
            break
    assert not open_.any(), f"envs {np.flatnonzero(open_)} did not end within {steps} steps"
    assert kinds == {"terminated", "truncated"}, kinds
    assert not (term & trunc).any()


def test_final_info_agrees_with_gymnasiums_episode_statistics():
    vec = gym.wrappers.vector.RecordEpisodeStatistics(SlungVectorEnv("hover1", num_envs=6, threads=1))
    vec.reset(seed=1)
    rng = np.random.default_rng(1)
    seen = 0
    for _ in range(200):
        _, _, _, _, infos = vec.step(rng.uniform(-1, 1, (6, 4)).astype(np.float32))
        if "episode" in infos:
            done = infos["_episode"]
            np.testing.assert_array_equal(done, infos["_final_info"])
            np.testing.assert_allclose(
                infos["episode"]["r"][done], infos["final_info"]["episode_return"][done], rtol=1e-5, atol=1e-4
            )
            np.testing.assert_array_equal(infos["episode"]["l"][done], infos["final_info"]["episode_length"][done])
            seen += int(done.sum())
    assert seen >= 6


def test_vector_seeding():
    vec = SlungVectorEnv("hover3", num_envs=4, threads=1)
    a, _ = vec.reset(seed=7)
    a2, _ = vec.reset()
    b, _ = vec.reset(seed=7)
    b2, _ = vec.reset()
    c, _ = vec.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a2, b2)
    assert not np.array_equal(a, a2) and not np.array_equal(a, c)
    # reset(seed=s) is the Rust env of seed s (as the rsl-rl trainer's --seed s).
    np.testing.assert_array_equal(a, slung.VecEnv("hover3", num_envs=4, seed=7).observations())
    # Unseeded first resets draw their seed from OS entropy.
    assert not np.array_equal(SlungVectorEnv("hover3", 4).reset()[0], SlungVectorEnv("hover3", 4).reset()[0])


def test_returned_arrays_are_fresh_copies():
    vec = SlungVectorEnv("hover1", num_envs=3, threads=1)
    obs0, _ = vec.reset(seed=0)
    kept = obs0.copy()
    out = vec.step(np.zeros((3, 4), np.float32))
    for x in out[:4]:
        assert x.flags.writeable and not np.shares_memory(x, vec.raw.observations())
    np.testing.assert_array_equal(obs0, kept)
    assert not np.shares_memory(out[0], obs0)


def test_nan_actions_terminate_that_env_only_and_never_leak():
    vec = SlungVectorEnv("hover1", num_envs=3, threads=1)
    vec.reset(seed=0)
    actions = np.zeros((3, 4), np.float32)
    actions[1, 2] = np.nan
    obs, _, term, trunc, infos = vec.step(actions)
    assert term.tolist() == [False, True, False] and not trunc.any()
    assert np.isfinite(obs).all() and np.isfinite(infos["final_obs"][1]).all()
    env = SlungEnv("hover1")
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([0, 0, np.inf, 0], np.float32))
    assert terminated and not truncated and np.isfinite(obs).all() and np.isfinite(reward)
    assert info["episode_length"] == 1


def test_single_env_episode_end_and_reset():
    env = SlungEnv("hover1")
    env.reset(seed=0)
    env.raw.set_episode_lengths(np.array([env.max_episode_length - 2]))
    _, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
    assert not (terminated or truncated) and info == {}
    _, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
    assert truncated and not terminated and info["episode_length"] == env.max_episode_length
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(4, np.float32))
    obs, _ = env.reset()
    assert obs in env.observation_space
    env.step(np.zeros(4, np.float32))


def test_bad_arguments_give_clear_errors():
    with pytest.raises(ValueError, match="render_mode must be None"):
        SlungVectorEnv("hover1", 2, render_mode="human")
    with warnings.catch_warnings(), pytest.raises(ValueError, match="render_mode must be None"):
        warnings.filterwarnings("ignore", message=".*not in the possible render_modes")  # gym.make's own
        gym.make(ENV_ID, render_mode="rgb_array")
    with pytest.raises(ValueError, match="num_envs must be an int >= 1"):
        SlungVectorEnv("hover1", 0)
    with pytest.raises(ValueError, match="hover1"):  # the unknown name's error lists the builtins
        SlungEnv("no_such_task")
    vec = SlungVectorEnv("hover1", 2, threads=1)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ValueError, match="not supported"):
        vec.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(TypeError, match="one int"):
        vec.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="seed must be in"):
        vec.reset(seed=-1)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 4\), got \(2, 3\)"):
        vec.step(np.zeros((2, 3), np.float32))
    with pytest.raises(TypeError, match="float array"):
        vec.step("up")
    env = SlungEnv("hover1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4,\), got \(1, 4\)"):
        env.step(np.zeros((1, 4), np.float32))


def test_stable_baselines3_ppo_trains_on_the_env():
    """A few PPO updates of stable-baselines3 (its own rollout, autoreset and PPO) on SlungEnv."""
    sb3 = pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    from stable_baselines3.common.env_util import make_vec_env

    sb3_check_env(SlungEnv("hover1"), warn=False)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny networks: more threads only contend (10x slower on 2 busy cores)
    try:
        _train_a_few_updates(sb3, torch, make_vec_env)
    finally:
        torch.set_num_threads(threads)


def _train_a_few_updates(sb3, torch, make_vec_env) -> None:
    torch.manual_seed(0)
    envs = make_vec_env(lambda: SlungEnv("hover1"), n_envs=4, seed=0)
    model = sb3.PPO(
        "MlpPolicy",
        envs,
        n_steps=64,
        batch_size=64,
        n_epochs=2,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [32, 32]},
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=3 * 64 * 4)  # 3 rollouts of 64 steps x 4 envs: 3 updates
    assert model.num_timesteps == 3 * 64 * 4
    after = list(model.policy.parameters())
    assert all(torch.isfinite(p).all() for p in after)
    changed = sum(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
    assert changed == len(before), f"only {changed} of {len(before)} parameter tensors changed"
    actions, _ = model.predict(envs.reset(), deterministic=True)
    assert actions.shape == (4, 4) and np.all(np.abs(actions) <= 1.0)
