#!/usr/bin/env bash
# race3: distil an MPPI planner around the PPO race3 (`race3n-b` 31900, shipped before the ES
# stage) into a policy, in DAgger rounds
# (experiments/notes/race-diary.md, "A planner on the simulator, distilled"). Round k, on two cores at once:
#   A: the planner around that policy labels the flight of student bc_k (every step flown by it),
#   B: the planner around bc_k itself flies, half of the steps by bc_k;
# both plan against the 0.1 m training margin (experiments/configs/race3_cont2_m10.toml). Then bc_{k+1} is fitted
# to every dataset so far and evaluated (20 episodes, seed 0). Resumable: a round whose datasets
# exist is not collected again. Usage: experiments/scripts/race3-mppi-dagger.sh FIRST_ROUND LAST_ROUND
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$here"
py="${PY:-$HOME/.cache/slung/venv/bin/python}"
slung="${SLUNG:-${CARGO_TARGET_DIR:-$HOME/.cache/slung/target}/release/slung}"
out="${OUT:-runs/mppi}"
critic="${CRITIC:-runs/race3an-03/model_400.pt}"
export PYTHONPATH="$here/python/train:$here/experiments/tools" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
plan=(--critic "$critic" --samples 256 --horizon 50 --knot 10 --sigma 0.3 --tail 25 --seconds 14
      --plan-task experiments/configs/race3_cont2_m10.toml)
first="${1:?first round}"; last="${2:?last round}"
for ((k = first; k <= last; k++)); do
  student="$out/bc$k.onnx"
  [[ -f "$student" ]] || { echo "missing $student" >&2; exit 1; }
  a="$out/r${k}a.npz"; b="$out/r${k}b.npz"
  pids=()
  [[ -f "$a" ]] || { "$py" -m mppi policies/checkpoints/race3n-b_31900.onnx "${plan[@]}" --episodes 16 --seed $((1000 + 10 * k)) \
      --student "$student" --policy-share 1.0 --dataset "$a.part.npz" --json "$out/r${k}a.json" > "$out/r${k}a.log" 2>&1 \
      && mv "$a.part.npz" "$a" & pids+=($!); }
  [[ -f "$b" ]] || { "$py" -m mppi "$student" "${plan[@]}" --episodes 8 --seed $((1001 + 10 * k)) \
      --policy-share 0.5 --dataset "$b.part.npz" --json "$out/r${k}b.json" > "$out/r${k}b.log" 2>&1 \
      && mv "$b.part.npz" "$b" & pids+=($!); }
  for p in "${pids[@]}"; do wait "$p"; done
  next="$out/bc$((k + 1)).onnx"
  "$py" -m distill policies/checkpoints/race3n-b_31900.onnx $(ls "$out"/*.npz | grep -v part) --keep-crashed --epochs 40 \
      --out "$next" > "$out/bc$((k + 1)).log" 2>&1
  "$slung" eval --policy "$next" --episodes 20 --json "$out/bc$((k + 1))_eval.json" | tail -1 | sed "s|^|bc$((k + 1)): |" | tee -a "$out/dagger.log"
done
