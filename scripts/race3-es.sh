#!/usr/bin/env bash
# race3: evolution strategies on the weights of the DAgger student `qs5` (docs/race.md,
# "Evolution strategies on the weights"), which made the shipped policies/race3.onnx.
#   speed: qs5 (policies/checkpoints/race3-qs5.onnx: fast, 19/20 crashes) -> 550 generations
#          of 65 x 16 flights of 20 s, scored by the task's reward less 50 per crash and 500 per
#          second of first lap over 5.86 s (runs/es/h; about 52 minutes of one core);
#   safety: h's generation 550 -> FINAL generations of 65 x 24 flights of the eval's 32 s, the
#          same score with 1000 per second over 5.84 s (runs/es/r2; about 12 s per generation).
# Each stage resumes from its state.npz; the final policy is copied to OUT (default
# runs/es/race3.onnx). The runs are deterministic: the same commands give the same weights.
# Usage: [FINAL=20 OUT=runs/es/race3.onnx] scripts/race3-es.sh
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
py="${PY:-$HOME/.cache/slung/venv/bin/python}"
final="${FINAL:-20}"
out="${OUT:-runs/es/race3.onnx}"
export PYTHONPATH="$here/python/train" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
common=(--population 64 --sigma 0.01 --lr 0.001 --objective return --crash-cost 50)
[[ -f runs/es/h/es_550.onnx ]] ||
  "$py" -m slung_train.es policies/checkpoints/race3-qs5.onnx --out runs/es/h --generations 550 "${common[@]}" \
      --starts 16 --seconds 20 --lap-target 5.86 --lap-weight 500 --export-every 10
[[ -f "runs/es/r2/es_$final.onnx" ]] ||
  "$py" -m slung_train.es runs/es/h/es_550.onnx --out runs/es/r2 --generations "$final" "${common[@]}" \
      --starts 24 --seconds 32 --lap-target 5.84 --lap-weight 1000 --export-every 5 --start-seed 50000
cp "runs/es/r2/es_$final.onnx" "$out"
echo "wrote $out"
