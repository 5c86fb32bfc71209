"""Speed against reliability on validation: every race candidate's clean fraction against its
first-lap median (issue 39, "The trade-off in view").

Points: the selection candidates of the shipped recipes' logs (`policies/race{1,3}.recipe_log.json`:
the PPO checkpoints of `[select]` and the ES generations), the shipped and the staged policies,
and any further `slung eval --json` reports given with `--extra LABEL=FILE` — all on validation
seed 1000, 100 episodes. Writes the PNG and a Markdown table (every point; physical figures where
the report has them). Needs matplotlib (`pip install matplotlib==3.11.2`; not a product
dependency). From the repository root:

    python experiments/scripts/tradeoff.py --png docs/figures/race-tradeoff.png \
        --table experiments/results/tradeoff/table.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RESULTS = Path("experiments/results/tradeoff")


def _row(system: str, kind: str, label: str, rep: dict[str, Any]) -> dict[str, Any]:
    first = (rep.get("first_lap_s") or {}).get("median")
    flying = (rep.get("lap_time_s") or {}).get("median")
    t = rep.get("link_tension_n") or {}
    return {"system": system, "kind": kind, "label": label, "clean": rep["clean_fraction"], "first": first,
            "flying": flying, "p99": t.get("p99"), "compressed": rep.get("compressed_fraction")}


def rows(extra: list[str]) -> list[dict[str, Any]]:
    out = []
    for system in ("race1", "race3"):
        log = json.loads(Path(f"policies/{system}.recipe_log.json").read_text())
        for c in log["select"]["candidates"]:
            out.append(_row(system, "PPO checkpoint", f"{c['stage']} {c['iteration']}", c))
        for c in log["es"]["select"]["candidates"]:
            if c["stage"] == "es":
                out.append(_row(system, "ES generation", f"es {c['iteration']}", c))
        for kind, path in (("shipped", f"policies_{system}"), ("staged", f"experiments_results_staged_{system}")):
            rep = json.loads((RESULTS / f"{path}.e100.s1000.json").read_text())
            out.append(_row(system, kind, kind, rep))
    for e in extra:
        label, path = e.split("=", 1)
        rep = json.loads(Path(path).read_text())
        out.append(_row("race3" if "race3" in rep["task"] or rep["task"].startswith("race3") else "race1",
                        "probe", label, rep))
    return out


STYLE = {"PPO checkpoint": ("o", 0.35), "ES generation": ("s", 0.5), "shipped": ("*", 1.0),
         "staged": ("D", 1.0), "probe": ("X", 1.0)}


def plot(rs: list[dict[str, Any]], png: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    for ax, system in zip(axes, ("race1", "race3")):
        for kind, (marker, alpha) in STYLE.items():
            pts = [r for r in rs if r["system"] == system and r["kind"] == kind and r["first"] is not None]
            if pts:
                big = 160 if kind in ("shipped", "staged", "probe") else 30
                ax.scatter([r["first"] for r in pts], [r["clean"] for r in pts], marker=marker, s=big,
                           alpha=alpha, label=kind)
                if kind == "probe":
                    for r in pts:
                        ax.annotate(r["label"], (r["first"], r["clean"]), fontsize=8, xytext=(4, 4),
                                    textcoords="offset points")
        ax.axhline(0.95, color="grey", lw=0.8, ls="--")
        ax.set_title(f"{system} on Split-S: validation seed 1000, 100 episodes each")
        ax.set_xlabel("first lap from rest, median [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    axes[0].set_ylabel("clean fraction (≥ 3 laps, no crash)")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


def table(rs: list[dict[str, Any]]) -> str:
    f = lambda v, d: "–" if v is None else f"{v:.{d}f}"  # noqa: E731
    lines = ["| system | kind | candidate | clean | first lap median [s] | flying median [s] | tension p99 [N] | pushing steps |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rs:
        push = "–" if r["compressed"] is None else f"{100 * r['compressed']:.1f} %"
        lines.append(f"| {r['system']} | {r['kind']} | {r['label']} | {r['clean']:.2f} | {f(r['first'], 3)} | "
                     f"{f(r['flying'], 3)} | {f(r['p99'], 0)} | {push} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--png", type=Path, required=True)
    p.add_argument("--table", type=Path, required=True)
    p.add_argument("--extra", action="append", default=[], metavar="LABEL=FILE")
    a = p.parse_args()
    rs = rows(a.extra)
    plot(rs, a.png)
    a.table.parent.mkdir(parents=True, exist_ok=True)
    a.table.write_text(table(rs))


if __name__ == "__main__":
    main()
