#!/usr/bin/env bash
# Session 26 experiment e1a: evolution strategies (python -m slung_train.es) on the race1 recipe's
# policy (experiments/results/race1-recipe4/race1-recipe.onnx: clean 1.00, first lap 7.155 s),
# scored on validation starts only (eval seeds 1000 + generation), to trade its unused safety
# margin for speed: the task's reward, less 50 per crash and 500 per second of first lap over
# 6.8 s; 32 perturbed copies + the centre, 16 starts x 23 s (3 laps) a generation.
# e1b (INIT=runs/recipes/race1-e2e/select/m00_7799.onnx TAG=e1b GENS=300): the same from the recipe's
# fastest fairly clean checkpoint (`m00` 7799: clean 0.88, 7.023 s on validation): can ES remove
# the crashes of a faster line, as it did for race3's DAgger student? (stopped after e1a's result
# on seeds 2/3: crash cost 50 lets the clean fraction fall; not run)
# e1c (TAG=e1c EXTRA="--openings train"): e1a flying the training openings (the pick's task's
# 0.15 m margin): a pass within 0.15 m of a frame counts as a crash.
# e1d (session 27; INIT=policies/race1.onnx TAG=e1d EXTRA="--openings train --lap-weight 2000"):
# e1c's generation 200 (the race1 shipped in session 27) searched on, each second of first lap
# over 6.8 s costing 4x as much: does a stronger push still buy time where e1c flattened out?
set -euo pipefail
cd "$(dirname "$0")/../../.."
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
python -m slung_train.es "${INIT:-experiments/results/race1-recipe4/race1-recipe.onnx}" --out "runs/${TAG:-e1a}" --generations "${GENS:-200}" \
  --population 32 --starts 16 --seconds 23 --sigma 0.01 --lr 0.001 --objective return --crash-cost 50 \
  --lap-target 6.8 --lap-weight 500 --start-seed 1000 --export-every 10 ${EXTRA:-}
