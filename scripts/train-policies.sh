#!/usr/bin/env bash
# Retrains the shipped policies from nothing, each by its recipe (policies/recipes/NAME/recipe.toml,
# policies/README.md): unattended, resumable (rerun the same command after a kill), the same
# policy bit for bit from the same command (tested on one machine; the PPO stages gave the same
# weights on two machines, and the ES stages' population runs on slung.ExactMlp, the same bits on
# every CPU, since session 28: experiments/results/exact-mlp/); its log goes beside the
# policy. The race recipes run on both cores (the same bits as on one). Long for them
# (budgets 1.5 h and 2.5 h of a 2-core machine): run it in the background (nohup).
# (The hand-staged routes of the race policies shipped until session 27 are research now:
# experiments/scripts/train-staged.sh race1-staged|race3-staged.)
# Each stage's task is an overlay in policies/recipes/ (policies/recipes/README.md).
# Usage: scripts/train-policies.sh [hover1|hover3|race1|race3]...
# (race1-recipe and race3-recipe, their names before session 27, are race1 and race3.)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
# shellcheck source=scripts/stages.sh
source "$here/scripts/stages.sh"
r=policies/recipes  # the task overlays of every stage (policies/recipes/README.md)
[[ $# -gt 0 ]] || set -- hover1 hover3 race1 race3
for what in "$@"; do
  case "$what" in
    hover1|hover3|race1|race3|race1-recipe|race3-recipe)
      # One recipe (policies/recipes/NAME/recipe.toml).
      p="${what%-recipe}"
      train --recipe "$p" --out "runs/recipes/$p" --export "policies/$p.onnx"
      cp "runs/recipes/$p/recipe.log" "policies/$p.recipe.log"
      cp "runs/recipes/$p/recipe_log.json" "policies/$p.recipe_log.json" ;;
    *) echo "unknown policy $what (hover1, hover3, race1, race3; the staged routes: experiments/scripts/train-staged.sh)" >&2; exit 2 ;;
  esac
done
