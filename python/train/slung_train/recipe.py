"""Training recipes: every stage of a policy, its selection and its export, from one file, run
unattended, resumable and deterministic.

    python -m slung_train.recipe hover1 --out runs/recipes/hover1 --export policies/hover1.onnx
    slung train --recipe hover1            # the same through the CLI

A recipe (`policies/recipes/NAME/recipe.toml`, or any path; format in `policies/recipes/README.md`)
lists PPO stages, each a task (an overlay, relative to the recipe's directory, or a built-in
name), a start (`scratch`, an earlier stage to resume, or `init:STAGE` to warm-start from) and
the options of `python -m slung_train.train`; then a selection rule that evaluates candidate
checkpoints with `slung eval` on validation seeds (1000-1999, the only eval seeds selection may
fly) and picks one; optionally an ES stage (`[es]`, `python -m slung_train.es`) then searches the
weights of the pick (or of the candidate its `start` rule chooses from the same validation table),
scored on validation starts only, and the same selection picks among the pick, that start and
the ES exports; the pick is exported as the recipe's policy. The file format is
`slung_train.recipe_file`.

**Segments.** A stage runs as segments of `segment` iterations, each one `python -m
slung_train.train --resume` call from the previous segment's checkpoint, with the seed
`seed + k` for segment k (the env's random streams of that segment; training-mode streams). So
an uninterrupted run and one killed at any point and restarted run the same calls on the same
inputs: the second gives the same checkpoints and the same policy bit for bit, and a kill loses
at most the segment it interrupted. A segment is done when its last checkpoint exists
(checkpoints are written atomically); the selection's evaluations are kept as JSON and reused.
The ES stage saves its state every generation and resumes from it (a kill loses at most one
generation); it is as deterministic as the PPO stages.

**Log.** `OUT/recipe_log.json` holds, per stage, the wall time and where a PPO iteration spent it
(env step, policy inference and rollout bookkeeping, update), the selection's table and the
pick; `OUT/recipe.log` is the same as text. Both are rewritten after every segment.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from slung_train import binary
from slung_train.checkpoint import atomic_write_text
from slung_train.recipe_file import (  # noqa: F401 - re-exported: the recipe API in one module
    RACE_TARGET_CLEAN,
    ROOT,
    RULES,
    VALIDATION_SEEDS,
    Es,
    EsStart,
    Plan,
    Recipe,
    RecipeError,
    Select,
    Stage,
    _train_argv,
    candidates,
    es_candidates,
    es_start,
    load,
    plan,
    segment_count,
)
from slung_train.train import cli as train_cli


def checkpoint(out: Path, stage: str, it: int) -> Path:
    """The checkpoint of `stage` after iteration `it`."""
    return out / stage / f"model_{it}.pt"


def slung_binary() -> str:
    """The `slung` binary (`slung_train.binary.find`); exits naming where it looked."""
    try:
        return str(binary.find())
    except binary.BinaryNotFound as e:
        raise SystemExit(str(e)) from None


def _summarize_eval(rep: dict[str, Any]) -> dict[str, Any]:
    keep = ["episodes", "crashes", "clean_fraction"]
    row = {k: rep[k] for k in keep if k in rep}
    for k in ("final_position_error_m", "first_lap_s", "lap_time_s"):
        if isinstance(rep.get(k), dict):
            row[k] = {m: rep[k].get(m) for m in ("median", "p10", "p90")}
    if "compressed_fraction" in rep:
        row["compressed_fraction"] = rep["compressed_fraction"]
    for k in ("link_tension_n", "payload_accel_mps2"):
        if isinstance(rep.get(k), dict):
            row[k] = {m: rep[k].get(m) for m in ("p50", "p99")}
    return row


# ---------------------------------------------------------------------------------------------
# The run


class Runner:
    """Runs a recipe into `out`, resuming whatever is there."""

    def __init__(self, recipe: Recipe, out: Path, slung: str | None = None) -> None:
        self.recipe = recipe
        self.out = out
        self._slung = slung
        self.plan = plan(recipe)
        self.log_path = out / "recipe_log.json"
        self.log: dict[str, Any] = {
            "recipe": str(recipe.path),
            "budget_s": recipe.budget_s,
            "segment": recipe.segment,
            "stages": {},
            "select": None,
        }
        if self.log_path.exists():
            old = json.loads(self.log_path.read_text())
            if old.get("recipe") == self.log["recipe"]:
                self.log["stages"] = old.get("stages", {})
                self.log["select"] = old.get("select")
                if recipe.es is not None and old.get("es"):
                    self.log["es"] = old["es"]

    def slung(self) -> str:
        if self._slung is None:
            self._slung = slung_binary()
        return self._slung

    def start_checkpoint(self, st: Stage, k: int) -> str | None:
        if k > 0:
            return str(checkpoint(self.out, st.name, self.plan.ends[st.name][k - 1]))
        if st.start == "scratch":
            return None
        parent = st.start.removeprefix("init:")
        return str(checkpoint(self.out, parent, self.plan.ends[parent][-1]))

    def run_segment(self, st: Stage, k: int) -> None:
        """Runs segment `k` of `st` in this process (`python -m slung_train.train`'s `main`, with
        its output in `OUT/STAGE/segment_K.log`): a fresh process per segment would spend ~10 s
        importing torch, rsl-rl and onnx each time. `train` seeds torch and NumPy itself, so a
        segment's result does not depend on what ran before it in the process (the kill-and-resume
        test holds this)."""
        argv = _train_argv(st, k, self.recipe.segment, self.out / st.name, self.start_checkpoint(st, k))
        log_file = self.out / st.name / f"segment_{k:03d}.log"
        log_file.parent.mkdir(parents=True, exist_ok=True)
        print(
            f"[{st.name} {k + 1}/{segment_count(st, self.recipe.segment)}] "
            f"python -m slung_train.train {shlex.join(argv)}",
            flush=True,
        )
        t0 = time.perf_counter()
        failure = None
        with open(log_file, "w") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
            try:
                train_cli.main(argv)
            except SystemExit as e:  # train's own refusals name what is wrong
                failure = str(e)
            except Exception as e:  # noqa: BLE001 - reported with the log, not swallowed
                traceback.print_exc()
                failure = f"{type(e).__name__}: {e}"
        wall = time.perf_counter() - t0
        if failure is not None:
            tail = log_file.read_text().strip().splitlines()[-15:]
            raise SystemExit(
                f"stage {st.name}, segment {k + 1}: training failed ({failure}); log {log_file}:\n" + "\n".join(tail)
            )
        summary = json.loads((self.out / st.name / "train_summary.json").read_text())
        rec = self.log["stages"].setdefault(st.name, {"segments": {}})
        rec["segments"][str(k)] = {
            "wall_s": wall,
            "iterations": summary["iterations"],
            "train_wall_s": summary["wall_time_s"],
            "collect_s": summary["collect_time_s"],
            "learn_s": summary["learn_time_s"],
            "env_step_s": summary["env_step_time_s"],
            "mean_reward": summary["mean_reward"],
        }
        self.write_log()

    def run_stages(self) -> None:
        for st in self.recipe.stages:
            ends = self.plan.ends[st.name]
            for k, end in enumerate(ends):
                if checkpoint(self.out, st.name, end).exists():
                    continue
                self.run_segment(st, k)
                if not checkpoint(self.out, st.name, end).exists():
                    raise SystemExit(
                        f"stage {st.name}, segment {k + 1}: no {checkpoint(self.out, st.name, end)} after training"
                    )

    def evaluate(self, stage: str, it: int) -> dict[str, Any]:
        """The selection's eval of checkpoint `it` of `stage` (exported to OUT/select first)."""
        from slung_train.export import export_checkpoint

        sel = self.recipe.select
        d = self.out / "select"
        d.mkdir(parents=True, exist_ok=True)
        onnx = d / f"{stage}_{it}.onnx"
        report = d / f"{stage}_{it}.e{sel.episodes}.s{sel.seed}.json"
        if not report.exists() and not onnx.exists():
            tmp = d / f".{onnx.name}.part.onnx"
            export_checkpoint(checkpoint(self.out, stage, it), tmp)
            os.replace(tmp, onnx)
        return self.evaluate_policy(onnx, report)

    def evaluate_policy(self, onnx: Path, report: Path, episodes: int | None = None) -> dict[str, Any]:
        """`slung eval` of `onnx` with the selection's settings (`episodes` episodes if given),
        kept as `report` and reused."""
        sel = self.recipe.select
        if report.exists():
            return json.loads(report.read_text())
        n = episodes or sel.episodes
        cmd = [
            self.slung(),
            "eval",
            "--policy",
            str(onnx),
            "--episodes",
            str(n),
            "--seed",
            str(sel.seed),
            "--threads",
            "1",
            "--json",
            str(report) + ".part",
        ]
        for o in sel.overrides:
            cmd += ["--set", o]
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if done.returncode != 0:
            raise SystemExit(f"select: `{shlex.join(cmd)}` failed (exit {done.returncode}):\n{done.stderr.strip()}")
        os.replace(str(report) + ".part", report)
        return json.loads(report.read_text())

    def select(self) -> tuple[str, int]:
        sel = self.recipe.select
        t0 = time.perf_counter()
        rows = []
        for stage, it in candidates(self.recipe, self.plan):
            rep = self.evaluate(stage, it)
            rows.append({"stage": stage, "iteration": it, **_summarize_eval(rep), "_key": RULES[sel.rule](rep)})
        best = min(range(len(rows)), key=lambda i: rows[i]["_key"])
        for r in rows:
            r.pop("_key")
        prev = self.log.get("select") or {}
        self.log["select"] = {
            "rule": sel.rule,
            "seed": sel.seed,
            "episodes": sel.episodes,
            "overrides": sel.overrides,
            "candidates": rows,
            "chosen": {"stage": rows[best]["stage"], "iteration": rows[best]["iteration"]},
            "wall_s": prev.get("wall_s", 0.0) + time.perf_counter() - t0,
        }
        self.write_log()
        return rows[best]["stage"], rows[best]["iteration"]

    def write_log(self) -> None:
        total = 0.0
        for _name, rec in self.log["stages"].items():
            segs = rec["segments"].values()
            its = sum(s["iterations"] for s in segs)
            rec["wall_s"] = sum(s["wall_s"] for s in segs)
            rec["iterations"] = its
            if its:
                env = sum(s["env_step_s"] for s in segs)
                collect = sum(s["collect_s"] for s in segs)
                learn = sum(s["learn_s"] for s in segs)
                rec["per_iteration_s"] = {
                    "total": rec["wall_s"] / its,
                    "env_step": env / its,
                    "inference_and_rollout": (collect - env) / its,
                    "update": learn / its,
                    "process_start_and_io": (rec["wall_s"] - collect - learn) / its,
                }
            total += rec["wall_s"]
        sel = self.log.get("select") or {}
        total += sel.get("wall_s", 0.0)
        es = self.log.get("es") or {}
        total += es.get("wall_s", 0.0) + (es.get("select") or {}).get("wall_s", 0.0)
        self.log["wall_s"] = total
        atomic_write_text(self.log_path, json.dumps(self.log, indent=2) + "\n")
        atomic_write_text(self.out / "recipe.log", format_log(self.log))

    def run_es(self, init: Path) -> None:
        """Runs the ES stage from `init` (the PPO pick, or the start `[es] start` chose) into
        OUT/es (`python -m slung_train.es`'s `main` in this process, output appended to
        OUT/es/es.log); it resumes from its state (written every generation), so a kill loses
        at most one generation."""
        from slung_train import es as es_cli

        es = self.recipe.es
        assert es is not None
        d = self.out / "es"
        if (d / f"es_{es.generations}.onnx").exists():
            self._log_es(d, 0.0)
            return
        d.mkdir(parents=True, exist_ok=True)
        argv = [
            str(init),
            "--out",
            str(d),
            "--generations",
            str(es.generations),
            "--seed",
            str(es.seed),
            "--export-every",
            str(es.every),
            *es.argv(),
        ]
        if es.threads > 1:
            argv += ["--threads", str(es.threads)]
        print(f"[es] python -m slung_train.es {shlex.join(argv)}", flush=True)
        log_file = d / "es.log"
        t0 = time.perf_counter()
        failure = None
        with open(log_file, "a") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
            try:
                es_cli.main(argv)
            except SystemExit as e:
                failure = str(e)
            except Exception as e:  # noqa: BLE001 - reported with the log, not swallowed
                traceback.print_exc()
                failure = f"{type(e).__name__}: {e}"
        self._log_es(d, time.perf_counter() - t0)
        if failure is not None:
            tail = log_file.read_text().strip().splitlines()[-15:]
            raise SystemExit(f"es: failed ({failure}); log {log_file}:\n" + "\n".join(tail))

    def _log_es(self, d: Path, wall: float) -> None:
        """Adds `wall` [s] to the ES stage's wall time and its generations' count and times
        (from OUT/es/log.jsonl) to the log. A stage whose run this runner did not time (its
        directory assembled from another run) counts its generations' own times."""
        rec = self.log.setdefault("es", {})
        gens: dict[int, float] = {}
        if (d / "log.jsonl").exists():
            for line in (d / "log.jsonl").read_text().splitlines():
                row = json.loads(line)
                gens[row["generation"]] = row["wall_s"]  # a generation replayed after a kill: its last run
        rec["generations"] = len(gens)
        rec["generation_wall_s"] = sum(gens.values())
        rec["per_generation_s"] = rec["generation_wall_s"] / len(gens) if gens else None
        rec["wall_s"] = rec.get("wall_s", 0.0) + wall
        if rec["wall_s"] == 0.0:
            rec["wall_s"] = rec["generation_wall_s"]
        self.write_log()

    def select_es(self, pick: tuple[str, int], start: tuple[str, int]) -> Path:
        """Picks among the PPO pick, the ES stage's start (when another checkpoint) and the ES
        stage's exports by the recipe's `[select]`."""
        sel = self.recipe.select
        es = self.recipe.es
        assert es is not None
        t0 = time.perf_counter()
        d = self.out / "es"
        episodes = es.episodes or sel.episodes
        pool = [
            (
                stage,
                it,
                self.out / "select" / f"{stage}_{it}.onnx",
                self.out / "select" / f"{stage}_{it}.e{episodes}.s{sel.seed}.json",
            )
            for stage, it in dict.fromkeys([pick, start])
        ]
        for g in es_candidates(es):
            pool.append(("es", g, d / f"es_{g}.onnx", d / f"es_{g}.e{episodes}.s{sel.seed}.json"))
        rows = []
        for name, n, onnx, report in pool:
            rep = self.evaluate_policy(onnx, report, episodes)
            rows.append({"stage": name, "iteration": n, **_summarize_eval(rep), "_key": RULES[sel.rule](rep)})
        best = min(range(len(rows)), key=lambda i: rows[i]["_key"])
        for r in rows:
            r.pop("_key")
        rec = self.log.setdefault("es", {})
        prev = rec.get("select") or {}
        rec["init"] = {"stage": start[0], "iteration": start[1]}
        rec["select"] = {
            "episodes": episodes,
            "candidates": rows,
            "chosen": {"stage": rows[best]["stage"], "iteration": rows[best]["iteration"]},
            "wall_s": prev.get("wall_s", 0.0) + time.perf_counter() - t0,
        }
        self.write_log()
        return pool[best][2]

    def run(self, export: Path) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        self.run_stages()
        stage, it = self.select()
        chosen = self.out / "select" / f"{stage}_{it}.onnx"
        if self.recipe.es is not None:
            start = es_start(self.recipe.es.start, self.log["select"]["candidates"], (stage, it))
            self.run_es(self.out / "select" / f"{start[0]}_{start[1]}.onnx")
            chosen = self.select_es((stage, it), start)
        export.parent.mkdir(parents=True, exist_ok=True)
        if export.resolve() != chosen.resolve():
            tmp = export.parent / f".{export.name}.part"
            shutil.copyfile(chosen, tmp)
            os.replace(tmp, export)
        self.log["policy"] = str(export)
        self.write_log()
        print(format_log(self.log), end="")
        return export


def _candidate_lines(rows: list[dict[str, Any]], chosen: dict[str, Any]) -> list[str]:
    lines = []
    for r in rows:
        if "final_position_error_m" in r:
            med = r["final_position_error_m"]["median"]
            desc = f"crashes {r['crashes']}, median error " + ("-" if med is None else f"{med:.4f} m")
        else:
            first = (r.get("first_lap_s") or {}).get("median")
            desc = f"clean {r.get('clean_fraction', 0):.3f}, crashes {r['crashes']}, first lap median " + (
                "-" if first is None else f"{first:.3f} s"
            )
        mark = " <- chosen" if (r["stage"], r["iteration"]) == (chosen["stage"], chosen["iteration"]) else ""
        lines.append(f"  {r['stage']} {r['iteration']}: {desc}{mark}")
    return lines


def format_log(log: dict[str, Any]) -> str:
    """The recipe log as text: per stage wall time and per-iteration split, the selection."""
    lines = [f"recipe {log['recipe']}: {log.get('wall_s', 0.0):.0f} s of {log['budget_s']:.0f} s budget"]
    lines.append(
        f"{'stage':<14} {'iters':>6} {'wall s':>8} {'s/iter':>7} {'env':>7} {'infer':>7} {'update':>7} {'start':>7}"
    )
    for name, rec in log["stages"].items():
        pi = rec.get("per_iteration_s")
        if not pi:
            continue
        lines.append(
            f"{name:<14} {rec['iterations']:>6} {rec['wall_s']:>8.1f} {pi['total']:>7.3f} {pi['env_step']:>7.3f} "
            f"{pi['inference_and_rollout']:>7.3f} {pi['update']:>7.3f} {pi['process_start_and_io']:>7.3f}"
        )
    sel = log.get("select")
    if sel:
        lines.append(
            f"select ({sel['rule']}, {sel['episodes']} episodes, seed {sel['seed']}"
            f"{', ' + ' '.join(sel['overrides']) if sel['overrides'] else ''}): {sel['wall_s']:.1f} s"
        )
        lines += _candidate_lines(sel["candidates"], sel["chosen"])
    es = log.get("es")
    if es:
        per = es.get("per_generation_s")
        init = es.get("init")
        lines.append(
            f"es{' from ' + init['stage'] + ' ' + str(init['iteration']) if init else ''}: "
            f"{es.get('generations', 0)} generations, {es.get('wall_s', 0.0):.1f} s"
            f"{f', {per:.2f} s per generation' if per else ''}"
        )
        if es.get("select"):
            n = es["select"].get("episodes")
            lines.append(f"select after es{f' ({n} episodes)' if n else ''}: {es['select']['wall_s']:.1f} s")
            lines += _candidate_lines(es["select"]["candidates"], es["select"]["chosen"])
    if log.get("policy"):
        lines.append(f"policy: {log['policy']}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m slung_train.recipe", description=__doc__.split("\n\n")[0])
    p.add_argument("recipe", help="a policy name (policies/recipes/NAME/recipe.toml) or a recipe .toml")
    p.add_argument("--out", default=None, help="run directory (default runs/recipes/NAME); rerun to resume")
    p.add_argument("--export", default=None, help="where the chosen policy goes (default OUT/policy.onnx)")
    p.add_argument("--dry-run", action="store_true", help="print the plan (segments, candidates) and exit")
    args = p.parse_args(argv)
    try:
        recipe = load(args.recipe)
    except RecipeError as e:
        raise SystemExit(f"recipe: {e}") from None
    name = recipe.path.parent.name if recipe.path.name == "recipe.toml" else recipe.path.stem
    out = Path(args.out) if args.out else ROOT / "runs" / "recipes" / name
    if args.dry_run:
        pl = plan(recipe)
        for st in recipe.stages:
            print(f"{st.name}: {st.iterations} iterations from {st.start}, checkpoints {pl.ends[st.name]}")
        print("candidates:", ", ".join(f"{s} {i}" for s, i in candidates(recipe, pl)))
        if recipe.es is not None:
            es_start = recipe.es.start
            frm = (
                "the pick"
                if es_start is None or es_start.rule == "pick"
                else f"the fastest candidate >= {es_start.min_clean:g} clean on validation (else the pick)"
            )
            print(
                f"es: {recipe.es.generations} generations from {frm}, python -m slung_train.es "
                f"{shlex.join(recipe.es.argv())}; candidates: the pick, the start and generations "
                f"{', '.join(map(str, es_candidates(recipe.es)))}, "
                f"{recipe.es.episodes or recipe.select.episodes} episodes each"
            )
        return 0
    export = Path(args.export) if args.export else out / "policy.onnx"
    Runner(recipe, out).run(export)
    return 0


if __name__ == "__main__":
    sys.exit(main())
