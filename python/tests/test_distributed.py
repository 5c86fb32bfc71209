"""Training in several processes (`slung_train.train.distributed`, rsl-rl's multi-process mode on
gloo): 2 processes under torchrun on this machine, against a 1-process run of the same options.

* after every update both ranks hold bit-identical networks (digests recorded by each rank);
* with the same seed on both ranks (`--rank-seeds same`: identical rollouts, so averaging the
  two ranks' gradients gives each rank's own) the 2-process run reproduces the 1-process run;
* with per-rank seeds (the default) it trains on twice the samples: its observation
  normalizers counted exactly 2x the 1-process run's samples, and its networks differ;
* only rank 0 writes the run directory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

pytest.importorskip("slung")

from slung_train.train import distributed, main  # noqa: E402

ITERATIONS = 3
ARGS = [
    "--task",
    "hover1",
    "--envs",
    "6",
    "--steps-per-env",
    "8",
    "--epochs",
    "1",
    "--mini-batches",
    "2",
    "--iterations",
    str(ITERATIONS),
    "--threads",
    "1",
    "--torch-threads",
    "1",
    "--no-export",
    "--save-interval",
    "1",
    "--seed",
    "5",
]
WORKER = Path(__file__).with_name("distributed_worker.py")


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """`offset` and `same`: 2-process runs (a torchrun launch each); `one`: the 1-process run."""
    root = tmp_path_factory.mktemp("distributed")
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE")}
    env["PYTHONPATH"] = os.pathsep.join(
        filter(None, [str(Path(distributed.__file__).parents[2]), env.get("PYTHONPATH")])
    )
    env["OMP_NUM_THREADS"] = "1"
    for run in ("offset", "same"):
        cmd = [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc-per-node",
            "2",
            str(WORKER),
            str(root),
            run,
            *ARGS,
        ]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (
            f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
        )
    main([*ARGS, "--out", str(root / "one")])
    return {name: root / name for name in ("offset", "same", "one")}


def _networks(run: Path, it: int) -> dict[str, torch.Tensor]:
    ckpt = torch.load(run / f"model_{it}.pt", weights_only=False)
    nets = {f"actor.{k}": v for k, v in ckpt["actor_state_dict"].items()}
    nets.update({f"critic.{k}": v for k, v in ckpt["critic_state_dict"].items()})
    return nets


def _max_diff(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> float:
    assert a.keys() == b.keys()
    return max((a[k].double() - b[k].double()).abs().max().item() for k in a)


@pytest.mark.parametrize("name", ["offset", "same"])
def test_ranks_hold_identical_networks_after_every_update(runs, name):
    rank0 = json.loads((runs[name] / "digests_rank0.json").read_text())
    rank1 = json.loads((runs[name] / "digests_rank1.json").read_text())
    assert len(rank0) == ITERATIONS and rank0 == rank1
    assert len(set(rank0)) == ITERATIONS, "every update changes the networks"
    summary = json.loads((runs[name] / "train_summary.json").read_text())
    assert summary["processes"] == 2 and summary["backend"] == "gloo"
    assert summary["synced_updates"] == ITERATIONS  # the runner's own check agreed


def test_same_seed_on_both_ranks_reproduces_the_one_process_run(runs):
    for it in range(ITERATIONS):
        two, one = _networks(runs["same"], it), _networks(runs["one"], it)
        # The normalizers count the samples of both ranks (twice the same ones here) ...
        counts = [k for k in one if k.endswith("obs_normalizer.count")]
        assert len(counts) == 2 and all(two[k] == 2 * one[k] for k in counts)
        # ... and all else is the 1-process run's. Not bit-exact: the normalizers' all-reduced
        # statistics round differently (ulps).
        diff = _max_diff(
            {k: v for k, v in two.items() if k not in counts}, {k: v for k, v in one.items() if k not in counts}
        )
        assert diff < 1e-5, f"update {it}: 2 processes on identical rollouts differ from 1 process by {diff}"


def test_per_rank_seeds_train_on_twice_the_samples(runs):
    samples = 6 * 8  # envs x steps per update and process
    for it in range(ITERATIONS):
        two, one = _networks(runs["offset"], it), _networks(runs["one"], it)
        for net in ("actor", "critic"):
            assert one[f"{net}.obs_normalizer.count"].item() == (it + 1) * samples
            assert two[f"{net}.obs_normalizer.count"].item() == 2 * (it + 1) * samples
        assert _max_diff(two, one) > 1e-3, "other samples (rank 1's seed) must give other networks"
    assert json.loads((runs["one"] / "train_summary.json").read_text())["processes"] == 1


@pytest.mark.parametrize("name", ["offset", "same"])
def test_only_rank_zero_writes(runs, name):
    run = runs[name]
    assert len(list(run.glob("events.out.tfevents.*"))) == 1
    assert sorted(p.name for p in run.glob("model_*.pt")) == [f"model_{i}.pt" for i in range(ITERATIONS)]
    assert f"--rank-seeds {name}" in json.loads((run / "train_summary.json").read_text())["command"]


def test_nproc_is_taken_out_of_the_torchrun_command_line():
    assert distributed.without_nproc(["--nproc", "2", "--task", "hover3", "--nproc=4", "--envs", "8"]) == [
        "--task",
        "hover3",
        "--envs",
        "8",
    ]


def test_bad_process_settings_give_clear_errors(monkeypatch):
    with pytest.raises(SystemExit, match="--nproc must be at least 1"):
        main([*ARGS, "--nproc", "0"])
    monkeypatch.setenv("LOCAL_WORLD_SIZE", "2")
    with pytest.raises(SystemExit, match="leave --nproc out under torchrun"):
        distributed.check_nproc(3)
    distributed.check_nproc(2)
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "2")
    with pytest.raises(SystemExit, match=r"RANK=2 must be in \[0, WORLD_SIZE=2\)"):
        distributed.Processes.from_env()
    monkeypatch.setenv("RANK", "x")
    with pytest.raises(SystemExit, match="RANK='x' is not an integer"):
        distributed.Processes.from_env()


def test_processes_share_out_the_cores(monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    assert distributed.Processes(local_world_size=4, world_size=8).threads(0) == 4
    assert distributed.Processes(local_world_size=32, world_size=32).threads(0) == 1
    assert distributed.Processes(local_world_size=4, world_size=4).threads(3) == 3
    assert distributed.Processes().threads(0) == 0  # one process: all cores, as before
    assert distributed.Processes(rank=1, world_size=2).seed(10) == 11
    assert distributed.Processes(rank=1, world_size=2).seed(10, same=True) == 10
