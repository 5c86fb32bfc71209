#!/usr/bin/env bash
# Session 26 experiment e3a: race1's recipe ES stage (experiments/results/race1-es/, e1c) on the
# race3 recipe's pick (`low` 10299: clean 0.975 / 0.955, first lap 6.685 s on seeds 2 / 3), scored
# on validation starts only (eval seeds 1000 + generation) through the openings shrunk by the
# pick's 0.1 m training margin: the task's reward, less 50 per crash and 500 per second of first
# lap over 5.84 s; 32 perturbed copies + the centre, 16 starts x 23 s a generation.
set -euo pipefail
cd "$(dirname "$0")/../../.."
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
python -m slung_train.es runs/recipes/race3/select/low_10299.onnx --out "runs/${TAG:-e3a}" --generations "${GENS:-300}" \
  --population 32 --starts 16 --seconds 23 --sigma 0.01 --lr 0.001 --objective return --crash-cost 50 \
  --lap-target 5.84 --lap-weight 500 --start-seed 1000 --export-every 10 --openings train
