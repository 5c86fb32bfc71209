# Helpers for the staged training recipes (scripts/train-policies.sh,
# experiments/recipes/race3-scratch.sh); sourced, not run. Expects $here (the repository root).
# Checkpoints are looked for in runs/RUN/model_N.pt only: none are kept in the repository, so a
# stage whose checkpoints are absent is trained from its predecessor's.
train() { "$here/scripts/train.sh" "$@"; }
# `python -m MODULE ARGS…` in the training venv (train.sh has installed it by then).
python_m() { PYTHONPATH="$here/python/train" "${SLUNG_VENV:-$HOME/.cache/slung/venv}/bin/python" -m "$@"; }
common=(--envs 100 --seed 0 --threads 1)
latest() {  # latest checkpoint of run $1, or nothing
  local f
  for f in "runs/$1"/model_*.pt; do if [[ -f "$f" ]]; then echo "${f##*model_} $f"; fi; done \
    | sort -n | tail -n 1 | cut -d' ' -f2
}
step() { local f="${1##*model_}"; echo "${f%.pt}"; }
at() {  # checkpoint $2 of run $1 in runs/
  local f="runs/$1/model_$2.pt"
  if [[ -f "$f" ]]; then echo "$f"; return 0; fi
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
