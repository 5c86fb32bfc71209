"""A race task's track as the point-mass problem sees it: gates, thrust bound, gravity."""

from __future__ import annotations

from dataclasses import dataclass

import torch

import slung


@dataclass(frozen=True)
class Problem:
    """A track as tensors: gate centres [m, world], axes (rows: passing x, y, z), half sizes [m]."""

    start: torch.Tensor  # (3,)
    centres: torch.Tensor  # (G, 3)
    axes: torch.Tensor  # (G, 3, 3)
    half: torch.Tensor  # (G, 2)
    a_max: float  # thrust acceleration bound [m/s²]
    gravity: float  # [m/s²]
    twr: float  # thrust-to-weight ratio


def problem_from_task(task: str) -> Problem:
    """Reads the track, mass, thrust limits and gravity of a race task (built-in name or TOML)."""
    env = slung.VecEnv(task, num_envs=1, threads=1, mode="eval")
    track = env.track
    if track is None:
        raise SystemExit(f"task {task}: not a race task (no track)")
    n_quads = env.num_actions // 4
    thrust = n_quads * env.max_quad_thrust_n
    mass, g = env.total_mass_kg, env.gravity_mps2
    f64 = torch.float64
    return Problem(
        start=torch.tensor(track["start"], dtype=f64),
        centres=torch.tensor([gt["centre"] for gt in track["gates"]], dtype=f64),
        axes=torch.tensor([gt["axes"] for gt in track["gates"]], dtype=f64),
        half=torch.tensor([gt["half_size"] for gt in track["gates"]], dtype=f64),
        a_max=thrust / mass,
        gravity=g,
        twr=thrust / (mass * g),
    )
