#!/usr/bin/env bash
# Issue 39's "Must show" evals of a race policy: 200 episodes on each of two reporting seeds that
# no recipe flew (2 and 3, outside the validation seeds 1000-1999), at the task's step and with
# the physics integrated 4x finer (--set sim.substeps=16), each kept as JSON.
# Usage: experiments/scripts/race-must-show.sh POLICY.onnx OUTDIR [SEED...]
set -euo pipefail
policy="$1"; out="$2"; shift 2
seeds=("${@:-2 3}")
[[ $# -gt 0 ]] || seeds=(2 3)
slung="${SLUNG_BIN:-${CARGO_TARGET_DIR:-$HOME/.cache/slung/target}/release/slung}"
mkdir -p "$out"
for s in "${seeds[@]}"; do
  "$slung" eval --policy "$policy" --episodes 200 --seed "$s" --json "$out/seed$s.json" > "$out/seed$s.txt"
  "$slung" eval --policy "$policy" --episodes 200 --seed "$s" --set sim.substeps=16 --json "$out/seed$s.sub16.json" > "$out/seed$s.sub16.txt"
done
python3 - "$out" "${seeds[@]}" <<'PY'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
def row(name, d):
    f, l = d.get("first_lap_s") or {}, d.get("lap_time_s") or {}
    t, a = d.get("link_tension_n") or {}, d.get("payload_accel_mps2") or {}
    return (f"| {name} | {d['clean_fraction']:.3f} | {f.get('median')!s:.6} ({f.get('p10')!s:.6}-{f.get('p90')!s:.6}) | "
            f"{l.get('median')!s:.6} | {t.get('p50', float('nan')):.1f} / {t.get('p99', float('nan')):.1f} / {t.get('min', float('nan')):.1f} N | "
            f"{100 * d.get('compressed_fraction', float('nan')):.2f} % | {a.get('p50', float('nan')):.0f} / {a.get('p99', float('nan')):.0f} m/s² | {d.get('crashes')} |")
print("| eval | clean | first lap median (p10-p90) [s] | flying median [s] | tension p50 / p99 / min | pushing | payload accel p50 / p99 | crashes |")
print("|---|---|---|---|---|---|---|---|")
for s in seeds:
    for tag, f in ((f"seed {s}", f"seed{s}.json"), (f"seed {s}, substeps 16", f"seed{s}.sub16.json")):
        print(row(tag, json.load(open(f"{out}/{f}"))))
PY
