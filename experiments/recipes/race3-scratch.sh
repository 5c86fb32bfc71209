#!/usr/bin/env bash
# Not shipped: race3 from scratch on Split-S (experiments/notes/race-diary.md, "race3 from scratch
# at lower action noise" and "The replayed route onward"): 1500 iterations under the seed's reward
# with demo starts, 2000 under the continuous credit, 6600 of the margin fine-tune at std ≤ 1,
# then std 0.1 (≤ 0.15); then two gates in view from 11000, and the 0.05 m training margin from
# 2500 of that. Deterministic with these settings: a replay gives the same checkpoints. Each stage
# goes on from its latest checkpoint in runs/RUN/model_N.pt, and is skipped once it has reached
# its last iteration (going on within a stage is not bit for bit the uninterrupted run: the
# random streams start afresh at a resume). This was `scripts/train-policies.sh race3-scratch`;
# its checkpoints, once kept in policies/checkpoints, are no longer in the repository
# (experiments/notes/policies-history.md lists them and their evaluations).
# Usage: experiments/recipes/race3-scratch.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$here"
# shellcheck source=scripts/stages.sh
source "$here/scripts/stages.sh"
c=experiments/configs
d=(--demo experiments/results/pointmass_race3_demo.json --demo-fraction 0.3)
# (A stage whose successor has a checkpoint already is not needed.)
[[ -n "$(latest race3sdc-a)$(latest race3sdc-b)" ]] ||
  stage race3sd-a 1500 scratch --task race3 --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
[[ -n "$(latest race3sdc-b)" ]] ||
  stage race3sdc-a 3500 "$(latest race3sd-a)" --task $c/race3_cont.toml --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
stage race3sdc-b 10100 "$(latest race3sdc-a)" --task $c/race3_cont_fine.toml --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
[[ -n "$(latest race3sdg-a)$(latest race3sdg-m05)" ]] ||
  stage race3sdc-d 12400 "$(latest race3sdc-b)" --task $c/race3_cont_fine.toml --reset-std 0.1 --max-std 0.15 --entropy-coef 0.0
[[ -n "$(latest race3sdg-m05)" ]] ||
  stage race3sdg-a 2500 "init:$(at race3sdc-d 11000)" --grow-obs --task policies/recipes/race3/cont2.toml --max-std 0.15 --entropy-coef 0.0
stage race3sdg-m05 9100 "$(at race3sdg-a 2500)" --task $c/race3_cont2_m05.toml --max-std 0.15 --entropy-coef 0.0
