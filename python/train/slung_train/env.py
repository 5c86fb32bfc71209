"""rsl-rl adapter for slung's Rust vectorized environment.

`SlungVecEnv` wraps `slung.VecEnv` (the Rust extension module) as an `rsl_rl.env.VecEnv`
(rsl-rl-lib 5.5.1):

* `get_observations()` returns `TensorDict({"policy": (N, D) float32}, batch_size=[N])`;
* `step(actions)` returns `(obs, rewards (N,) float32, dones (N,) int64, extras)` with
  `dones = terminated | truncated`, `extras["time_outs"]` (N,) bool = truncated and not
  terminated (rsl-rl bootstraps the value there), and, every `log_interval` steps,
  `extras["log"]` with the env's episode statistics (`slung.VecEnv.take_log`);
* envs reset themselves (inside Rust) when they finish: there is no `reset()` in the rsl-rl
  interface (`reset()` here is a convenience that resets all envs);
* `episode_length_buf` reads the Rust step counters and, when assigned (rsl-rl's
  `init_at_random_ep_len` does `env.episode_length_buf = torch.randint_like(...)`), writes
  them back into Rust.

Copies. The Rust buffers are shared with torch without copy (`torch.from_numpy` on the
zero-copy numpy views, made once: the buffers never reallocate). Those buffers are overwritten
by the next step, and rsl-rl keeps the observation tensor of step t (`transition.observations`)
until it stores it *after* step t+1 has run, so `step()` and `get_observations()` return
clones; rewards and dones are converted (hence copied) too. A clone of (N, D) floats costs
microseconds next to a physics step.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

import slung


def _share(array: np.ndarray) -> torch.Tensor:
    """A torch tensor sharing memory with a read-only numpy view (no copy)."""
    with warnings.catch_warnings():
        # torch warns that the array is not writable; we never write through these tensors.
        warnings.simplefilter("ignore", UserWarning)
        return torch.from_numpy(array)


class SlungVecEnv(VecEnv):
    """slung's Rust vectorized env as an rsl-rl `VecEnv` (CPU only).

    Args:
        task: builtin task name (``"hover1"``, ``"hover3"``, ...) or path to a task ``.toml``.
        num_envs: number of parallel environments.
        seed: seed of the env's random draws.
        threads: Rust worker threads (0 = all cores).
        mode: ``"train"`` or ``"eval"``.
        overrides: ``"key.path=value"`` task overrides applied after loading (``--set``).
        log_interval: put ``extras["log"]`` (the env statistics gathered since the previous
            one) into every ``log_interval``-th step; the trainer sets it to the rollout length
            so that each iteration logs one aggregate. 1 = every step.
    """

    def __init__(
        self,
        task: str = "hover1",
        num_envs: int = 100,
        seed: int = 0,
        threads: int = 0,
        mode: str = "train",
        log_interval: int = 1,
        overrides: Sequence[str] = (),
    ) -> None:
        if log_interval < 1:
            raise ValueError(f"log_interval must be >= 1, got {log_interval}")
        self.raw = slung.VecEnv(
            task, num_envs=num_envs, seed=seed, threads=threads, mode=mode, overrides=list(overrides)
        )
        self.num_envs = self.raw.num_envs
        self.num_obs = self.raw.num_obs
        self.num_actions = self.raw.num_actions
        self.max_episode_length = self.raw.max_episode_length
        self.control_dt = self.raw.control_dt
        self.task_name = self.raw.task_name
        self.task_spec = self.raw.task_spec
        self.device = "cpu"
        self.cfg = {
            "task": task,
            "task_name": self.task_name,
            "num_envs": self.num_envs,
            "seed": seed,
            "threads": threads,
            "mode": mode,
            "num_obs": self.num_obs,
            "num_actions": self.num_actions,
            "max_episode_length": self.max_episode_length,
            "control_dt": self.control_dt,
            "task_spec": self.task_spec,
        }
        self.log_interval = log_interval
        self.raw.reset()
        # Zero-copy torch views of the Rust buffers (valid for the life of `self.raw`).
        self._obs = _share(self.raw.observations())
        self._rewards = _share(self.raw.rewards())
        self._terminated = _share(self.raw.terminated())
        self._truncated = _share(self.raw.truncated())
        self._steps = 0
        #: Seconds spent inside `step()` (the Rust step plus the tensor conversions).
        self.step_time = 0.0
        #: Number of `step()` calls.
        self.step_count = 0

    # -- rsl-rl interface -------------------------------------------------------------------

    def get_observations(self) -> TensorDict:
        """Current observations, ``{"policy": (N, num_obs)}`` (a copy)."""
        return TensorDict({"policy": self._obs.clone()}, batch_size=[self.num_envs])

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict[str, Any]]:
        """Steps all envs; finished envs are reset inside (their obs start the next episode)."""
        start = time.perf_counter()
        if not isinstance(actions, torch.Tensor):
            raise TypeError(f"actions must be a torch.Tensor, got {type(actions).__name__}")
        acts = actions.detach()
        if acts.device.type != "cpu":
            acts = acts.cpu()
        if acts.dtype != torch.float32:
            acts = acts.to(torch.float32)
        # `.numpy()` shares memory; slung copies the actions before releasing the GIL.
        self.raw.step(acts.numpy())

        obs = TensorDict({"policy": self._obs.clone()}, batch_size=[self.num_envs])
        rewards = self._rewards.clone()
        terminated = self._terminated.to(torch.bool)
        truncated = self._truncated.to(torch.bool)
        dones = (terminated | truncated).to(torch.long)
        extras: dict[str, Any] = {"time_outs": truncated & ~terminated}
        self._steps += 1
        if self._steps % self.log_interval == 0:
            extras["log"] = self._log()
        self.step_time += time.perf_counter() - start
        self.step_count += 1
        return obs, rewards, dones, extras

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """Steps taken in the current episodes, int64 (N,): a snapshot.

        Assigning a tensor sets the Rust step counters (values in [0, max_episode_length)).
        In-place writes into the returned tensor have no effect.
        """
        return torch.from_numpy(self.raw.episode_lengths().astype(np.int64))

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor | np.ndarray) -> None:
        if isinstance(value, torch.Tensor):
            value = value.detach().cpu().numpy()
        self.raw.set_episode_lengths(np.ascontiguousarray(value))

    # -- extras -----------------------------------------------------------------------------

    def reset(self) -> TensorDict:
        """Resets all envs (fresh random draws); returns the observations."""
        self.raw.reset()
        return self.get_observations()

    def take_log(self) -> dict[str, float]:
        """The env statistics gathered since the last log, with rsl-rl's keys."""
        return self._log()

    def close(self) -> None:
        """Nothing to release (kept for interface symmetry)."""

    def _log(self) -> dict[str, float]:
        # rsl-rl's logger writes keys containing "/" as they are (e.g. "episode/return") and
        # prefixes others with "Episode/".
        return {(k if "/" in k else f"env/{k}"): float(v) for k, v in self.raw.take_log().items()}
