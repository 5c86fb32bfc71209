#!/usr/bin/env bash
# race3: DAgger with state-determined labels (experiments/notes/race-diary.md, "Fresh plans around the distilled policy").
# The expert is MPPI planning afresh at every step (--warm-start 0, one update) around the fast
# but crash-prone distilled policy bc4 (experiments/results/checkpoints/race3-bc4.onnx), so its label is a
# function of the state alone. Round 0: the expert flies 16 flights of 14 s. Round k >= 1: the
# student ${TAG}s_k flies (all steps in 8 flights, half in 8 more) and the expert labels every
# state. After each round ${TAG}s_{k+1} is fitted (from bc4) to all of the TAG's datasets so far
# and evaluated (20 episodes, seed 0). Resumable: a round whose datasets exist is not collected
# again. The runs in experiments/notes/race-diary.md: TAG=f (plain; its fs1 was fitted with CRASH_CUT=1);
# TAG=g SEED_BASE=3000 PLAN_EXTRA="--antithetic 1" DISTILL_EXTRA="--danger-only" (antithetic
# draws, and only the corrections at states where bc4 alone would crash are fitted);
# TAG=h SEED_BASE=4000 PLAN_EXTRA="--antithetic 1 --danger-average 8" DISTILL_EXTRA="--danger-only".
# Usage: [TAG=f SEED_BASE=2000 PLAN_EXTRA= DISTILL_EXTRA=] experiments/scripts/race3-fresh-dagger.sh FIRST_ROUND LAST_ROUND
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$here"
py="${PY:-$HOME/.cache/slung/venv/bin/python}"
slung="${SLUNG:-${CARGO_TARGET_DIR:-$HOME/.cache/slung/target}/release/slung}"
out="${OUT:-runs/fp}"
expert="${EXPERT:-experiments/results/checkpoints/race3-bc4.onnx}"
critic="${CRITIC:-runs/race3an-03/model_400.pt}"
tag="${TAG:-f}"; base="${SEED_BASE:-2000}"
read -r -a plan_extra <<< "${PLAN_EXTRA:-}"; read -r -a distill_extra <<< "${DISTILL_EXTRA:-}"
mkdir -p "$out"
export PYTHONPATH="$here/python/train:$here/experiments/tools" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
plan=(--critic "$critic" --samples 256 --horizon 50 --knot 10 --sigma 0.3 --tail 25 --seconds 14
      --warm-start 0 --iterations 1 "${plan_extra[@]}")
first="${1:?first round}"; last="${2:?last round}"
for ((k = first; k <= last; k++)); do
  a="$out/$tag${k}a.npz"; b="$out/$tag${k}b.npz"
  if ((k == 0)); then
    sa=(); sb=()
  else
    student="$out/${tag}s$k.onnx"
    [[ -f "$student" ]] || { echo "missing $student" >&2; exit 1; }
    sa=(--student "$student" --policy-share 1.0); sb=(--student "$student" --policy-share 0.5)
  fi
  pids=()
  [[ -f "$a" ]] || { "$py" -m mppi "$expert" "${plan[@]}" "${sa[@]}" --episodes 8 --seed $((base + 10 * k)) \
      --dataset "$a.part.npz" --json "$out/$tag${k}a.json" > "$out/$tag${k}a.log" 2>&1 && mv "$a.part.npz" "$a" & pids+=($!); }
  [[ -f "$b" ]] || { "$py" -m mppi "$expert" "${plan[@]}" "${sb[@]}" --episodes 8 --seed $((base + 1 + 10 * k)) \
      --dataset "$b.part.npz" --json "$out/$tag${k}b.json" > "$out/$tag${k}b.log" 2>&1 && mv "$b.part.npz" "$b" & pids+=($!); }
  for p in "${pids[@]}"; do wait "$p"; done
  name="${tag}s$((k + 1))"; next="$out/$name.onnx"
  "$py" -m distill "$expert" $(ls "$out"/"$tag"[0-9]*.npz | grep -v part) --keep-crashed \
      --crash-cut "${CRASH_CUT:-0.2}" --epochs 40 "${distill_extra[@]}" --out "$next" > "$out/$name.log" 2>&1
  "$slung" eval --policy "$next" --episodes 20 --json "$out/${name}_eval.json" | tail -1 \
      | sed "s|^|$name: |" | tee -a "$out/dagger.log"
done
