"""The recipe runner's contracts (`slung_train.recipe`): a recipe run twice gives the same policy
bit for bit; killed at any point and rerun, it ends with the same checkpoints and policy as an
uninterrupted run, losing at most the segment it interrupted; selection flies validation seeds
only; bad recipes are refused naming the field."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from conftest import REPO, slung_bin

pytest.importorskip("slung", reason="the `slung` extension is not built")
from slung_train import recipe as rc
from slung_train import recipe_file  # noqa: E402

#: Three stages (scratch, resume with a first-segment-only option and an override, warm start),
#: segments of 2 iterations; a few seconds of training in all.
SHORT = """\
description = "test: three short stages"
budget_s = 120
segment = 2
[defaults]
envs = 8
steps-per-env = 8
epochs = 1
mini-batches = 2
threads = 1
hidden = [16, 16]
[[stage]]
name = "a"
task = "hover1"
iterations = 4
[[stage]]
name = "b"
task = "hover1"
from = "a"
iterations = 3
seed = 7
options = { reset-std = "0.2", set = ["reward.position=2.0"] }
[[stage]]
name = "c"
task = "hover1"
from = "init:b"
iterations = 2
options = { max-std = 0.5 }
[select]
rule = "hover"
episodes = 3
seed = 1000
stages = ["b", "c"]
"""

#: A short race stage, its selection, then an ES stage (`[es]`) and the selection among the pick
#: and the ES exports.
SHORT_ES = """\
description = "test: a short race stage, then ES"
budget_s = 120
segment = 2
[defaults]
envs = 8
steps-per-env = 8
epochs = 1
mini-batches = 2
threads = 1
hidden = [16, 16]
[[stage]]
name = "a"
task = "race1"
iterations = 2
[select]
rule = "race"
episodes = 2
seed = 1000
stages = ["a"]
[es]
generations = 6
every = 2
seed = 5
episodes = 3
options = { population = 2, starts = 2, seconds = 0.5, sigma = 0.05 }
"""


def _write(tmp: Path, text: str) -> Path:
    path = tmp / "recipe.toml"
    path.write_text(text)
    return path


def _cmd(recipe: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "slung_train.recipe", str(recipe), "--out", str(out)]


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(REPO / "python" / "train"), SLUNG_BIN=str(slung_bin()), OMP_NUM_THREADS="1")


def _run(recipe: Path, out: Path) -> None:
    done = subprocess.run(_cmd(recipe, out), env=_env(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


def _kill_when(recipe: Path, out: Path, path: Path) -> None:
    """Starts the recipe into `out` and kills it (SIGKILL) as soon as `path` exists."""
    proc = subprocess.Popen(_cmd(recipe, out), env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while not path.exists() and proc.poll() is None and time.monotonic() - t0 < 300:
        time.sleep(0.002)
    killed = proc.poll() is None
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert killed, f"the recipe ended before {path.relative_to(out)} appeared"


def _fingerprint(out: Path) -> dict[str, object]:
    """Every checkpoint's weights and optimizer state, and the exported policy's bytes."""
    fp: dict[str, object] = {"policy": (out / "policy.onnx").read_bytes()}
    for ck in sorted(out.glob("*/model_*.pt")):
        saved = torch.load(ck, map_location="cpu", weights_only=False)
        tensors = []
        for key in ("actor_state_dict", "critic_state_dict"):
            tensors += [(f"{key}.{k}", v.clone()) for k, v in saved[key].items()]
        for i, st in saved["optimizer_state_dict"]["state"].items():
            tensors += [(f"adam.{i}.{k}", v.clone()) for k, v in st.items() if torch.is_tensor(v)]
        fp[str(ck.relative_to(out))] = tensors
    return fp


def _same(a: dict[str, object], b: dict[str, object]) -> None:
    assert a["policy"] == b["policy"], "the exported policies differ"
    _same_weights(a, b)


def _same_weights(a: dict[str, object], b: dict[str, object]) -> None:
    """The same checkpoints with the same tensors, bit for bit (the policy's bytes hold the
    --out path of its command, so they are compared only within one directory: `_same`)."""
    assert a.keys() == b.keys()
    for name in a:
        if name == "policy":
            continue
        ta: Any = a[name]  # lists of (name, tensor)
        tb: Any = b[name]
        for (ka, va), (kb, vb) in zip(ta, tb, strict=True):
            assert ka == kb and torch.equal(va, vb), f"{name}: {ka} differs"


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    if not slung_bin().is_file():
        pytest.skip(f"no slung binary at {slung_bin()}")
    tmp = tmp_path_factory.mktemp("recipe")
    recipe = _write(tmp, SHORT)
    _run(recipe, tmp / "ref")
    return recipe, _fingerprint(tmp / "ref")


def test_plan_counts_iterations_on_across_resumed_stages(tmp_path: Path) -> None:
    r = rc.load(str(_write(tmp_path, SHORT)))
    p = rc.plan(r)
    assert p.ends == {"a": [1, 3], "b": [5, 6], "c": [1]}  # b resumes a (4 → 6), c starts at 0
    assert rc.candidates(r, p) == [("b", 5), ("b", 6), ("c", 1)]


#: sha256 of every checkpoint's tensors (actor, critic, Adam's moments, in `_fingerprint`'s
#: order) of the SHORT recipe, as recorded in session 34 (torch 2.15.0, rsl-rl-lib 5.5.1): a
#: change of the training code that changes what a recipe trains fails here, so nothing a user
#: trained is silently lost. Update only with a change that means to train differently.
SHORT_WEIGHTS_SHA256 = "1ea60a9e4c5282f100da797835545039fac89febc92fd252d7dcecc3d800efc5"


def _weights_sha256(fp: dict[str, object]) -> str:
    import hashlib

    h = hashlib.sha256()
    for name in sorted(k for k in fp if k != "policy"):
        h.update(name.encode())
        tensors: Any = fp[name]
        for key, t in tensors:
            h.update(key.encode())
            h.update(t.contiguous().numpy().tobytes())
    return h.hexdigest()


def test_short_recipe_trains_the_recorded_weights(reference: tuple[Path, dict[str, object]]) -> None:
    _, ref = reference
    assert _weights_sha256(ref) == SHORT_WEIGHTS_SHA256


def test_same_command_twice_gives_the_same_policy(reference: tuple[Path, dict[str, object]], tmp_path: Path) -> None:
    recipe, ref = reference
    out = tmp_path / "run"
    _run(recipe, out)
    first = _fingerprint(out)
    _run(recipe, out)  # rerunning a finished recipe changes nothing
    assert _fingerprint(out)["policy"] == first["policy"]
    shutil.rmtree(out)
    _run(recipe, out)  # the same command from nothing: the same bytes (the ONNX records the command)
    _same(first, _fingerprint(out))
    _same_weights(ref, first)  # and the same weights as a run elsewhere


#: Two race1 stages at the shipped recipes' sizes (128 x 128 networks, 100 envs x 64 steps, four
#: mini-batches), the second resumed from the first, on the threads `{threads}`.
SIZED = """\
description = "test: race1 at the shipped sizes on {threads} threads"
budget_s = 120
segment = 2
[defaults]
envs = 100
steps-per-env = 64
epochs = 2
mini-batches = 4
threads = {threads}
torch-threads = {threads}
set = ["sim.substeps=4", "task.race.observe_gates=2"]
[[stage]]
name = "a"
task = "race1"
iterations = 2
[[stage]]
name = "b"
task = "race1"
from = "a"
iterations = 2
seed = 3
[select]
rule = "race"
episodes = 2
seed = 1000
stages = ["b"]
"""


def test_two_threads_give_the_same_checkpoints(tmp_path: Path) -> None:
    """`threads = 2` and `torch-threads = 2` (the env's rayon pool and torch's intra-op threads)
    change the wall time only: the same checkpoints, bit for bit, as one thread, at the sizes the
    shipped race recipes train at (where torch does split its work)."""
    if not slung_bin().is_file():
        pytest.skip(f"no slung binary at {slung_bin()}")
    runs = {}
    for threads in (1, 2):
        out = tmp_path / f"t{threads}"
        _run(_write(tmp_path, SIZED.format(threads=threads)), out)
        summary = json.loads((out / "b" / "train_summary.json").read_text())
        assert (summary["threads"], summary["torch_threads"]) == (threads, threads)
        runs[threads] = _fingerprint(out)
    assert sorted(runs[1]) == ["a/model_0.pt", "a/model_1.pt", "b/model_3.pt", "policy"]
    _same_weights(runs[1], runs[2])


@pytest.mark.parametrize("kill_when", ["a/segment_001.log", "b/segment_000.log", "c/segment_000.log", "select"])
def test_killed_and_rerun_gives_the_uninterrupted_result(
    reference: tuple[Path, dict[str, object]], tmp_path: Path, kill_when: str
) -> None:
    recipe, ref = reference
    out = tmp_path / "run"
    _kill_when(recipe, out, out / kill_when)
    _run(recipe, out)
    _same_weights(ref, _fingerprint(out))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("seed = 1000", "seed = 2"), "validation seed"),
        (("iterations = 4", "iterations = 4\nfoo = 1"), "unknown field `foo`"),
        (("max-std = 0.5", "out = 'x'"), "`out` is set by the recipe runner"),
        (("max-std = 0.5", "anchor-coef = 0.3"), "`anchor-coef` cannot be used"),
        (("max-std = 0.5", "no-such-flag = 1"), "`no-such-flag` is not an option"),
        (('from = "init:b"', 'from = "z"'), "`from` must be scratch"),
        (("segment = 2", "segment = 0"), "segment"),
        (('rule = "hover"', 'rule = "best"'), "`rule` must be one of"),
        (("epochs = 1", "epochs = 0"), "--epochs must be at least 1"),
    ],
)
def test_bad_recipes_are_refused_by_name(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    _refused(tmp_path, SHORT, edit, message)


def _refused(tmp_path: Path, base: str, edit: tuple[str, str], message: str) -> None:
    """`base` with `edit` applied is refused with `message`."""
    text = base.replace(*edit)
    assert text != base
    with pytest.raises(rc.RecipeError, match=re.escape(message)):
        rc.load(str(_write(tmp_path, text)))


def test_race_target_rule_takes_the_fastest_candidate_that_is_clean_enough() -> None:
    def rep(clean: float, crashes: int, first: float | None) -> dict[str, object]:
        return {"clean_fraction": clean, "crashes": crashes, "first_lap_s": {"median": first}}

    reps = {"safe-slow": rep(1.0, 0, 7.4), "enough-fast": rep(0.95, 3, 6.8), "fastest-unsafe": rep(0.9, 6, 6.6)}
    pick = lambda rule, names: min(names, key=lambda n: rc.RULES[rule](reps[n]))  # noqa: E731
    assert pick("race", reps) == "safe-slow"
    assert pick("race_target", reps) == "enough-fast"
    # None clean enough: the race order (clean fraction first), not the fastest.
    assert pick("race_target", ["fastest-unsafe"]) == "fastest-unsafe"
    reps["less-unsafe"] = rep(0.92, 4, 7.0)
    assert pick("race_target", ["fastest-unsafe", "less-unsafe"]) == "less-unsafe"


def test_race_physical_rule_takes_the_fastest_clean_candidate_within_the_physical_bounds() -> None:
    def rep(clean: float, first: float, compressed: float | None, p99: float) -> dict[str, object]:
        r: dict[str, object] = {"clean_fraction": clean, "crashes": 0, "first_lap_s": {"median": first}}
        if compressed is not None:
            r.update(compressed_fraction=compressed, link_tension_n={"p50": 10.0, "p99": p99})
        return r

    reps = {
        "shaking-fast": rep(0.99, 6.6, 0.14, 1200.0),
        "physical-slow": rep(0.97, 6.9, 0.0, 60.0),
        "physical-fast": rep(0.96, 6.8, 0.01, 100.0),
        "physical-unclean": rep(0.80, 6.5, 0.0, 50.0),
        "no-physics": rep(1.0, 6.0, None, 0.0),
    }
    pick = lambda names: min(names, key=lambda n: rc.RULES["race_physical"](reps[n]))  # noqa: E731
    assert recipe_file.is_physical(reps["physical-fast"]) and not recipe_file.is_physical(reps["no-physics"])
    assert pick(reps) == "physical-fast"
    assert pick(["shaking-fast", "physical-unclean"]) == "physical-unclean"
    assert pick(["shaking-fast", "no-physics"]) == "no-physics"  # neither physical: race_target


def test_shipped_recipes_load() -> None:
    for path in sorted((REPO / "policies" / "recipes").glob("*/recipe.toml")):
        r = rc.load(str(path))
        assert r.select.seed in rc.VALIDATION_SEEDS


def _es_fingerprint(out: Path) -> dict[str, object]:
    """The ES stage's state (normalized weights, Adam moments) and every export's weights."""
    from slung_train.es import Population

    st = np.load(out / "es" / "state.npz")
    fp: dict[str, object] = {k: st[k].copy() for k in ("z", "m1", "m2", "generation")}
    for onnx in sorted((out / "es").glob("es_*.onnx")):
        fp[onnx.name] = Population(str(onnx)).theta0
    fp["policy"] = Population(str(out / "policy.onnx")).theta0
    return fp


def _same_es(a: dict[str, object], b: dict[str, object]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="module")
def reference_es(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    if not slung_bin().is_file():
        pytest.skip(f"no slung binary at {slung_bin()}")
    tmp = tmp_path_factory.mktemp("recipe_es")
    recipe = _write(tmp, SHORT_ES)
    _run(recipe, tmp / "ref")
    return recipe, _es_fingerprint(tmp / "ref")


def test_es_stage_searches_the_pick_and_selects_among_its_exports(reference_es: tuple[Path, dict[str, Any]]) -> None:
    recipe, ref = reference_es
    out = recipe.parent / "ref"
    assert sorted(p.name for p in (out / "es").glob("es_*.onnx")) == ["es_2.onnx", "es_4.onnx", "es_6.onnx"]
    assert np.abs(ref["z"]).max() > 0  # the search moved the weights
    log = json.loads((out / "recipe_log.json").read_text())
    rows = log["es"]["select"]["candidates"]
    assert [(r["stage"], r["iteration"]) for r in rows] == [("a", 1), ("es", 2), ("es", 4), ("es", 6)]
    # `[es] episodes`: the selection after the stage flies 3 episodes a candidate, [select]'s 2 before.
    assert {r["episodes"] for r in rows} == {3} and log["es"]["select"]["episodes"] == 3
    assert {r["episodes"] for r in log["select"]["candidates"]} == {2}
    assert "select after es (3 episodes)" in (out / "recipe.log").read_text()
    assert log["es"]["generations"] == 6 and log["es"]["init"] == {"stage": "a", "iteration": 1}
    chosen = log["es"]["select"]["chosen"]
    picked = out / ("select/a_1.onnx" if chosen["stage"] == "a" else f"es/es_{chosen['iteration']}.onnx")
    assert (out / "policy.onnx").read_bytes() == picked.read_bytes()
    # The ES flights started from validation seeds only: 1000 + generation.
    assert json.loads((out / "es" / "config.json").read_text())["start_seed"] == 1000


def test_es_stage_killed_and_rerun_gives_the_uninterrupted_result(
    reference_es: tuple[Path, dict[str, object]], tmp_path: Path
) -> None:
    recipe, ref = reference_es
    out = tmp_path / "run"
    _kill_when(recipe, out, out / "es" / "state.npz")
    _run(recipe, out)
    _same_es(ref, _es_fingerprint(out))


def test_es_stage_on_two_threads_gives_the_same_result(
    reference_es: tuple[Path, dict[str, object]], tmp_path: Path
) -> None:
    """`[es] threads = 2` changes the wall time only: the same state, exports and choice."""
    recipe, ref = reference_es
    two = _write(tmp_path, recipe.read_text().replace("episodes = 3\n", "episodes = 3\nthreads = 2\n"))
    assert "threads = 2" in two.read_text()
    _run(two, tmp_path / "run")
    _same_es(ref, _es_fingerprint(tmp_path / "run"))
    assert "--threads 2" in json.loads((tmp_path / "run" / "es" / "config.json").read_text())["command"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("sigma = 0.05", "sigma = 0.05, start-seed = 1998"), "must be validation seeds"),
        (("sigma = 0.05", "sigma = 0.05, start-seed = 10000"), "must be validation seeds"),
        (("population = 2", "population = 3"), "population must be an even number"),
        (("sigma = 0.05", "sigmaa = 0.05"), "`sigmaa` is not an ES setting"),
        (("sigma = 0.05", 'sigma = "big"'), "`sigma` must be float"),
        (("every = 2", "every = 7"), "`every` must be a whole number in 1..generations"),
        (("seed = 5", "seed = 5\nfoo = 1"), "unknown field `foo`"),
        (("episodes = 3", "episodes = 0"), "`episodes` must be a whole number ≥ 1"),
        (("episodes = 3", 'episodes = "many"'), "`episodes` must be a whole number ≥ 1"),
        (("episodes = 3", "episodes = 3\nthreads = 0"), "`threads` must be a whole number ≥ 1"),
        (("episodes = 3", 'episodes = 3\nthreads = "two"'), "`threads` must be a whole number ≥ 1"),
        (("episodes = 3", 'episodes = 3\nset = "task.race.train_gate_margin_m=0.05"'), "`set` must be a list"),
        (("episodes = 3", 'episodes = 3\nset = ["task.race.train_gate_margin_m"]'), "`set` must be a list"),
        (("episodes = 3", 'episodes = 3\nstart = "fastest"'), "`start` must be a table"),
        (("episodes = 3", 'episodes = 3\nstart = { rule = "quickest" }'), "`start.rule` must be one of pick, fastest"),
        (
            ("episodes = 3", 'episodes = 3\nstart = { rule = "fastest", min-clean = 1.5 }'),
            "`start.min-clean` must be a fraction in [0, 1]",
        ),
        (
            ("episodes = 3", 'episodes = 3\nstart = { rule = "pick", min-clean = 0.5 }'),
            '`start.min-clean` goes with rule "fastest"',
        ),
        (("episodes = 3", 'episodes = 3\nstart = { rule = "fastest", clean = 0.5 }'), "unknown field `clean`"),
    ],
)
def test_bad_es_stages_are_refused_by_name(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    _refused(tmp_path, SHORT_ES, edit, message)


def test_es_start_rule_takes_the_fastest_candidate_that_is_clean_enough() -> None:
    def row(stage: str, it: int, clean: float, first: float | None) -> dict[str, object]:
        return {"stage": stage, "iteration": it, "clean_fraction": clean, "first_lap_s": {"median": first}}

    table = [
        row("slow", 1, 1.0, 7.3),
        row("fast", 2, 0.88, 7.02),
        row("faster", 3, 0.52, 6.97),
        row("nolap", 4, 1.0, None),
        row("tie", 5, 0.9, 7.02),
    ]
    pick = ("slow", 1)
    fastest = lambda c: rc.EsStart("fastest", c)  # noqa: E731
    assert rc.es_start(None, table, pick) == pick
    assert rc.es_start(rc.EsStart("pick"), table, pick) == pick
    assert rc.es_start(fastest(0.85), table, pick) == ("fast", 2)  # the tie goes to the earlier
    assert rc.es_start(fastest(0.5), table, pick) == ("faster", 3)
    assert rc.es_start(fastest(0.95), table, pick) == ("slow", 1)
    # None clean enough (or none with a lap): the selection's pick.
    assert rc.es_start(fastest(1.0), table[1:], ("fast", 2)) == ("fast", 2)


def test_es_stage_starts_where_its_rule_says_and_flies_its_overrides(tmp_path: Path) -> None:
    """`[es] start`: the stage starts from the candidate its rule chooses on the selection's
    validation table, not the pick, and the selection after it weighs the pick, that start and
    the exports; `[es] set` reaches the flights' task. The validation reports are written here
    (the runner reuses the reports it finds): a_1 clean and slow, a_3 fast and less clean."""
    if not slung_bin().is_file():
        pytest.skip(f"no slung binary at {slung_bin()}")
    text = (
        SHORT_ES.replace("iterations = 2\n[select]", "iterations = 4\n[select]")
        .replace('stages = ["a"]', 'stages = ["a"]\nevery = 2')
        .replace("generations = 6\nevery = 2", "generations = 2\nevery = 1")
        .replace(
            "episodes = 3\n",
            'episodes = 3\nset = ["task.race.train_gate_margin_m=0.05"]\n'
            'start = { rule = "fastest", min-clean = 0.4 }\n',
        )
        .replace("sigma = 0.05", 'sigma = 0.05, openings = "train"')
    )
    recipe = _write(tmp_path, text)
    r = rc.load(str(recipe))
    assert r.es is not None and r.es.start == rc.EsStart("fastest", 0.4)
    assert r.es.argv()[-2:] == ["--set", "task.race.train_gate_margin_m=0.05"]
    out = tmp_path / "run"
    runner = rc.Runner(r, out, slung=str(slung_bin()))
    runner.run_stages()
    fake = {1: (1.0, 0, 8.0), 3: (0.5, 1, 7.0)}
    for it, (clean, crashes, first) in fake.items():
        runner.evaluate("a", it)  # exports the candidate and writes its real report
        report = out / "select" / f"a_{it}.e2.s1000.json"
        rep = json.loads(report.read_text())
        rep.update(clean_fraction=clean, crashes=crashes, first_lap_s={"median": first, "p10": first, "p90": first})
        report.write_text(json.dumps(rep))
    _run(recipe, out)
    log = json.loads((out / "recipe_log.json").read_text())
    assert log["select"]["chosen"] == {"stage": "a", "iteration": 1}  # the "race" rule: cleanest
    assert log["es"]["init"] == {"stage": "a", "iteration": 3}  # the start rule: fastest ≥ 0.4 clean
    cfg = json.loads((out / "es" / "config.json").read_text())
    assert cfg["init"].endswith("select/a_3.onnx") and cfg["overrides"] == ["task.race.train_gate_margin_m=0.05"]
    from slung_train.es import Population

    start = Population(str(out / "select" / "a_3.onnx")).theta0
    assert np.abs(Population(str(out / "es" / "es_2.onnx")).theta0 - start).max() > 0
    rows = log["es"]["select"]["candidates"]
    assert [(r["stage"], r["iteration"]) for r in rows] == [("a", 1), ("a", 3), ("es", 1), ("es", 2)]
    assert "es from a 3: 2 generations" in (out / "recipe.log").read_text()
