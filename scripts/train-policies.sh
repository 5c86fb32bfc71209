#!/usr/bin/env bash
# Retrains the shipped policies the way they were trained (policies/README.md). Long: run it in
# the background (nohup). Iteration counts are the ones the shipped runs actually ran; runs
# that were stopped by hand at a checkpoint are written here with the count they reached.
# Usage: scripts/train-policies.sh [hover1|hover3|race1|race3|race3-scratch]...
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
train() { "$here/scripts/train.sh" "$@"; }
# `python -m MODULE ARGS…` in the training venv (train.sh has installed it by then).
python_m() { PYTHONPATH="$here/python/train" "${SLUNG_VENV:-$HOME/.cache/slung/venv}/bin/python" -m "$@"; }
common=(--envs 100 --seed 0 --threads 1)
latest() {  # latest checkpoint of run $1, or nothing
  local f
  for f in "runs/$1"/model_*.pt "policies/checkpoints/$1"_model_*.pt; do if [[ -f "$f" ]]; then echo "${f##*model_} $f"; fi; done \
    | sort -n | tail -n 1 | cut -d' ' -f2
}
step() { local f="${1##*model_}"; echo "${f%.pt}"; }
at() {  # checkpoint $2 of run $1 in runs/ or policies/checkpoints/
  local f
  for f in "runs/$1/model_$2.pt" "policies/checkpoints/$1_model_$2.pt"; do
    if [[ -f "$f" ]]; then echo "$f"; return 0; fi
  done
  echo "no checkpoint $2 of run $1" >&2
  return 1
}
# stage RUN LAST FROM ARGS…: train RUN up to iteration LAST, from its own latest checkpoint
# or else from FROM: "scratch", a checkpoint to resume, or "init:CHECKPOINT" for a warm start
# (--init-from; its iterations count from 0). Going on from the run's own checkpoint drops
# --reset-std and --grow-obs, which belong to the stage's first start.
stage() {
  local run="$1" last="$2" from="$3" ck
  shift 3
  ck="$(latest "$run")"
  if [[ -n "$ck" ]]; then
    (( $(step "$ck") >= last )) && return 0
    from="$ck"
    local a=() i
    for ((i = 1; i <= $#; i++)); do
      case "${!i}" in
        --reset-std) i=$((i + 1)) ;;
        --grow-obs) ;;
        *) a+=("${!i}") ;;
      esac
    done
    set -- "${a[@]}"
  fi
  if [[ "$from" == scratch ]]; then
    train --iterations $((last + 1)) "${common[@]}" --out "runs/$run" --save-interval 100 --no-export "$@"
  elif [[ "$from" == init:* ]]; then
    train --init-from "${from#init:}" --iterations $((last + 1)) "${common[@]}" --out "runs/$run" --save-interval 100 --no-export "$@"
  else
    train --resume "$from" --iterations $((last - $(step "$from"))) "${common[@]}" --out "runs/$run" --save-interval 100 --no-export "$@"
  fi
}
[[ $# -gt 0 ]] || set -- hover1 hover3 race1 race3
for what in "$@"; do
  case "$what" in
    hover1)
      train --task configs/hover1_precise.toml --iterations 800 "${common[@]}" --out runs/hover1-v2 --export policies/hover1.onnx ;;
    hover3)
      train --task hover3 --iterations 1000 "${common[@]}" --out runs/hover3-a --export policies/hover3.onnx ;;
    race1)
      # From scratch on Split-S with demo starts on the point-mass line: 600 iterations under
      # the seed's passage credit (progress to the opening), then the continuous credit, both
      # with distributed init + curriculum and action noise std ≤ 1; then a low-noise fine-tune
      # with the training gate margin; then a warm start observing the next two gates (grown
      # observation, optimizer kept); pick by evaluation (policies/README.md, docs/race.md).
      # Stages 1-4 are the replay of session 12 (docs/race.md, "The replayed route onward"), bit
      # for bit with these settings; then the 0.05 m and no training margin, which made the shipped race1.
      d=(--demo docs/results/pointmass_race1_demo.json --demo-fraction 0.3)
      # Each stage goes on from its latest checkpoint in runs/ or policies/checkpoints/ (as
      # race3-scratch below), and a stage whose successor has a checkpoint is skipped.
      [[ -n "$(latest race1so-b)$(latest race1so-c)" ]] || {
        stage race1so-a 599 scratch --task configs/race1_scratch_open.toml --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
        stage race1so-a 3500 "$(latest race1so-a)" --task configs/race1_cont.toml --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
      }
      [[ -n "$(latest race1so-c)$(latest race1sm-a)$(latest race1sz-r)" ]] ||
        stage race1so-b 5600 "$(latest race1so-a)" --task configs/race1_cont_fine.toml --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
      [[ -n "$(latest race1sm-a)$(latest race1sz-r)" ]] || {
        stage race1so-c 3100 "init:$(latest race1so-b)" --grow-obs --task configs/race1_cont2.toml --max-std 1.0 --entropy-coef 0.0
        stage race1so-c 3900 "$(latest race1so-c)" --task configs/race1_cont2.toml --max-std 1.0 --entropy-coef 0.0
      }
      # Then the training gate margin: 0.05 m, then none, then none with a floor on the action
      # noise (session 13, docs/race.md "No training margin").
      [[ -n "$(latest race1sz-r)" ]] ||
        stage race1sm-a 4200 "$(at race1so-c 3900)" --task configs/race1_cont2_m05.toml --max-std 1.0 --entropy-coef 0.0
      [[ -n "$(latest race1sz-f)" ]] ||
        stage race1sz-r 4840 "$(at race1sm-a 4200)" --task configs/race1_cont2_m00.toml --max-std 1.0 --entropy-coef 0.0 --save-interval 20
      # Going on with the action std floored at 0.02 (it had fallen to 0.02 by 4840) and fresh
      # random streams (seed 3).
      stage race1sz-f 5260 "$(at race1sz-r 4840)" --task configs/race1_cont2_m00.toml --seed 3 --min-std 0.02 --max-std 1.0 --entropy-coef 0.0 --save-interval 20
      python_m slung_train.export "$(at race1sz-f 5260)" --out policies/race1.onnx ;;
    race3)
      # Progressive: circle → figure-8 → Split-S (warm starts), action noise std ≤ 1; then
      # low-noise fine-tunes with the training gate margin, the last four with the progress
      # reward measured to the gate openings (the last two with a lighter crash penalty); then
      # a warm start observing the next two gates (grown observation, optimizer kept); then three
      # fine-tunes with the gate passage credited as a potential, and two with less action noise
      # (std 0.08, then 0.04, fixed learning rates); pick by evaluation.
      b=(--max-std 1.0 --entropy-coef 0.005)
      train --task crates/tasks/configs/race3_circle.toml --iterations 300 "${common[@]}" --out runs/race3b-circle --save-interval 50 --no-export "${b[@]}"
      train --task crates/tasks/configs/race3_figure8.toml --init-from runs/race3b-circle/model_299.pt --iterations 300 "${common[@]}" --out runs/race3b-figure8 --save-interval 50 --no-export "${b[@]}"
      train --task crates/tasks/configs/race3.toml --init-from runs/race3b-figure8/model_299.pt --iterations 5201 "${common[@]}" --out runs/race3b-a --save-interval 100 --no-export "${b[@]}"
      train --resume runs/race3b-a/model_5200.pt --task configs/race3_margin.toml --iterations 2000 --threads 1 --out runs/race3b-b --save-interval 100 --no-export --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3b-b/model_7200.pt --task configs/race3_margin.toml --iterations 2300 --threads 1 --out runs/race3b-c --save-interval 100 --no-export --reset-std 0.15 --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3b-c/model_9500.pt --task configs/race3_opening.toml --iterations 2900 --threads 1 --out runs/race3o-a --save-interval 100 --no-export --reset-std 0.15 --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-a/model_12400.pt --task configs/race3_opening.toml --iterations 2800 --threads 1 --out runs/race3o-b --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-b/model_15200.pt --task configs/race3_opening_bold.toml --iterations 3000 --threads 1 --out runs/race3o-bold --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-bold/model_18200.pt --task configs/race3_opening_bold.toml --iterations 1500 --threads 1 --out runs/race3o-bold2 --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --init-from runs/race3o-bold2/model_19700.pt --grow-obs --task configs/race3_opening_bold2g.toml --iterations 11101 "${common[@]}" --out runs/race3g2-a --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3g2-a/model_11100.pt --task configs/race3_cont2.toml --iterations 4000 --threads 1 --out runs/race3c-a --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-a/model_15100.pt --task configs/race3_cont2.toml --iterations 6700 --threads 1 --out runs/race3c-b --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-b/model_21800.pt --task configs/race3_cont2.toml --iterations 2300 --threads 1 --out runs/race3c-e --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-e/model_24100.pt --task configs/race3_cont2.toml --iterations 2600 --threads 1 --out runs/race3n-a --save-interval 100 --no-export --reset-std 0.08 --max-std 0.1 --entropy-coef 0.0 --schedule fixed --lr 5e-6
      train --resume runs/race3n-a/model_26700.pt --task configs/race3_cont2.toml --iterations 5200 --threads 1 --out runs/race3n-b --save-interval 100 --no-export --reset-std 0.04 --max-std 0.05 --entropy-coef 0.0 --schedule fixed --lr 2.5e-6
      python_m slung_train.export runs/race3n-b/model_31900.pt --out policies/checkpoints/race3n-b_31900.onnx
      # Then DAgger into a student observing its previous action (qs5), and evolution
      # strategies on its weights (policies/README.md, "DAgger and ES").
      TAG=q SEED_BASE=6000 PLAN_EXTRA="--plan-task configs/race3_cont2_m10.toml" scripts/race3-prev-dagger.sh 0 4
      cp runs/pa/qs5.onnx policies/checkpoints/race3-qs5.onnx
      OUT=policies/race3.onnx scripts/race3-es.sh ;;
    race3-scratch)
      # Not shipped: race3 from scratch on Split-S (docs/race.md, "race3 from scratch at lower
      # action noise"): 1500 iterations under the seed's reward with demo starts, 2000 under the
      # continuous credit, 6600 of the margin fine-tune at std ≤ 1, then std 0.1 (≤ 0.15).
      # Deterministic with these settings: a replay gives the same checkpoints. Each stage goes
      # on from its latest checkpoint in runs/ or policies/checkpoints/ (RUN_model_N.pt), and is
      # skipped once it has reached its last iteration (going on within a stage is not bit for bit
      # the uninterrupted run: the random streams start afresh at a resume).
      d=(--demo docs/results/pointmass_race3_demo.json --demo-fraction 0.3)
      # (A stage whose successor has a checkpoint already is not needed.)
      [[ -n "$(latest race3sdc-a)$(latest race3sdc-b)" ]] ||
        stage race3sd-a 1500 scratch --task crates/tasks/configs/race3.toml --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
      [[ -n "$(latest race3sdc-b)" ]] ||
        stage race3sdc-a 3500 "$(latest race3sd-a)" --task configs/race3_cont.toml --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
      stage race3sdc-b 10100 "$(latest race3sdc-a)" --task configs/race3_cont_fine.toml --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
      [[ -n "$(latest race3sdg-a)$(latest race3sdg-m05)" ]] ||
        stage race3sdc-d 12400 "$(latest race3sdc-b)" --task configs/race3_cont_fine.toml --reset-std 0.1 --max-std 0.15 --entropy-coef 0.0
      # Then (docs/race.md, "The replayed route onward"): two gates in view from 11000, and the
      # 0.05 m training margin from 2500 of that.
      [[ -n "$(latest race3sdg-m05)" ]] ||
        stage race3sdg-a 2500 "init:$(at race3sdc-d 11000)" --grow-obs --task configs/race3_cont2.toml --max-std 0.15 --entropy-coef 0.0
      stage race3sdg-m05 9100 "$(at race3sdg-a 2500)" --task configs/race3_cont2_m05.toml --max-std 0.15 --entropy-coef 0.0 ;;
    *) echo "unknown policy $what (hover1, hover3, race1, race3, race3-scratch)" >&2; exit 2 ;;
  esac
done
