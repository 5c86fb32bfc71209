#!/usr/bin/env bash
# race3: DAgger with a student that observes its previous action (experiments/notes/race-diary.md,
# "The previous action as an input"). The expert is the carried-plan MPPI around the PPO race3
# (`race3n-b` 31900, shipped before the ES stage; warm start, 256 samples, 50 + 25 steps, knots
# every 10, sigma 0.3, the critic of race3an-03 400: runs/race3an-03/model_400.pt, which
# `scripts/train-policies.sh race3` trains first), which flew session 15's 22 planned flights
# without a crash (runs/mppi/d0_s100.npz, d0_s200.npz: round 0;
# experiments/scripts/race3-mppi-dagger.sh). Its label depends on the plan it carries; the previous
# action shows most of that plan. The students observe the race3 task plus `[observation]
# previous_action` (84 values), fitted from that policy grown with zero weights (`distill
# --previous-action`): the task of policies/recipes/race3/es.toml.
# Round 0: the expert flies 16 flights alone; with ROUND0 set (default for TAG=p: session 15's
# two datasets) those are used instead and the script starts at round 1. Round k >= 1: the
# student ${TAG}s_k flies all steps in 8 flights and half of them in 8 more while the expert
# labels every state. After each round ${TAG}s_{k+1} is fitted to ROUND0 and all of the TAG's
# datasets so far and evaluated (20 episodes, seed 0). Resumable: a round whose datasets exist
# is not collected again. PLAN_EXTRA goes to the planner, e.g. "--plan-task
# policies/recipes/race3/cont2.toml" (TAG=q, the shipped race3: the samples keep 0.1 m off the frames).
# Usage: [TAG=p SEED_BASE=5000 ROUND0=... PLAN_EXTRA= DISTILL_EXTRA=] experiments/scripts/race3-prev-dagger.sh FIRST LAST
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$here"
py="${PY:-$HOME/.cache/slung/venv/bin/python}"
slung="${SLUNG:-${CARGO_TARGET_DIR:-$HOME/.cache/slung/target}/release/slung}"
out="${OUT:-runs/pa}"
expert="${EXPERT:-policies/checkpoints/race3n-b_31900.onnx}"
critic="${CRITIC:-runs/race3an-03/model_400.pt}"
tag="${TAG:-p}"; base="${SEED_BASE:-5000}"
if [[ "$tag" == p ]]; then default0="runs/mppi/d0_s100.npz runs/mppi/d0_s200.npz"; else default0=""; fi
read -r -a round0 <<< "${ROUND0-$default0}"
read -r -a distill_extra <<< "${DISTILL_EXTRA:-}"; read -r -a plan_extra <<< "${PLAN_EXTRA:-}"
mkdir -p "$out"
export PYTHONPATH="$here/python/train:$here/experiments/tools" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
plan=(--critic "$critic" --samples 256 --horizon 50 --knot 10 --sigma 0.3 --tail 25 --seconds 14 "${plan_extra[@]}")
fit() {  # fit ${tag}s$1 to round 0 and the given datasets, then evaluate it
  local name="${tag}s$1"; shift
  "$py" -m distill "$expert" "${round0[@]}" "$@" --previous-action --keep-crashed --crash-cut 0.2 \
      --epochs 150 --lr 1e-3 "${distill_extra[@]}" --out "$out/$name.onnx" > "$out/$name.log" 2>&1
  "$slung" eval --policy "$out/$name.onnx" --episodes 20 --json "$out/${name}_eval.json" | tail -1 \
      | sed "s|^|$name: |" | tee -a "$out/dagger.log"
}
first="${1:?first round}"; last="${2:?last round}"
if ((${#round0[@]} > 0)) && ((first == 0)); then echo "ROUND0 is given: start at round 1" >&2; exit 1; fi
task="$out/${tag}_task.toml"  # the expert's task with the previous action observed
"$py" -c "import sys; from slung_train.onnx_import import read_policy; from distill import PREVIOUS_ACTION_TOML
sys.stdout.write(read_policy(sys.argv[1])['task_spec'] + PREVIOUS_ACTION_TOML)" "$expert" > "$task"
if ((${#round0[@]} > 0)) && [[ ! -f "$out/${tag}s1.onnx" ]]; then fit 1; fi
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
  [[ -f "$a" ]] || { "$py" -m mppi "$expert" --task "$task" "${plan[@]}" "${sa[@]}" \
      --episodes 8 --seed $((base + 10 * k)) --dataset "$a.part.npz" --json "$out/$tag${k}a.json" > "$out/$tag${k}a.log" 2>&1 \
      && mv "$a.part.npz" "$a" & pids+=($!); }
  [[ -f "$b" ]] || { "$py" -m mppi "$expert" --task "$task" "${plan[@]}" "${sb[@]}" \
      --episodes 8 --seed $((base + 1 + 10 * k)) --dataset "$b.part.npz" --json "$out/$tag${k}b.json" > "$out/$tag${k}b.log" 2>&1 \
      && mv "$b.part.npz" "$b" & pids+=($!); }
  for p in "${pids[@]}"; do wait "$p"; done
  fit $((k + 1)) $(ls "$out"/"$tag"[0-9]*.npz | grep -v part)
done
