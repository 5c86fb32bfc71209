"""Gymnasium 1.x interfaces to slung's Rust env: `SlungVectorEnv` and the single-env `SlungEnv`.

    import gymnasium as gym
    import slung_train.gym  # registers "slung/Slung-v0"

    envs = gym.make_vec("slung/Slung-v0", num_envs=64, task="hover3")   # SlungVectorEnv
    obs, infos = envs.reset(seed=0)
    obs, rewards, terminations, truncations, infos = envs.step(envs.action_space.sample())

    env = gym.make("slung/Slung-v0", task="hover1")                     # SlungEnv
    obs, info = env.reset(seed=0)

Spaces (from the task): observations `Box(-inf, inf, (num_obs,), float32)` in the task's
observation layout (body/world frames and SI units as `docs/tasks.md` lists them; the Rust env
never returns NaN or inf); actions `Box(-1, 1, (num_actions,), float32)`, per quad roll,
pitch, yaw rate and collective thrust normalized to [-1, 1] (values outside are clipped by the
env; a row holding NaN or inf terminates that env). Rewards are float64 scalars per control
step (`control_dt` seconds). `terminated` = a terminal state (crash, invalid action);
`truncated` = the episode's time limit (`max_episode_length` control steps), kept apart.

Autoreset. The Rust env resets a finished env inside the step that ends its episode (with the
training-start strategies of that step), so `SlungVectorEnv` is Gymnasium's
`AutoresetMode.SAME_STEP` (declared in `metadata["autoreset_mode"]`): the observation row of
a finished env is already the next episode's first, and the ended episode's last observation
is in `infos["final_obs"][i]` (an object array of length `num_envs`, `None` where no episode
ended; mask `infos["_final_obs"]`), its info in `infos["final_info"]` (`episode_return`, the
sum of the episode's rewards, and `episode_length` in control steps; masks `_episode_return`,
`_episode_length`; mask `infos["_final_info"]`). The Rust env does not keep the terminal
observation, so each step first copies every env's simulation (`slung.VecEnv.snapshot`, about
1.5 µs an env) and, for the envs that finished, steps that copy once more with the same action
in a one-env shadow env without auto-reset (`restore`): its observation is the final one
(bit-identical: stepping a restored snapshot repeats the original step exactly, which the
wrapper checks on the reward and the end flags).

Seeding. `reset(seed=s)` rebuilds the Rust env with seed `s` (env `i` draws its starts from
the stream `(s, i)`, as `slung.VecEnv(seed=s)` and the rsl-rl trainer's `--seed s` do);
`reset()` without a seed draws fresh starts from the streams as they are; the first reset
without a seed picks `s` from `np_random` (OS entropy unless seeded). `SlungEnv` is one env
without auto-reset: after `terminated` or `truncated` it must be `reset()`.

Not rendered (`render_mode=None`; `slung eval --report` draws and replays flights).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

import slung

#: The id `gymnasium.make` / `gymnasium.make_vec` know slung's env by (kwargs: those of
#: `SlungEnv` / `SlungVectorEnv`, e.g. ``task="hover3"``).
ENV_ID = "slung/Slung-v0"


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None:
        raise ValueError(
            f"render_mode must be None, got {render_mode!r}: slung's envs do not render "
            "(`slung eval --report` draws and replays flights)"
        )


def _check_options(options: dict[str, Any] | None) -> None:
    if options:
        raise ValueError(f"reset options are not supported, got {sorted(options)} (pass None or {{}})")


def _rust_seed(seed: Any) -> int:
    """`seed` as the Rust env's u64 seed; `TypeError`/`ValueError` naming a bad one."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(f"seed must be an int >= 0 or None, got {type(seed).__name__}")
    if seed < 0 or seed >= 2**64:
        raise ValueError(f"seed must be in [0, 2**64), got {seed}")
    return int(seed)


def _spaces(raw: slung.VecEnv) -> tuple[spaces.Box, spaces.Box]:
    """The task's single-env observation and action spaces."""
    obs = spaces.Box(-np.inf, np.inf, shape=(raw.num_obs,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(raw.num_actions,), dtype=np.float32)
    return obs, act


def _actions(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """`actions` as a C-contiguous float32 array of `shape`; errors naming what is wrong."""
    try:
        array = np.asarray(actions, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"actions must be a float array of shape {shape}, got {type(actions).__name__}: {e}") from None
    if array.shape != shape:
        raise ValueError(f"actions must have shape {shape}, got {array.shape}")
    return np.ascontiguousarray(array)


def _checked_obs(obs: np.ndarray) -> np.ndarray:
    """`obs` after checking that it is finite (the Rust env's contract)."""
    finite = np.isfinite(obs)
    if not finite.all():
        rows = np.flatnonzero(~np.atleast_2d(finite).all(axis=1)).tolist()
        raise RuntimeError(f"the Rust env returned a non-finite observation (rows {rows}): a slung bug")
    return obs


def _restart(env: Any, seed: int | None) -> None:
    """(Re)starts `env.raw` for a Gymnasium reset: a new Rust env on `seed`; on the first reset
    without one, on a seed drawn from `env.np_random`; otherwise a reset of the same streams."""
    if seed is None and not env._has_reset:
        seed = int(env.np_random.integers(0, 2**63))
    if seed is not None:
        env.raw = slung.VecEnv(seed=seed, **env._make_args)
    else:
        env.raw.reset()
    env._has_reset = True


class SlungVectorEnv(VectorEnv):
    """`num_envs` copies of a slung task as a Gymnasium 1.x `VectorEnv` (`AutoresetMode.SAME_STEP`).

    Args:
        task: builtin task name (``"hover1"``, ``"hover3"``, ``"race1"``, ...) or task ``.toml``.
        num_envs: number of sub-environments (>= 1).
        threads: Rust worker threads (0 = all cores; results do not depend on it).
        mode: ``"train"`` or ``"eval"`` (the task's two start distributions).
        overrides: ``"key.path=value"`` task overrides (as ``slung eval --set``).
        render_mode: must be None.

    See the module docs for the spaces, autoreset, infos and seeding. `raw` is the underlying
    `slung.VecEnv` (its views are overwritten by every step; this class returns copies).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        task: str = "hover1",
        num_envs: int = 16,
        threads: int = 0,
        mode: str = "train",
        overrides: Sequence[str] = (),
        render_mode: str | None = None,
    ) -> None:
        _check_render_mode(render_mode)
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self._make_args: dict[str, Any] = dict(
            task=task, num_envs=int(num_envs), threads=threads, mode=mode, overrides=list(overrides)
        )
        self.raw = slung.VecEnv(seed=0, **self._make_args)
        # One env without auto-reset that re-runs a finished env's last step (final observations).
        self._shadow = slung.VecEnv(
            task, num_envs=1, seed=0, threads=1, mode=mode, auto_reset=False, overrides=list(overrides)
        )
        self.num_envs = self.raw.num_envs
        self.single_observation_space, self.single_action_space = _spaces(self.raw)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        #: Control step [s], episode time limit [control steps], task name.
        self.control_dt = self.raw.control_dt
        self.max_episode_length = self.raw.max_episode_length
        self.task_name = self.raw.task_name
        self._has_reset = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every sub-environment; returns `(obs (num_envs, num_obs) float32, {})`.

        `seed` is one int for the whole vector (env `i` uses the Rust stream `(seed, i)`); a list
        of per-env seeds is refused. `options` must be None or empty.
        """
        _check_options(options)
        if seed is not None:
            if isinstance(seed, list | tuple | np.ndarray):
                raise TypeError(
                    "seed must be one int for all sub-environments (env i uses the stream (seed, i)), got a sequence"
                )
            seed = _rust_seed(seed)
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        _restart(self, seed)
        return _checked_obs(self.raw.observations().copy()), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-environment by one control step with `actions` (num_envs, num_actions).

        Returns `(obs, rewards float64, terminations bool, truncations bool, infos)`, every array
        a fresh copy; finished envs are already reset (SAME_STEP: see the module docs).
        """
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        shape = self.single_action_space.shape
        assert shape is not None  # a Box space
        acts = _actions(actions, (self.num_envs, shape[0]))
        before = [self.raw.snapshot(i) for i in range(self.num_envs)]
        self.raw.step(acts)
        obs = _checked_obs(self.raw.observations().copy())
        rewards = self.raw.rewards().astype(np.float64)
        terminations = self.raw.terminated().astype(bool)
        truncations = self.raw.truncated().astype(bool)
        ended = np.flatnonzero(terminations | truncations)
        infos: dict[str, Any] = {}
        if ended.size:
            infos = self._final(ended, before, acts, rewards, terminations, truncations)
        return obs, rewards, terminations, truncations, infos

    def _final(
        self,
        ended: np.ndarray,
        before: list[slung.Snapshot],
        acts: np.ndarray,
        rewards: np.ndarray,
        terminations: np.ndarray,
        truncations: np.ndarray,
    ) -> dict[str, Any]:
        """The SAME_STEP infos of the envs `ended`: their last steps re-run in the shadow env."""
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[ended] = True
        final_obs = np.full(n, None, dtype=object)
        returns = np.zeros(n, dtype=np.float64)
        lengths = np.zeros(n, dtype=np.int64)
        shadow = self._shadow
        for i in ended:
            shadow.restore(0, before[i])
            shadow.step(acts[i : i + 1])
            same = (
                shadow.rewards()[0] == np.float32(rewards[i])
                and bool(shadow.terminated()[0]) == terminations[i]
                and bool(shadow.truncated()[0]) == truncations[i]
            )
            if not same:
                raise RuntimeError(
                    f"env {i}: re-running its last step gave another outcome (reward {shadow.rewards()[0]} vs "
                    f"{rewards[i]}): the snapshot contract is broken, final observations cannot be trusted"
                )
            final_obs[i] = _checked_obs(shadow.observations()[0].copy())
            last = shadow.snapshot(0)
            returns[i] = last.episode_return
            lengths[i] = last.steps
        final_info = {
            "episode_return": returns,
            "_episode_return": mask.copy(),
            "episode_length": lengths,
            "_episode_length": mask.copy(),
        }
        return {"final_obs": final_obs, "_final_obs": mask, "final_info": final_info, "_final_info": mask.copy()}

    def take_log(self) -> dict[str, float]:
        """The Rust env's episode statistics since the last call (`slung.VecEnv.take_log`)."""
        return dict(self.raw.take_log())


class SlungEnv(gymnasium.Env):
    """One slung env as a Gymnasium 1.x `Env`, without auto-reset (call `reset()` after an end).

    Args:
        task: builtin task name or task ``.toml``.
        threads: Rust worker threads (1: one env has nothing to share).
        mode: ``"train"`` or ``"eval"``.
        overrides: ``"key.path=value"`` task overrides.
        render_mode: must be None.

    The starts are the task's `mode` distribution as `slung.VecEnv.reset` draws them (without
    the training-start strategies: curriculum, demo starts). `step` after the end of an
    episode raises; the ending step's info holds `episode_return` and `episode_length`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        task: str = "hover1",
        threads: int = 1,
        mode: str = "train",
        overrides: Sequence[str] = (),
        render_mode: str | None = None,
    ) -> None:
        _check_render_mode(render_mode)
        self._make_args: dict[str, Any] = dict(
            task=task, num_envs=1, threads=threads, mode=mode, auto_reset=False, overrides=list(overrides)
        )
        self.raw = slung.VecEnv(seed=0, **self._make_args)
        self.observation_space, self.action_space = _spaces(self.raw)
        self.render_mode = None
        #: Control step [s], episode time limit [control steps], task name.
        self.control_dt = self.raw.control_dt
        self.max_episode_length = self.raw.max_episode_length
        self.task_name = self.raw.task_name
        self._has_reset = False
        self._ended = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; returns `(obs (num_obs,) float32, {})`. `options` must be None or empty."""
        _check_options(options)
        if seed is not None:
            seed = _rust_seed(seed)
        super().reset(seed=seed)
        _restart(self, seed)
        self._ended = False
        return _checked_obs(self.raw.observations()[0].copy()), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step; returns `(obs, reward, terminated, truncated, info)`."""
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() before step()")
        shape = self.action_space.shape
        assert shape is not None  # a Box space
        act = _actions(action, shape)
        self.raw.step(act[None, :])
        obs = _checked_obs(self.raw.observations()[0].copy())
        terminated = bool(self.raw.terminated()[0])
        truncated = bool(self.raw.truncated()[0])
        info: dict[str, Any] = {}
        if terminated or truncated:
            self._ended = True
            last = self.raw.snapshot(0)
            info = {"episode_return": float(last.episode_return), "episode_length": int(last.steps)}
        return obs, float(self.raw.rewards()[0]), terminated, truncated, info


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point=f"{__name__}:SlungEnv",
        vector_entry_point=f"{__name__}:SlungVectorEnv",
    )
