"""The recipe file format (`policies/recipes/README.md`): its stages, selection and ES stage as
checked dataclasses, the segment plan and the selection rules. `slung_train.recipe` runs them.

    from slung_train.recipe_file import load, plan
    r = load("race1")                 # policies/recipes/race1/recipe.toml, checked
    plan(r).ends["open"]              # the iteration of each segment's last checkpoint
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from slung_train.train import cli as train_cli

#: The repository root (recipes named by policy live in `policies/recipes/NAME/recipe.toml`).
ROOT = Path(os.environ.get("SLUNG_ROOT") or Path(__file__).resolve().parents[3])
#: Eval start seeds that selection may fly (`slung eval --seed`): the validation seeds.
VALIDATION_SEEDS = range(1000, 2000)
#: Train options the runner sets itself: a recipe that names one is refused.
RUNNER_OPTIONS = {
    "recipe",
    "task",
    "iterations",
    "out",
    "resume",
    "init-from",
    "seed",
    "save-interval",
    "export",
    "no-export",
}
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
    #: lap; if none has it, the "race" order; "race_physical": the candidates within the
    #: physical bounds (`is_physical`: links pushing in ≤ 1 % of steps, tension p99 ≤ 100 N)
    #: first, each group in the "race_target" order.
    rule: str
    #: `slung eval --set` overrides of the evaluation (e.g. a finer `sim.substeps`).
    overrides: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Es:
    """An evolution-strategies stage after the selection (`python -m slung_train.es`): it
    perturbs the selected policy's weights, each copy scored by deterministic flights from
    validation starts (eval seeds `start-seed + generation`, all inside 1000-1999), and the
    recipe's `[select]` then picks among its exports and the PPO pick."""

    #: ES generations in all.
    generations: int
    #: Export interval [generations]: the candidates are every `every`-th generation's weights
    #: and the last generation's.
    every: int
    #: Seed of the perturbations.
    seed: int
    #: `python -m slung_train.es` settings (`slung_train.es.EsConfig`'s fields, `-` for `_`),
    #: checked; `start-seed` defaults to the first validation seed.
    options: dict[str, Any]
    #: Episodes per candidate in the selection after the stage (on `[select]`'s seed, by its
    #: rule); None: `[select]`'s. A search that trades clearance for speed needs more than the
    #: PPO selection's to tell a 0.92 clean fraction from a 0.99 one.
    episodes: int | None = None
    #: Threads for the stage's flights and its population's actions (`python -m slung_train.es
    #: --threads`); the result is the same bits for any number (tested), only the wall time
    #: changes. 1: the stage uses one core, like the PPO stages.
    threads: int = 1
    #: `"key.path=value"` overrides of the task the stage's flights fly (`python -m
    #: slung_train.es --set`; e.g. `task.race.train_gate_margin_m=0.05` with `openings = "train"`:
    #: a pass within 5 cm of a frame counts as a crash). The exports keep the start's own task.
    overrides: list[str] = field(default_factory=list)
    #: Which checkpoint the stage starts from (`EsStart`); None: the selection's pick.
    start: EsStart | None = None

    def argv(self) -> list[str]:
        """The settings as `python -m slung_train.es` arguments."""
        out: list[str] = []
        for key, value in self.options.items():
            out += [f"--{key}", str(value)]
        for o in self.overrides:
            out += ["--set", o]
        return out


@dataclass(frozen=True)
class EsStart:
    """The ES stage's start, chosen by a rule on the selection's validation table (`[select]`'s
    candidates, evaluated on its seed): with rule "fastest", the candidate with the smallest
    median first lap among those whose clean fraction is ≥ `min_clean` (ties: the earlier); if
    none reaches it, the selection's pick. A search through shrunk openings can make a fast
    checkpoint that grazes the frames clean, where the pick is clean on a slower line."""

    #: "pick" (the selection's pick) or "fastest".
    rule: str
    #: The clean fraction [0, 1] a "fastest" start needs on validation.
    min_clean: float = 0.0


#: `EsStart` rules.
ES_START_RULES = ("pick", "fastest")

#: The `[es]` table's fields.
ES_FIELDS = {"generations", "every", "seed", "options", "episodes", "threads", "set", "start"}


def _load_es_start(raw: Any, where: str) -> EsStart | None:
    if raw is None:
        return None
    _expect(isinstance(raw, dict), where, '`start` must be a table, e.g. { rule = "fastest", min-clean = 0.85 }')
    _table(raw, {"rule", "min-clean"}, f"{where}: start")
    rule = raw.get("rule")
    _expect(rule in ES_START_RULES, where, f"`start.rule` must be one of {', '.join(ES_START_RULES)}, got {rule!r}")
    min_clean = raw.get("min-clean", 0.0)
    _expect(
        isinstance(min_clean, (int, float)) and not isinstance(min_clean, bool) and 0.0 <= min_clean <= 1.0,
        where,
        f"`start.min-clean` must be a fraction in [0, 1], got {min_clean!r}",
    )
    _expect(rule == "fastest" or "min-clean" not in raw, where, '`start.min-clean` goes with rule "fastest"')
    return EsStart(rule, float(min_clean))


def _load_es(raw: Any, where: str) -> Es:
    from slung_train.es import EsConfig  # numpy and the simulator: only for a recipe with [es]

    _expect(isinstance(raw, dict), where, "must be a table")
    _table(raw, ES_FIELDS, where)
    generations = raw.get("generations")
    _expect(isinstance(generations, int) and generations >= 1, where, "`generations` must be a whole number ≥ 1")
    every = raw.get("every", generations)
    _expect(
        isinstance(every, int) and 1 <= every <= generations, where, "`every` must be a whole number in 1..generations"
    )
    seed = raw.get("seed", 0)
    _expect(isinstance(seed, int) and seed >= 0, where, "`seed` must be a whole number ≥ 0")
    episodes = raw.get("episodes")
    _expect(
        episodes is None or (isinstance(episodes, int) and not isinstance(episodes, bool) and episodes >= 1),
        where,
        "`episodes` must be a whole number ≥ 1",
    )
    threads = raw.get("threads", 1)
    _expect(
        isinstance(threads, int) and not isinstance(threads, bool) and threads >= 1,
        where,
        "`threads` must be a whole number ≥ 1",
    )
    options = dict(raw.get("options", {}))
    _expect(isinstance(raw.get("options", {}), dict), where, "`options` must be a table of ES settings")
    fields = EsConfig.__dataclass_fields__
    allowed = {f.replace("_", "-") for f in fields}
    for key, value in options.items():
        _expect(key in allowed, where, f"`{key}` is not an ES setting (allowed: {', '.join(sorted(allowed))})")
        want = type(fields[key.replace("-", "_")].default)
        accepted = (int, float) if want is float else (want,)  # an integer is a float's value too
        ok = isinstance(value, accepted) and not isinstance(value, bool)
        _expect(ok, where, f"`{key}` must be {want.__name__}, got {value!r}")
    options.setdefault("start-seed", VALIDATION_SEEDS.start)
    cfg = EsConfig(**{k.replace("-", "_"): v for k, v in options.items()})
    try:
        cfg.validate()
    except ValueError as e:
        raise RecipeError(f"{where}: {e}") from None
    last = cfg.start_seed + generations - 1
    _expect(
        cfg.start_seed in VALIDATION_SEEDS and last in VALIDATION_SEEDS,
        where,
        f"the flights' starts (eval seeds start-seed .. start-seed + generations - 1 = {cfg.start_seed}..{last}) "
        f"must be validation seeds ({VALIDATION_SEEDS.start}-{VALIDATION_SEEDS.stop - 1})",
    )
    overrides = raw.get("set", [])
    _expect(
        isinstance(overrides, list) and all(isinstance(o, str) and "=" in o for o in overrides),
        where,
        '`set` must be a list of "key.path=value" strings',
    )
    start = _load_es_start(raw.get("start"), where)
    return Es(generations, every, seed, options, episodes, threads, list(overrides), start)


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
    #: An ES stage after the selection, or None.
    es: Es | None = None


def _expect(cond: object, where: str, msg: str) -> None:
    """Raises `RecipeError` "`where`: `msg`" unless `cond` is truthy."""
    if not cond:
        raise RecipeError(f"{where}: {msg}")


def _table(raw: dict[str, Any], allowed: set[str], where: str) -> None:
    for key in raw:
        _expect(key in allowed, where, f"unknown field `{key}` (allowed: {', '.join(sorted(allowed))})")


def _train_actions() -> dict[str, argparse.Action]:
    parser = train_cli.build_parser()
    return {
        a.option_strings[0][2:]: a for a in parser._actions if a.option_strings and a.option_strings[0].startswith("--")
    }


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
    _table(raw, {"description", "budget_s", "segment", "defaults", "stage", "select", "es"}, where)
    segment = raw.get("segment", 50)
    _expect(isinstance(segment, int) and segment >= 1, f"{where}: segment", "must be a whole number ≥ 1")
    budget = raw.get("budget_s")
    if not (isinstance(budget, (int, float)) and budget > 0):
        raise RecipeError(f"{where}: budget_s: must be a positive number of seconds")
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
        _expect(
            isinstance(name, str) and name.replace("-", "").replace("_", "").isalnum(),
            sw,
            "needs a `name` (letters, digits, - and _)",
        )
        sw = f"{where}: stage {name}"
        _expect(name not in {s.name for s in stages} and name != "select", sw, "name used twice (or reserved: select)")
        _expect(
            isinstance(st.get("task"), str), sw, "needs a `task` (a built-in name or a .toml relative to the recipe)"
        )
        start = st.get("from", "scratch")
        known = {s.name for s in stages}
        _expect(
            start == "scratch" or start in known or (start.startswith("init:") and start[5:] in known),
            sw,
            f"`from` must be scratch, an earlier stage ({', '.join(known) or 'none yet'}) or init:STAGE, got {start!r}",
        )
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
    if not isinstance(sel, dict):
        raise RecipeError(f"{where}: needs a [select] table")
    sw = f"{where}: [select]"
    _table(sel, {"stages", "every", "episodes", "seed", "rule", "overrides"}, sw)
    names = {s.name for s in stages}
    sel_stages = sel.get("stages", [stages[-1].name])
    _expect(
        isinstance(sel_stages, list) and sel_stages and all(s in names for s in sel_stages),
        sw,
        f"`stages` must list stages of the recipe ({', '.join(names)})",
    )
    every = sel.get("every", segment)
    _expect(
        isinstance(every, int) and every >= segment and every % segment == 0,
        sw,
        f"`every` must be a multiple of segment ({segment})",
    )
    episodes = sel.get("episodes", 50)
    _expect(isinstance(episodes, int) and episodes >= 1, sw, "`episodes` must be a whole number ≥ 1")
    seed = sel.get("seed", 1000)
    _expect(
        isinstance(seed, int) and seed in VALIDATION_SEEDS,
        sw,
        f"`seed` must be a validation seed ({VALIDATION_SEEDS.start}-{VALIDATION_SEEDS.stop - 1}), got {seed!r}",
    )
    rule = sel.get("rule")
    if not isinstance(rule, str) or rule not in RULES:
        raise RecipeError(f"{sw}: `rule` must be one of {', '.join(RULES)}, got {rule!r}")
    overrides = sel.get("overrides", [])
    _expect(
        isinstance(overrides, list) and all(isinstance(o, str) and "=" in o for o in overrides),
        sw,
        '`overrides` must be a list of "key.path=value" strings',
    )
    description = raw.get("description", "")
    _expect(isinstance(description, str), f"{where}: description", "must be a string")
    es = _load_es(raw["es"], f"{where}: [es]") if "es" in raw else None
    return Recipe(
        path,
        description,
        float(budget),
        segment,
        stages,
        Select(sel_stages, every, episodes, seed, rule, overrides),
        es,
    )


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
    argv = [
        "--task",
        stage.task,
        "--iterations",
        str(segment_iterations(stage, segment, k)),
        "--seed",
        str(stage.seed + k),
        "--save-interval",
        str(NO_INTERMEDIATE_SAVES),
        "--no-export",
    ]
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


#: The physical bounds the `race_physical` rule asks of a candidate (issue 39): the fraction of
#: control steps with a link pushing, and the 99th percentile of the link tension [N] (3 x one
#: quad's 33.2 N thrust), both as `slung eval --json` reports them.
PHYSICAL_COMPRESSED_FRACTION = 0.01
PHYSICAL_TENSION_P99_N = 100.0


def is_physical(rep: dict[str, Any]) -> bool:
    """True when the eval report `rep` flies within the physical bounds: links pushing in at
    most `PHYSICAL_COMPRESSED_FRACTION` of the steps and a link tension p99 of at most
    `PHYSICAL_TENSION_P99_N` (a report without those figures is not physical)."""
    compressed = rep.get("compressed_fraction")
    p99 = (rep.get("link_tension_n") or {}).get("p99")
    return (
        compressed is not None
        and p99 is not None
        and compressed <= PHYSICAL_COMPRESSED_FRACTION
        and p99 <= PHYSICAL_TENSION_P99_N
    )


def _race_physical_key(rep: dict[str, Any]) -> tuple:
    return (0 if is_physical(rep) else 1, *_race_target_key(rep))


#: Selection rules: a sort key of a `slung eval --json` report (smallest wins; ties go to the
#: earlier candidate).
RULES = {"hover": _hover_key, "race": _race_key, "race_target": _race_target_key, "race_physical": _race_physical_key}


def es_candidates(es: Es) -> list[int]:
    """The generations whose weights the ES stage exports as candidates (every `every`-th and
    the last)."""
    gens = list(range(es.every, es.generations + 1, es.every))
    return gens if gens[-1] == es.generations else [*gens, es.generations]


def es_start(start: EsStart | None, table: list[dict[str, Any]], pick: tuple[str, int]) -> tuple[str, int]:
    """The ES stage's start (stage, iteration) by `start`'s rule, from the selection's table
    (rows with `stage`, `iteration`, `clean_fraction` and `first_lap_s.median`, as in the
    recipe log) and its `pick`."""
    if start is None or start.rule == "pick":
        return pick
    best: tuple[float, str, int] | None = None
    for r in table:
        first = (r.get("first_lap_s") or {}).get("median")
        if first is None or r.get("clean_fraction", 0.0) < start.min_clean:
            continue
        if best is None or first < best[0]:
            best = (first, r["stage"], r["iteration"])
    return pick if best is None else (best[1], best[2])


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
