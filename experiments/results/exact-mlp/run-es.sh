#!/usr/bin/env bash
# Session 28: one recipe's ES stage rerun from its PPO pick (es_stage.py), from the repository
# this script lies in (run it from a worktree with its own built extension and SLUNG_BIN, so that
# rebuilding the main checkout cannot touch a running search). Pin it to a core with taskset.
# Usage: run-es.sh NAME PICK.onnx PPO_RECIPE_LOG.json   (README.md has the two calls)
set -euo pipefail
cd "$(dirname "$0")/../../.."
source ~/.cache/slung/venv/bin/activate
export PYTHONPATH="$PWD/python/train" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
name="$1"; pick="$2"; log="$3"
python experiments/results/exact-mlp/es_stage.py "$name" "$pick" "$log" "runs/recipes/$name-es" "runs/recipes/$name-es/policy.onnx"
