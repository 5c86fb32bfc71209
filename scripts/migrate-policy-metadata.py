#!/usr/bin/env python3
"""Rewrite a policy's task metadata (`slung.task`) into the form that slung reads now.

Since the task config refuses fields that mean nothing for the task's kind (hover-only reward
weights and `[reset.*]` in a race task; race-only reward terms in a hover task), the task text
that older `slung train` runs stored in the ONNX metadata no longer reads. This tool drops those
fields, after checking that each equals its default (it refuses otherwise: such a policy was
trained with a value that the task never used, and someone should look), and leaves everything
else untouched: the other metadata and the graph (weights) byte for byte, which it checks.

    ~/.cache/slung/venv/bin/python scripts/migrate-policy-metadata.py policies/race1.onnx --task-toml
    ... --check   # only report what would change; exit 1 if a file needs migrating

`--task-toml` also writes the migrated text to `<policy>.task.toml` beside the ONNX file (the
readable copy in policies/). A file already in the new form is left as it is.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

import onnx

KEY = "slung.task"

# Defaults of the fields that belong to one kind only (crates/tasks/src/hover/config.rs,
# crates/tasks/src/race/config.rs).
HOVER_REWARD = {"position": 1.0, "velocity": 0.5, "attitude": 0.25, "body_rate": 0.1, "quad_velocity": 0.25}
RACE_REWARD = {"progress": 1.0, "gate_bonus": 0.0, "lap_bonus": 10.0, "body_rate_penalty": 0.0}
HOVER_START = {
    "position_range": 2.0,
    "max_speed": 0.5,
    "single_link_tilt_deg": 20.0,
    "cone_min_deg": 20.0,
    "cone_max_deg": 40.0,
    "azimuth_jitter_deg": 10.0,
    "quad_tilt_deg": 10.0,
    "quad_yaw_deg": 30.0,
    "quad_rate": 0.5,
}


class Refused(Exception):
    """A field of the other kind holds a value that is not its default."""


def kind_of(doc: dict) -> str:
    kinds = list(doc.get("task", {}))
    if kinds not in (["hover"], ["race"]):
        raise Refused(f"`task` must hold exactly one of hover, race; has {kinds}")
    return kinds[0]


def blocks(text: str) -> list[list[str]]:
    """The TOML text as toml-rs writes it: blocks (a header and its keys) split at blank lines."""
    out: list[list[str]] = []
    for chunk in text.strip("\n").split("\n\n"):
        out.append(chunk.split("\n"))
    return out


def header(block: list[str]) -> str | None:
    first = block[0]
    return first.strip() if first.startswith("[") else None


def migrate_text(text: str) -> tuple[str, list[str]]:
    """The migrated text and the dotted names of the fields dropped."""
    doc = tomllib.loads(text)
    kind = kind_of(doc)
    reward = doc.get("reward", {})
    foreign = RACE_REWARD if kind == "hover" else HOVER_REWARD
    dropped: list[str] = []
    for k, default in foreign.items():
        if k in reward:
            if reward[k] != default:
                raise Refused(f"reward.{k} = {reward[k]} in a {kind} task (default {default})")
            dropped.append(f"reward.{k}")
    if kind == "race":
        for table, values in doc.get("reset", {}).items():
            if values != HOVER_START:
                raise Refused(f"reset.{table} = {values} in a race task differs from the defaults")
            dropped.append(f"reset.{table}")
    kept: list[list[str]] = []
    for b in blocks(text):
        h = header(b)
        if kind == "race" and h is not None and (h == "[reset]" or h.startswith("[reset.")):
            continue
        if h == "[reward]":
            b = [b[0]] + [line for line in b[1:] if line.split("=", 1)[0].strip() not in foreign]
        kept.append(b)
    new = "\n\n".join("\n".join(b) for b in kept) + "\n"
    # The new text must say exactly what the old one said, less the dropped fields.
    expect = tomllib.loads(text)
    for name in dropped:
        table, key = name.split(".")
        del expect[table][key]
    if not expect.get("reset", True):
        del expect["reset"]
    if tomllib.loads(new) != expect:
        raise Refused("the rewritten text does not parse to the old one less the dropped fields")
    return new, dropped


def migrate_file(path: Path, write_task_toml: bool, check: bool) -> bool:
    """Migrates one policy; returns True when it needed (or, with check, needs) migrating."""
    model = onnx.load(str(path))
    props = {p.key: p for p in model.metadata_props}
    if KEY not in props:
        raise Refused(f"{path} has no `{KEY}` metadata")
    old = props[KEY].value
    new, dropped = migrate_text(old)
    changed = new != old
    side = path.with_suffix("").with_suffix(".task.toml") if write_task_toml else None
    print(f"{path}: {'drops ' + ', '.join(dropped) if dropped else 'already in the new form'}")
    if check:
        return changed
    if changed:
        graph_before = model.graph.SerializeToString()
        others_before = [(p.key, p.value) for p in model.metadata_props if p.key != KEY]
        props[KEY].value = new
        data = model.SerializeToString()
        back = onnx.load_from_string(data)
        assert back.graph.SerializeToString() == graph_before, "the graph changed"
        assert [(p.key, p.value) for p in back.metadata_props if p.key != KEY] == others_before
        assert {p.key: p.value for p in back.metadata_props}[KEY] == new
        path.write_bytes(data)
    if side is not None:
        side.write_text(new)
        print(f"  wrote {side}")
    return changed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("policies", nargs="+", type=Path, help="ONNX policy files, rewritten in place")
    ap.add_argument("--task-toml", action="store_true", help="also write <policy>.task.toml beside each")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if any file needs migrating")
    args = ap.parse_args()
    pending = False
    for p in args.policies:
        try:
            pending |= migrate_file(p, args.task_toml, args.check)
        except Refused as e:
            print(f"{p}: refused: {e}", file=sys.stderr)
            return 2
    return 1 if args.check and pending else 0


if __name__ == "__main__":
    sys.exit(main())
