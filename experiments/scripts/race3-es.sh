#!/usr/bin/env bash
# race3: evolution strategies on the weights of the DAgger student `qs5` (docs/race.md, "Recipes";
# experiments/notes/race-diary.md, "Evolution strategies on the weights"), which made
# the race3 shipped until session 27 (experiments/results/staged/race3.onnx).
#   h:  qs5 (policies/checkpoints/race3-qs5.onnx: fast, 19/20 crashes) -> 550 generations of
#       65 x 16 flights of 20 s, scored by the task's reward less 50 per crash and 500 per
#       second of first lap over 5.86 s (about 48 minutes of one core);
#   r2: h's 550 -> 20 generations of 65 x 24 flights of the eval's 32 s, 1000 per second of
#       first lap over 5.84 s (about 4 minutes);
#   s:  r2's 20 -> FINAL (default 80) generations of the same flights, 2000 per second of first
#       lap over 5.80 s (about 16 minutes).
# Each stage resumes from its state.npz and is skipped when its export exists; the final policy
# is copied to OUT (default runs/es/race3.onnx). The runs are deterministic: the same commands
# give the same weights, bit for bit. They no longer give the staged race3's weights: those ES
# stages ran with the population's actions from numpy (matmul and expm1 kernels chosen by CPU),
# and since session 28 it runs on slung.ExactMlp (fixed-order float32, the same bits on every
# CPU: experiments/results/exact-mlp/), so the searches now take other (machine-independent) paths.
# Usage: [FINAL=80 OUT=runs/es/race3.onnx] experiments/scripts/race3-es.sh
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$here"
py="${PY:-$HOME/.cache/slung/venv/bin/python}"
final="${FINAL:-80}"
out="${OUT:-runs/es/race3.onnx}"
export PYTHONPATH="$here/python/train:$here/experiments/tools" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
es() { "$py" -m slung_train.es "$@" --population 64 --sigma 0.01 --lr 0.001 --objective return --crash-cost 50; }
long=(--starts 24 --seconds 32 --export-every 5)
[[ -f runs/es/h/es_550.onnx ]] ||
  es policies/checkpoints/race3-qs5.onnx --out runs/es/h --generations 550 --starts 16 --seconds 20 \
      --lap-target 5.86 --lap-weight 500 --export-every 10
[[ -f runs/es/r2/es_20.onnx ]] ||
  es runs/es/h/es_550.onnx --out runs/es/r2 --generations 20 "${long[@]}" --lap-target 5.84 --lap-weight 1000 \
      --start-seed 50000
[[ -f "runs/es/s/es_$final.onnx" ]] ||
  es runs/es/r2/es_20.onnx --out runs/es/s --generations "$final" "${long[@]}" --lap-target 5.80 --lap-weight 2000 \
      --start-seed 60000
cp "runs/es/s/es_$final.onnx" "$out"
echo "wrote $out"
