#!/usr/bin/env bash
# Session 29 experiment e1m: ES (python -m slung_train.es) from race1's recipe checkpoint m00 7799
# (no training margin; validation clean 0.88 at 7.023 s), flying through the openings shrunk by
# 0.05 m (the m00 task with train_gate_margin_m = 0.05: m00-task-m05.toml), the recipe's [es]
# settings otherwise, on two threads. Run from the repository root with RUN = a race1 recipe run
# directory (session 29: the end-to-end run), B = the slung binary.
set -euo pipefail
RUN=${RUN:-runs/recipes/race1}; B=${B:-slung}; OUT=${OUT:-runs/e1m}
here="$(dirname "${BASH_SOURCE[0]}")"
python -m slung_train.es "$RUN/select/m00_7799.onnx" --out "$OUT" --task "$here/m00-task-m05.toml" \
  --generations "${GENERATIONS:-250}" --seed 0 --export-every 10 --population 32 --starts 16 --seconds 23 \
  --sigma 0.01 --lr 0.001 --objective return --crash-cost 50 --lap-target 6.8 --lap-weight 500 \
  --start-seed 1000 --openings train --threads 2
# Validation (seed 1000, 100 episodes) of every 10th export, then the reported seeds for the pick:
for f in "$OUT"/es_*.onnx; do "$B" --quiet eval --policy "$f" --episodes 100 --seed 1000 --json "${f%.onnx}.s1000.json" >/dev/null; done
