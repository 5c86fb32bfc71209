"""Type stubs of the `slung` extension module (crates/python/src: vecenv.rs, snapshot.rs,
mlp.rs, dynamics.rs)."""

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

class VecEnv:
    """`num_envs` copies of one task, stepped in parallel in Rust.

    The arrays returned by `observations()`, `rewards()`, `terminated()`, `truncated()` and
    `episode_lengths()` are read-only views of the Rust buffers (no copy); their contents are
    overwritten by the next `step()` or `reset()`.
    """

    def __init__(
        self,
        task: str,
        num_envs: int = 100,
        seed: int = 0,
        threads: int = 0,
        mode: str = "train",
        auto_reset: bool = True,
        overrides: Sequence[str] = (),
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_obs(self) -> int: ...
    @property
    def num_actions(self) -> int: ...
    @property
    def max_episode_length(self) -> int: ...
    @property
    def control_dt(self) -> float: ...
    @property
    def total_mass_kg(self) -> float: ...
    @property
    def max_quad_thrust_n(self) -> float: ...
    @property
    def gravity_mps2(self) -> float: ...
    @property
    def track(self) -> dict[str, Any] | None:
        """The race task's resolved track (`name`, `start`, `arena_min`, `arena_max`, `gates`
        with `centre`, `axes`, `half_size`, `frame`), or None for a hover task."""
    @property
    def task_name(self) -> str: ...
    @property
    def task_spec(self) -> str: ...
    @property
    def mode(self) -> str: ...
    @property
    def auto_reset(self) -> bool: ...
    def reset(self) -> npt.NDArray[np.float32]: ...
    def step(self, actions: npt.NDArray[np.float32]) -> None: ...
    def observations(self) -> npt.NDArray[np.float32]: ...
    def rewards(self) -> npt.NDArray[np.float32]: ...
    def terminated(self) -> npt.NDArray[np.uint8]: ...
    def truncated(self) -> npt.NDArray[np.uint8]: ...
    def episode_lengths(self) -> npt.NDArray[np.uint32]: ...
    def set_episode_lengths(self, lengths: npt.NDArray[np.integer]) -> None: ...
    @property
    def steps_taken(self) -> int:
        """Control steps per env since construction; drives the race curriculum (settable, >= 0)."""
    @steps_taken.setter
    def steps_taken(self, steps: int) -> None: ...
    def set_demo_starts(
        self,
        positions: npt.NDArray[np.floating],
        velocities: npt.NDArray[np.floating],
        thrust_dirs: npt.NDArray[np.floating],
        next_gates: npt.NDArray[np.integer],
        fraction: float,
    ) -> None: ...
    def set_demo_states(
        self,
        states: npt.NDArray[np.floating],
        next_gates: npt.NDArray[np.integer],
        fraction: float,
    ) -> None:
        """Whole-state training starts, (K, state_dim) flat states (e.g. a `slung plan` lap's nodes)."""
    def snapshot(self, i: int) -> Snapshot: ...
    def restore(self, envs: int | Sequence[int], snapshot: Snapshot) -> None: ...
    def take_log(self) -> dict[str, float]: ...

class Snapshot:
    """One env's simulation at a control step (VecEnv.snapshot); give it to VecEnv.restore."""

    @property
    def task(self) -> str: ...
    @property
    def state(self) -> npt.NDArray[np.float64]: ...
    @property
    def steps(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def next_gate(self) -> int: ...
    @property
    def gates_passed(self) -> int: ...
    @property
    def laps(self) -> int: ...
    @property
    def first_lap_time(self) -> float: ...
    @property
    def last_flying_lap(self) -> float: ...
    @property
    def flying_laps(self) -> int: ...
    @property
    def episode_return(self) -> float: ...
    @property
    def training(self) -> bool: ...
    @property
    def previous_action(self) -> npt.NDArray[np.float32]: ...
    def with_training(self, training: bool) -> Snapshot: ...

class ExactMlp:
    """An MLP (normalizer ``(obs - mean) / denom``, linear layers, ELU between them) with one set
    of weights per member, in fixed-order float32 arithmetic: the same bits on every CPU
    (slung_policy_runtime::ExactMlp). weights[k]: (members, out, in) float32; biases[k]:
    (members, out) float32."""

    def __init__(
        self,
        mean: npt.NDArray[np.float32],
        denom: npt.NDArray[np.float32],
        weights: Sequence[npt.NDArray[np.float32]],
        biases: Sequence[npt.NDArray[np.float32]],
    ) -> None: ...
    def forward(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """(members, rows, obs_dim) -> (members, rows, act_dim); member p runs its weights on obs[p]."""
    @property
    def members(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...

class Dynamics:
    """One system's equations of motion (slung_dynamics: n quadrotors on rigid links under one
    rigid payload), evaluated point-wise. SI units; world frame with e3 up and gravity -g e3;
    quaternions Hamilton [w, x, y, z], body to world; the flat state layout of
    slung_dynamics::StateLayout (13 + 13 n values: payload x0, v0, R0, Omega0 [body]; per link
    q_i (quad toward payload), omega_i [world]; per quad R_i, Omega_i [body]).

    ``Dynamics(task)`` takes a task's system (a built-in task name or a task .toml path, as
    ``VecEnv`` resolves it; ``overrides`` as there); ``Dynamics.from_system(text)`` a preset name
    or a system spec's TOML text. ``attachments`` ((n, 3) [m, payload frame]) replaces the
    attachment points rho_i. Array arguments accept anything numpy reads as float64; a wrong
    length, a non-finite value or an unknown mode raises ``ValueError`` naming it.
    """

    def __init__(
        self,
        task: str,
        overrides: Sequence[str] = (),
        attachments: npt.ArrayLike | None = None,
    ) -> None: ...
    @staticmethod
    def from_system(system: str, attachments: npt.ArrayLike | None = None) -> Dynamics: ...
    @property
    def n(self) -> int: ...
    @property
    def state_dim(self) -> int:
        """13 + 13 n."""
    @property
    def task_name(self) -> str | None: ...
    @property
    def track(self) -> dict[str, Any] | None:
        """The race task's track (the dict of ``VecEnv.track``), or None."""
    @property
    def nominal_start(self) -> npt.NDArray[np.float64] | None:
        """The race task's nominal start state (at rest, hover formation, start yaw), or None."""
    @property
    def params(self) -> dict[str, Any]:
        """``n``, ``gravity`` [m/s²], ``payload_mass`` [kg], ``payload_inertia`` (3×3 rows)
        [kg m²], ``quads`` (list of dicts: ``mass``, ``inertia``, ``link_length`` [m],
        ``attachment`` [m, payload frame]), ``arm_length`` [m], ``mixer_d`` (arm / √2) [m],
        ``torque_coefficient`` [m], ``max_motor_thrust`` [N], ``rate_gain`` [1/s],
        ``max_body_rate`` [rad/s]."""
    def flat_state(self, spec: str) -> npt.NDArray[np.float64]:
        """A scenario's / plan node's `state` object (JSON text) as the flat state."""
    def derivative(self, state: npt.ArrayLike, input: npt.ArrayLike, mode: str = "wrench") -> npt.NDArray[np.float64]:
        """d state / dt, float64[state_dim]. ``input``: float64[4 n], per quad [f, Mx, My, Mz]
        [N, N m body] (``mode="wrench"``) or [f_cmd, wx, wy, wz] [N, rad/s] (``"rates"``)."""
    def link_tensions(
        self, state: npt.ArrayLike, input: npt.ArrayLike, mode: str = "wrench"
    ) -> npt.NDArray[np.float64]:
        """Link tensions T_i [N], float64[n], positive = taut."""
    def applied_wrench(
        self, state: npt.ArrayLike, input: npt.ArrayLike, mode: str = "wrench"
    ) -> npt.NDArray[np.float64]:
        """The wrench each quad gets, float64[4 n] (the rate controller's, for ``"rates"``)."""
    def wrench_from_motors(self, motors: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """float64[4 n] motor thrusts [N] (X mixer order) -> float64[4 n] [f, Mx, My, Mz]."""
    def motors_from_wrench(self, wrench: npt.ArrayLike, saturate: bool = False) -> npt.NDArray[np.float64]:
        """float64[4 n] [f, Mx, My, Mz] -> float64[4 n] motor thrusts [N]; exact, or through the
        motor limits (``saturate=True``, as the rates path applies them)."""
