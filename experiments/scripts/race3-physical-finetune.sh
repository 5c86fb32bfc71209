#!/usr/bin/env bash
# Issue 39 probe (session 33): fine-tune the shipped race3 (policies/race3.onnx) on the recipe's
# m05 task with the physical-flight penalties (experiments/configs/physical/race3_phys_*.toml),
# then evaluate the result on validation seed 1000 (100 episodes). Runs from the repository root.
#   experiments/scripts/race3-physical-finetune.sh NAME [ITERATIONS]
set -euo pipefail
name="$1"; its="${2:-1500}"
venv="$HOME/.cache/slung/venv"
out="runs/physical/$name"
"$venv/bin/python" -m slung_train.train --task "experiments/configs/physical/race3_phys_$name.toml" \
  --set task.race.observe_gates=2 --init-from policies/race3.onnx --reset-std 0.1 --max-std 0.15 \
  --iterations "$its" --envs 200 --steps-per-env 32 --epochs 2 --mini-batches 8 --entropy-coef 0.0 \
  --threads "${THREADS:-1}" --torch-threads "${THREADS:-1}" --seed 500 --out "$out" --export "$out/policy.onnx" --quiet
"$HOME/.cache/slung/target/release/slung" -q eval --policy "$out/policy.onnx" --episodes 100 --seed 1000 \
  --json "$out/eval_s1000.json" | tail -7
