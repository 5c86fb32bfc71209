"""What `python -m slung_train.train` shows while it trains: a tqdm bar on a terminal's stderr,
rsl-rl's plain per-iteration block on stdout otherwise, and under `--quiet` nothing on stdout
but the summary JSON (`slung_train.train.progress`)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, SLUNG_MISSING
from slung_train.train.progress import IterationProgress


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_bar_on_a_terminal_counts_iterations_with_reward_and_time() -> None:
    out, err = Terminal(), Terminal()
    p = IterationProgress(quiet=False, stdout=out, stderr=err)
    # Both streams on the terminal: the bar replaces rsl-rl's block.
    assert p.show_bar and not p.print_block
    p.iteration(it=5, start_it=5, total_it=8, iteration_time=0.25, mean_reward=None)
    p.iteration(it=6, start_it=5, total_it=8, iteration_time=0.5, mean_reward=-1.234)
    # (tqdm redraws at most every 0.1 s; closing draws the last state.)
    p.iteration(it=7, start_it=5, total_it=8, iteration_time=0.5, mean_reward=2.0, extra={"anchor_kl": "0.0100"})
    text = err.getvalue()
    assert "\r" in text and "PPO iterations 5-7" in text
    assert "3/3" in text and "reward=2.00" in text and "it_time=0.50s" in text
    assert "anchor_kl=0.0100" in text
    assert out.getvalue() == ""
    # The bar closed after the last iteration; a second learn call (after a warm-up) gets its own.
    p.iteration(it=8, start_it=8, total_it=10, iteration_time=0.1, mean_reward=1.0)
    p.close()
    assert "PPO iterations 8-9" in err.getvalue() and "1/2" in err.getvalue()


def test_plain_blocks_off_a_terminal_and_nothing_when_quiet() -> None:
    # Not a terminal: no bar, rsl-rl's block.
    err = io.StringIO()
    p = IterationProgress(quiet=False, stdout=io.StringIO(), stderr=err)
    assert not p.show_bar and p.print_block
    p.iteration(it=0, start_it=0, total_it=1, iteration_time=0.1, mean_reward=1.0)
    assert err.getvalue() == ""
    # stdout a file, stderr a terminal: the bar on the terminal and the blocks in the file.
    p = IterationProgress(quiet=False, stdout=io.StringIO(), stderr=Terminal())
    assert p.show_bar and p.print_block
    # --quiet: neither, even on a terminal.
    err = Terminal()
    p = IterationProgress(quiet=True, stdout=Terminal(), stderr=err)
    assert not p.show_bar and not p.print_block
    p.iteration(it=0, start_it=0, total_it=1, iteration_time=0.1, mean_reward=1.0)
    assert err.getvalue() == ""


def _train(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    """Two tiny PPO iterations of hover1, stdout and stderr captured (pipes: not terminals)."""
    cmd = [
        sys.executable,
        "-m",
        "slung_train.train",
        "--task",
        "hover1",
        "--iterations",
        "2",
        "--envs",
        "4",
        "--steps-per-env",
        "4",
        "--epochs",
        "1",
        "--threads",
        "1",
        "--out",
        str(out),
        *extra,
    ]
    env = dict(os.environ, PYTHONPATH=str(REPO / "python" / "train"))
    r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return r


def test_quiet_training_prints_only_the_summary_json(tmp_path: Path) -> None:
    pytest.importorskip("slung", reason=SLUNG_MISSING)
    r = _train(tmp_path / "run", "--quiet")
    # All of stdout is one JSON object: the summary the run wrote.
    summary = json.loads(r.stdout)
    assert summary == json.loads((tmp_path / "run" / "train_summary.json").read_text())
    assert summary["iterations"] == 2 and summary["task"] == "hover1"
    assert "\r" not in r.stderr and "Learning iteration" not in r.stderr


def test_training_off_a_terminal_prints_rsl_rl_blocks_without_bars(tmp_path: Path) -> None:
    pytest.importorskip("slung", reason=SLUNG_MISSING)
    r = _train(tmp_path / "run")
    # rsl-rl's plain block for each iteration, no carriage-return bar on either stream.
    assert "Learning iteration 0/2" in r.stdout and "Learning iteration 1/2" in r.stdout
    assert "Mean reward:" in r.stdout or "Mean action std:" in r.stdout
    assert "\r" not in r.stdout and "\r" not in r.stderr
    assert "PPO iterations" not in r.stderr
    # The summary JSON still ends stdout.
    summary = json.loads(r.stdout[r.stdout.rindex("\n{") + 1 :])
    assert summary["iterations"] == 2
