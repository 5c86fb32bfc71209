"""Evaluates a training run's checkpoints with `slung eval` and ranks them.

PPO's reliability on the race tasks swings from one checkpoint to the next, so a policy is
picked by evaluating many checkpoints rather than taking the last one. For each
`RUN/model_N.pt` (N a multiple of `--every`, at least `--from`) this exports
`RUN/scan/model_N.onnx`, runs `slung eval --policy … --episodes E --seed S --json
RUN/scan/model_N.json`, and prints one line per checkpoint. Reports already in `RUN/scan/`
are reused, so the command can be re-run while training goes on. A run of `slung_train.es`
holds `RUN/es_N.onnx` instead: those are evaluated as they are.

    python -m slung_train.scan runs/race1-e --every 100 --from 4300

Ranking (`--best`): most episodes with at least 3 laps and no crash, then fewest crashes,
then the best first lap from rest (s).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
from pathlib import Path
from typing import Any

from slung_train import binary
from slung_train.export import export_checkpoint


def _slung_binary(explicit: str | None) -> str:
    try:
        return str(binary.find(explicit))
    except binary.BinaryNotFound as e:
        raise SystemExit(str(e)) from None


def _checkpoints(run: Path, every: int, start: int) -> list[tuple[int, Path]]:
    found = []
    for p in [*run.glob("model_*.pt"), *run.glob("es_*.onnx")]:
        m = re.fullmatch(r"(?:model_(\d+)\.pt|es_(\d+)\.onnx)", p.name)
        if m:
            it = int(m.group(1) or m.group(2))
            if it >= start and it % every == 0:
                found.append((it, p))
    return sorted(found)


def evaluate(ckpt: Path, out_dir: Path, slung: str, episodes: int, seed: int, task: str | None) -> dict[str, Any]:
    """Exports `ckpt` (if not done yet; an `.onnx` file is evaluated as it is) and returns its
    `slung eval --json` report."""
    out_dir.mkdir(parents=True, exist_ok=True)
    suffix = "" if task is None else "." + Path(task).stem
    report = out_dir / f"{ckpt.stem}{suffix}.e{episodes}.s{seed}.json"
    if report.exists():
        return json.loads(report.read_text())
    onnx = ckpt if ckpt.suffix == ".onnx" else out_dir / f"{ckpt.stem}.onnx"
    if not onnx.exists():
        export_checkpoint(str(ckpt), str(onnx))
    cmd = [
        slung,
        "eval",
        "--policy",
        str(onnx),
        "--episodes",
        str(episodes),
        "--seed",
        str(seed),
        "--json",
        str(report),
    ]
    if task is not None:
        cmd += ["--task", task]
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{ckpt}: `{' '.join(cmd)}` failed (exit {done.returncode}):\n{done.stderr.strip()}")
    return json.loads(report.read_text())


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _rank_key(rep: dict[str, Any]) -> tuple:
    first = (rep.get("first_lap_s") or {}).get("best")
    return (-rep.get("episodes_with_3_laps_no_crash", 0), rep.get("crashes", 0), first if first is not None else 1e9)


def main(argv: list[str] | None = None) -> list[tuple[int, dict[str, Any]]]:
    p = argparse.ArgumentParser(prog="python -m slung_train.scan", description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="run directory holding model_N.pt checkpoints (or es_N.onnx policies)")
    p.add_argument("--every", type=int, default=100, help="evaluate iterations that are multiples of this")
    p.add_argument("--from", dest="start", type=int, default=0, help="first iteration to evaluate")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--task", default=None, help="evaluate on this task instead of the one in the policy")
    p.add_argument(
        "--slung", default=None, help="path of the slung binary (default: $SLUNG_BIN, else the release build)"
    )
    p.add_argument("--best", action="store_true", help="end with the best checkpoint by the ranking above")
    args = p.parse_args(argv)
    if args.every <= 0:
        raise SystemExit("--every must be positive")
    run = Path(args.run)
    ckpts = _checkpoints(run, args.every, args.start)
    if not ckpts:
        raise SystemExit(f"{run}: no model_N.pt or es_N.onnx with N ≥ {args.start} and N % {args.every} == 0")
    slung = _slung_binary(args.slung)
    print(
        f"{'iteration':>9} {'crashes':>7} {'3 clean':>7} {'laps':>5} {'gates':>6} "
        f"{'first best':>10} {'first mean':>10} {'lap best':>8} {'lap mean':>8}"
    )
    results = []
    for it, ckpt in ckpts:
        rep = evaluate(ckpt, run / "scan", slung, args.episodes, args.seed, args.task)
        results.append((it, rep))
        first = rep.get("first_lap_s") or {}
        lap = rep.get("lap_time_s") or {}
        print(
            f"{it:>9} {rep.get('crashes', 0):>7} {rep.get('episodes_with_3_laps_no_crash', 0):>7} "
            f"{rep.get('laps', 0):>5} "
            f"{rep.get('gates_passed', 0):>6} {_fmt(first.get('best')):>10} {_fmt(first.get('mean')):>10} "
            f"{_fmt(lap.get('best')):>8} {_fmt(lap.get('mean')):>8}",
            flush=True,
        )
    if args.best:
        it, rep = min(results, key=lambda r: _rank_key(r[1]))
        print(f"best: {dict(ckpts)[it]}")
    return results


if __name__ == "__main__":
    main()
