"""Training recipes: every stage of a policy, its selection and its export, from one file, run
unattended, resumable and deterministic.

    python -m slung_train.recipe hover1 --out runs/recipes/hover1 --export policies/hover1.onnx
    slung train --recipe hover1            # the same through the CLI

A recipe (`policies/recipes/NAME/recipe.toml`, or any path; format in `policies/recipes/README.md`)
lists PPO stages, each a task (an overlay, relative to the recipe's directory, or a built-in
name), a start (`scratch`, an earlier stage to resume, or `init:STAGE` to warm-start from) and
the options of `python -m slung_train.train`; then a selection rule that evaluates candidate
checkpoints with `slung eval` on validation seeds (1000-1999, the only eval seeds selection may
fly) and picks one; the pick is exported as the recipe's policy.

**Segments.** A stage runs as segments of `segment` iterations, each one `python -m
slung_train.train --resume` call from the previous segment's checkpoint, with the seed
`seed + k` for segment k (the env's random streams of that segment; training-mode streams). So
an uninterrupted run and one killed at any point and restarted run the same calls on the same
inputs: the second gives the same checkpoints and the same policy bit for bit, and a kill loses
at most the segment it interrupted. A segment is done when its last checkpoint exists
(checkpoints are written atomically); the selection's evaluations are kept as JSON and reused.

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
import tomllib
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slung_train.checkpoint import atomic_write_text
from slung_train.train import cli as train_cli

#: The repository root (recipes named by policy live in `policies/recipes/NAME/recipe.toml`).
ROOT = Path(os.environ.get("SLUNG_ROOT") or Path(__file__).resolve().parents[3])
#: Eval start seeds that selection may fly (`slung eval --seed`): the validation seeds.
VALIDATION_SEEDS = range(1000, 2000)
#: Train options the runner sets itself: a recipe that names one is refused.
RUNNER_OPTIONS = {"recipe", "task", "iterations", "out", "resume", "init-from", "seed", "save-interval", "export", "no-export"}
#: Options that belong to a stage's first segment only (its start), dropped when a segment
#: resumes the stage's own previous one.
FIRST_SEGMENT_OPTIONS = {"reset-std", "grow-obs", "critic-warmup", "critic-warmup-lr"}
#: Options a recipe may not use: each segment would re-anchor to its own start.
REFUSED_OPTIONS = {"anchor-coef": "each segment would anchor to its own start, not the stage's"}
#: Options whose value is a file: a relative path is taken relative to the recipe's directory.
PATH_OPTIONS = {"demo"}
#: A checkpoint interval no segment reaches: checkpoints are written only at a segment's end
#: (and rsl-rl's iteration 0, which is also kept).
NO_INTERMEDIATE_SAVES = 1_000_000_000


class RecipeError(ValueError):
    """A recipe file that cannot be run; the message names the file and the field."""


@dataclass(frozen=True)
class Stage:
    """One PPO stage of a recipe."""

    #: Name: the stage's run directory `OUT/NAME`, and how later stages refer to it.
    name: str
    #: Task: a path relative to the recipe's directory (made absolute) or a built-in name.
    task: str
    #: "scratch", the name of an earlier stage (resume it: weights, optimizer, iteration count),
    #: or "init:NAME" (warm start from it: weights and normalizers; iterations count from 0).
    start: str
    #: PPO iterations of this stage.
    iterations: int
    #: Seed of the first segment; segment k uses `seed + k`.
    seed: int
    #: `python -m slung_train.train` options (flag name without `--` → value).
    options: dict[str, Any]


@dataclass(frozen=True)
class Select:
    """How the recipe picks its policy among the checkpoints of some stages."""

    #: Stages whose segment-end checkpoints are candidates (with `every`: those whose iteration
    #: within the stage is a multiple of it, and always the stage's last).
    stages: list[str]
    #: Candidate spacing in iterations (a multiple of the recipe's `segment`).
    every: int
    #: Episodes per candidate evaluation.
    episodes: int
    #: `slung eval --seed`: a validation seed (1000-1999).
    seed: int
    #: "hover": fewest crashes, then smallest median final error; "race": largest clean
    #: fraction, then fewest crashes, then smallest median first lap; "race_target": of the
    #: candidates with a clean fraction ≥ `RACE_TARGET_CLEAN` (0.95), the smallest median first
    #: lap; if none has it, the "race" order.
    rule: str
    #: `slung eval --set` overrides of the evaluation (e.g. a finer `sim.substeps`).
    overrides: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Recipe:
    """A parsed and checked recipe."""

    path: Path
    description: str
    #: The wall-time budget of the whole recipe on a 2-core machine [s]; reported against.
    budget_s: float
    #: Iterations per segment: the checkpoint interval, and the most a kill loses.
    segment: int
    stages: list[Stage]
    select: Select


def _expect(cond: bool, where: str, msg: str) -> None:
    if not cond:
        raise RecipeError(f"{where}: {msg}")


def _table(raw: dict[str, Any], allowed: set[str], where: str) -> None:
    for key in raw:
        _expect(key in allowed, where, f"unknown field `{key}` (allowed: {', '.join(sorted(allowed))})")


def _train_actions() -> dict[str, argparse.Action]:
    parser = train_cli.build_parser()
    return {a.option_strings[0][2:]: a for a in parser._actions if a.option_strings and a.option_strings[0].startswith("--")}


def option_args(options: dict[str, Any], where: str) -> list[str]:
    """The command-line arguments of train `options` (flag → value): `true` gives the bare flag,
    a list gives the flag's values (or, for a repeatable flag such as `set`, the flag once per
    value). Raises `RecipeError` naming an unknown or misused flag."""
    actions = _train_actions()
    argv: list[str] = []
    for key, value in options.items():
        _expect(key in actions, where, f"`{key}` is not an option of python -m slung_train.train")
        _expect(key not in RUNNER_OPTIONS, where, f"`{key}` is set by the recipe runner, not in options")
        _expect(key not in REFUSED_OPTIONS, where, f"`{key}` cannot be used in a recipe: {REFUSED_OPTIONS.get(key)}")
        action = actions[key]
        flag = f"--{key}"
        if action.nargs == 0:
            _expect(value is True, where, f"`{key}` is a switch: write `{key} = true` or leave it out")
            argv.append(flag)
        elif isinstance(action, argparse._AppendAction):
            values = value if isinstance(value, list) else [value]
            for v in values:
                argv += [flag, str(v)]
        elif isinstance(value, list):
            _expect(action.nargs in ("+", "*"), where, f"`{key}` takes one value, not a list")
            argv += [flag, *(str(v) for v in value)]
        else:
            _expect(not isinstance(value, (dict, bool)), where, f"`{key}` takes a value, got {value!r}")
            argv += [flag, str(value)]
    return argv


def merge_options(defaults: dict[str, Any], own: dict[str, Any], base: Path) -> dict[str, Any]:
    """A stage's options: its own over the recipe's `[defaults]`, except that the `set`
    overrides of both apply (the defaults' first); file options (`PATH_OPTIONS`) made absolute
    against the recipe's directory `base`."""
    if not isinstance(own, dict):
        raise RecipeError(f"options must be a table, got {own!r}")
    merged = {**defaults, **own}
    if "set" in defaults and "set" in own:
        as_list = lambda v: v if isinstance(v, list) else [v]  # noqa: E731
        merged["set"] = as_list(defaults["set"]) + as_list(own["set"])
    for key in PATH_OPTIONS & merged.keys():
        if isinstance(merged[key], str):
            merged[key] = str((base / merged[key]).resolve())
    return merged


def _resolve_task(task: str, base: Path) -> str:
    candidate = base / task
    if task.endswith(".toml"):
        if not candidate.is_file():
            raise RecipeError(f"task {task}: no such file (relative to {base})")
        return str(candidate.resolve())
    return task  # a built-in name, checked when the env is built


def load(path_or_name: str) -> Recipe:
    """Reads and checks a recipe: a path to a `.toml` file, or a policy name whose recipe is
    `policies/recipes/NAME/recipe.toml`. Raises `RecipeError` naming the field at fault."""
    path = Path(path_or_name)
    if not path_or_name.endswith(".toml"):
        path = ROOT / "policies" / "recipes" / path_or_name / "recipe.toml"
    if not path.is_file():
        raise RecipeError(f"{path_or_name}: no recipe (looked for {path})")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise RecipeError(f"{path}: {e}") from None
    where = str(path)
    _table(raw, {"description", "budget_s", "segment", "defaults", "stage", "select"}, where)
    segment = raw.get("segment", 50)
    _expect(isinstance(segment, int) and segment >= 1, f"{where}: segment", "must be a whole number ≥ 1")
    budget = raw.get("budget_s")
    _expect(isinstance(budget, (int, float)) and budget > 0, f"{where}: budget_s", "must be a positive number of seconds")
    defaults = raw.get("defaults", {})
    _expect(isinstance(defaults, dict), f"{where}: defaults", "must be a table of train options")
    option_args(defaults, f"{where}: [defaults]")
    stages: list[Stage] = []
    raw_stages = raw.get("stage", [])
    _expect(isinstance(raw_stages, list) and raw_stages, where, "needs at least one [[stage]]")
    for i, st in enumerate(raw_stages):
        sw = f"{where}: stage {i + 1}"
        _table(st, {"name", "task", "from", "iterations", "seed", "options"}, sw)
        name = st.get("name")
        _expect(isinstance(name, str) and name.replace("-", "").replace("_", "").isalnum(), sw, "needs a `name` (letters, digits, - and _)")
        sw = f"{where}: stage {name}"
        _expect(name not in {s.name for s in stages} and name != "select", sw, "name used twice (or reserved: select)")
        _expect(isinstance(st.get("task"), str), sw, "needs a `task` (a built-in name or a .toml relative to the recipe)")
        start = st.get("from", "scratch")
        known = {s.name for s in stages}
        _expect(start == "scratch" or start in known or (start.startswith("init:") and start[5:] in known),
                sw, f"`from` must be scratch, an earlier stage ({', '.join(known) or 'none yet'}) or init:STAGE, got {start!r}")
        iterations = st.get("iterations")
        _expect(isinstance(iterations, int) and iterations >= 1, sw, "`iterations` must be a whole number ≥ 1")
        seed = st.get("seed", 0)
        _expect(isinstance(seed, int) and seed >= 0, sw, "`seed` must be a whole number ≥ 0")
        options = merge_options(defaults, st.get("options", {}), path.parent)
        option_args(options, f"{sw}: options")
        stage = Stage(name, _resolve_task(st["task"], path.parent), start, iterations, seed, options)
        for k in range(2):  # the first segment's and a later one's command lines must pass train's checks
            _check_train_argv(stage, k, segment, sw)
        stages.append(stage)
    sel = raw.get("select")
    _expect(isinstance(sel, dict), where, "needs a [select] table")
    sw = f"{where}: [select]"
    _table(sel, {"stages", "every", "episodes", "seed", "rule", "overrides"}, sw)
    names = {s.name for s in stages}
    sel_stages = sel.get("stages", [stages[-1].name])
    _expect(isinstance(sel_stages, list) and sel_stages and all(s in names for s in sel_stages), sw,
            f"`stages` must list stages of the recipe ({', '.join(names)})")
    every = sel.get("every", segment)
    _expect(isinstance(every, int) and every >= segment and every % segment == 0, sw,
            f"`every` must be a multiple of segment ({segment})")
    episodes = sel.get("episodes", 50)
    _expect(isinstance(episodes, int) and episodes >= 1, sw, "`episodes` must be a whole number ≥ 1")
    seed = sel.get("seed", 1000)
    _expect(isinstance(seed, int) and seed in VALIDATION_SEEDS, sw,
            f"`seed` must be a validation seed ({VALIDATION_SEEDS.start}-{VALIDATION_SEEDS.stop - 1}), got {seed!r}")
    rule = sel.get("rule")
    _expect(rule in RULES, sw, f"`rule` must be one of {', '.join(RULES)}, got {rule!r}")
    overrides = sel.get("overrides", [])
    _expect(isinstance(overrides, list) and all(isinstance(o, str) and "=" in o for o in overrides), sw,
            "`overrides` must be a list of \"key.path=value\" strings")
    description = raw.get("description", "")
    _expect(isinstance(description, str), f"{where}: description", "must be a string")
    return Recipe(path, description, float(budget), segment, stages, Select(sel_stages, every, episodes, seed, rule, overrides))


# ---------------------------------------------------------------------------------------------
# Segments


def segment_count(stage: Stage, segment: int) -> int:
    """Number of segments of `stage` (the last one may be shorter)."""
    return -(-stage.iterations // segment)


def segment_iterations(stage: Stage, segment: int, k: int) -> int:
    """Iterations of segment `k` of `stage`."""
    return min(segment, stage.iterations - k * segment)


def _train_argv(stage: Stage, k: int, segment: int, out: Path | None, start_ckpt: str | None) -> list[str]:
    options = dict(stage.options)
    if k > 0:
        for key in FIRST_SEGMENT_OPTIONS:
            options.pop(key, None)
    argv = ["--task", stage.task, "--iterations", str(segment_iterations(stage, segment, k)),
            "--seed", str(stage.seed + k), "--save-interval", str(NO_INTERMEDIATE_SAVES), "--no-export"]
    if out is not None:
        argv += ["--out", str(out)]
    if start_ckpt is not None:
        flag = "--init-from" if (k == 0 and stage.start.startswith("init:")) else "--resume"
        argv += [flag, start_ckpt]
    return argv + option_args(options, stage.name)


def _check_train_argv(stage: Stage, k: int, segment: int, where: str) -> None:
    if k >= segment_count(stage, segment):
        return
    needs_start = k > 0 or stage.start != "scratch"
    argv = _train_argv(stage, k, segment, None, "start.pt" if needs_start else None)
    try:
        args = train_cli.parse_args(argv)
        train_cli.validate(args)
    except SystemExit as e:
        raise RecipeError(f"{where}: segment {k + 1}: {e}") from None


@dataclass
class Plan:
    """Where each stage's segments start and end (iteration numbers of the checkpoints)."""

    #: stage name → iteration of its first segment's first iteration.
    first: dict[str, int]
    #: stage name → the iteration number of each segment's last checkpoint.
    ends: dict[str, list[int]]


def plan(recipe: Recipe) -> Plan:
    """The checkpoint iterations of every segment (a resumed stage counts on from its parent's)."""
    first: dict[str, int] = {}
    ends: dict[str, list[int]] = {}
    for st in recipe.stages:
        s0 = ends[st.start][-1] + 1 if st.start in ends else 0
        first[st.name] = s0
        e, acc = [], s0
        for k in range(segment_count(st, recipe.segment)):
            acc += segment_iterations(st, recipe.segment, k)
            e.append(acc - 1)
        ends[st.name] = e
    return Plan(first, ends)


def checkpoint(out: Path, stage: str, it: int) -> Path:
    """The checkpoint of `stage` after iteration `it`."""
    return out / stage / f"model_{it}.pt"


# ---------------------------------------------------------------------------------------------
# Selection


def _hover_key(rep: dict[str, Any]) -> tuple:
    med = rep["final_position_error_m"].get("median")
    return (rep["crashes"], med if med is not None else float("inf"))


def _race_key(rep: dict[str, Any]) -> tuple:
    first = (rep.get("first_lap_s") or {}).get("median")
    return (-rep["clean_fraction"], rep["crashes"], first if first is not None else float("inf"))


#: The clean fraction the `race_target` rule asks of a candidate before its speed counts (the
#: issue-23 target for a shipped race policy).
RACE_TARGET_CLEAN = 0.95


def _race_target_key(rep: dict[str, Any]) -> tuple:
    if rep["clean_fraction"] >= RACE_TARGET_CLEAN:
        first = (rep.get("first_lap_s") or {}).get("median")
        return (0, first if first is not None else float("inf"), rep["crashes"])
    return (1, *_race_key(rep))


#: Selection rules: a sort key of a `slung eval --json` report (smallest wins; ties go to the
#: earlier candidate).
RULES = {"hover": _hover_key, "race": _race_key, "race_target": _race_target_key}


def slung_binary() -> str:
    """The `slung` binary: `$SLUNG_BIN`, else the release build in the cargo target dir."""
    explicit = os.environ.get("SLUNG_BIN")
    if explicit:
        return explicit
    target = os.environ.get("CARGO_TARGET_DIR", str(Path.home() / ".cache" / "slung" / "target"))
    candidate = Path(target) / "release" / "slung"
    if candidate.exists():
        return str(candidate)
    found = shutil.which("slung")
    if found:
        return found
    raise SystemExit(f"no slung binary: build it (cargo build --release) or set SLUNG_BIN (looked at {candidate})")


def candidates(recipe: Recipe, p: Plan) -> list[tuple[str, int]]:
    """(stage, iteration) of every candidate checkpoint, in recipe order."""
    out = []
    for st in recipe.stages:
        if st.name not in recipe.select.stages:
            continue
        s0 = p.first[st.name]
        ends = p.ends[st.name]
        for i, it in enumerate(ends):
            if (it + 1 - s0) % recipe.select.every == 0 or i == len(ends) - 1:
                out.append((st.name, it))
    return out


def _summarize_eval(rep: dict[str, Any]) -> dict[str, Any]:
    keep = ["episodes", "crashes", "clean_fraction"]
    row = {k: rep[k] for k in keep if k in rep}
    for k in ("final_position_error_m", "first_lap_s", "lap_time_s"):
        if isinstance(rep.get(k), dict):
            row[k] = {m: rep[k].get(m) for m in ("median", "p10", "p90")}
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
        self.log: dict[str, Any] = {"recipe": str(recipe.path), "budget_s": recipe.budget_s, "segment": recipe.segment,
                                    "stages": {}, "select": None}
        if self.log_path.exists():
            old = json.loads(self.log_path.read_text())
            if old.get("recipe") == self.log["recipe"]:
                self.log["stages"] = old.get("stages", {})
                self.log["select"] = old.get("select")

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
        print(f"[{st.name} {k + 1}/{segment_count(st, self.recipe.segment)}] python -m slung_train.train {shlex.join(argv)}",
              flush=True)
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
            raise SystemExit(f"stage {st.name}, segment {k + 1}: training failed ({failure}); log {log_file}:\n" + "\n".join(tail))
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
                    raise SystemExit(f"stage {st.name}, segment {k + 1}: no {checkpoint(self.out, st.name, end)} after training")

    def evaluate(self, stage: str, it: int) -> dict[str, Any]:
        from slung_train.export import export_checkpoint

        sel = self.recipe.select
        d = self.out / "select"
        d.mkdir(parents=True, exist_ok=True)
        onnx = d / f"{stage}_{it}.onnx"
        report = d / f"{stage}_{it}.e{sel.episodes}.s{sel.seed}.json"
        if report.exists():
            return json.loads(report.read_text())
        if not onnx.exists():
            tmp = d / f".{onnx.name}.part.onnx"
            export_checkpoint(checkpoint(self.out, stage, it), tmp)
            os.replace(tmp, onnx)
        cmd = [self.slung(), "eval", "--policy", str(onnx), "--episodes", str(sel.episodes), "--seed", str(sel.seed),
               "--threads", "1", "--json", str(report) + ".part"]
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
            "rule": sel.rule, "seed": sel.seed, "episodes": sel.episodes, "overrides": sel.overrides,
            "candidates": rows, "chosen": {"stage": rows[best]["stage"], "iteration": rows[best]["iteration"]},
            "wall_s": prev.get("wall_s", 0.0) + time.perf_counter() - t0,
        }
        self.write_log()
        return rows[best]["stage"], rows[best]["iteration"]

    def write_log(self) -> None:
        total = 0.0
        for name, rec in self.log["stages"].items():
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
        self.log["wall_s"] = total
        atomic_write_text(self.log_path, json.dumps(self.log, indent=2) + "\n")
        atomic_write_text(self.out / "recipe.log", format_log(self.log))

    def run(self, export: Path) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        self.run_stages()
        stage, it = self.select()
        chosen = self.out / "select" / f"{stage}_{it}.onnx"
        export.parent.mkdir(parents=True, exist_ok=True)
        if export.resolve() != chosen.resolve():
            tmp = export.parent / f".{export.name}.part"
            shutil.copyfile(chosen, tmp)
            os.replace(tmp, export)
        self.log["policy"] = str(export)
        self.write_log()
        print(format_log(self.log), end="")
        return export


def format_log(log: dict[str, Any]) -> str:
    """The recipe log as text: per stage wall time and per-iteration split, the selection."""
    lines = [f"recipe {log['recipe']}: {log.get('wall_s', 0.0):.0f} s of {log['budget_s']:.0f} s budget"]
    lines.append(f"{'stage':<14} {'iters':>6} {'wall s':>8} {'s/iter':>7} {'env':>7} {'infer':>7} {'update':>7} {'start':>7}")
    for name, rec in log["stages"].items():
        pi = rec.get("per_iteration_s")
        if not pi:
            continue
        lines.append(f"{name:<14} {rec['iterations']:>6} {rec['wall_s']:>8.1f} {pi['total']:>7.3f} {pi['env_step']:>7.3f} "
                     f"{pi['inference_and_rollout']:>7.3f} {pi['update']:>7.3f} {pi['process_start_and_io']:>7.3f}")
    sel = log.get("select")
    if sel:
        lines.append(f"select ({sel['rule']}, {sel['episodes']} episodes, seed {sel['seed']}"
                     f"{', ' + ' '.join(sel['overrides']) if sel['overrides'] else ''}): {sel['wall_s']:.1f} s")
        for r in sel["candidates"]:
            if "final_position_error_m" in r:
                med = r["final_position_error_m"]["median"]
                desc = f"crashes {r['crashes']}, median error " + ("-" if med is None else f"{med:.4f} m")
            else:
                first = (r.get("first_lap_s") or {}).get("median")
                desc = f"clean {r.get('clean_fraction', 0):.3f}, crashes {r['crashes']}, first lap median " + \
                       ("-" if first is None else f"{first:.3f} s")
            mark = " <- chosen" if (r["stage"], r["iteration"]) == (sel["chosen"]["stage"], sel["chosen"]["iteration"]) else ""
            lines.append(f"  {r['stage']} {r['iteration']}: {desc}{mark}")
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
        return 0
    export = Path(args.export) if args.export else out / "policy.onnx"
    Runner(recipe, out).run(export)
    return 0


if __name__ == "__main__":
    sys.exit(main())
