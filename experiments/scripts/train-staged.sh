#!/usr/bin/env bash
# The hand-staged routes of the race policies shipped until session 27 (experiments/results/staged/;
# iteration counts are the ones those runs actually ran, runs stopped by hand at a checkpoint
# written with the count they reached); moved here from scripts/train-policies.sh in session 34
# (issue 41: the product's scripts hold the recipes only). Each stage's task is an overlay in
# policies/recipes/ (policies/recipes/README.md); run from the repository root.
# Usage: experiments/scripts/train-staged.sh race1-staged|race3-staged...
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$here"
# shellcheck source=scripts/stages.sh
source "$here/scripts/stages.sh"
export PYTHONPATH="$here/python/train:$here/experiments/tools"
r=policies/recipes  # the task overlays of every stage (policies/recipes/README.md)
[[ $# -gt 0 ]] || set -- race1-staged race3-staged
for what in "$@"; do
  case "$what" in
    race1-staged)
      # From scratch on Split-S with demo starts on the point-mass line: 600 iterations under
      # the seed's passage credit (progress to the opening), then the continuous credit, both
      # with distributed init + curriculum and action noise std ≤ 1; then a low-noise fine-tune
      # with the training gate margin; then a warm start observing the next two gates (grown
      # observation, optimizer kept); pick by evaluation (policies/README.md, docs/race.md).
      # Stages 1-4 are the replay of session 12 (experiments/notes/race-diary.md, "The replayed route onward"), bit
      # for bit with these settings; then the 0.05 m and no training margin, which made the shipped race1.
      d=(--demo "$r/race1/pointmass_demo.json" --demo-fraction 0.3)
      # Each stage goes on from its latest checkpoint in runs/, and a stage whose successor
      # has a checkpoint is skipped.
      [[ -n "$(latest race1so-b)$(latest race1so-c)" ]] || {
        stage race1so-a 599 scratch --task "$r/race1/scratch_open.toml" --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
        stage race1so-a 3500 "$(latest race1so-a)" --task "$r/race1/cont.toml" --max-std 1.0 --entropy-coef 0.005 "${d[@]}"
      }
      [[ -n "$(latest race1so-c)$(latest race1sm-a)$(latest race1sz-r)" ]] ||
        stage race1so-b 5600 "$(latest race1so-a)" --task "$r/race1/cont_fine.toml" --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
      [[ -n "$(latest race1sm-a)$(latest race1sz-r)" ]] || {
        stage race1so-c 3100 "init:$(latest race1so-b)" --grow-obs --task "$r/race1/cont2.toml" --max-std 1.0 --entropy-coef 0.0
        stage race1so-c 3900 "$(latest race1so-c)" --task "$r/race1/cont2.toml" --max-std 1.0 --entropy-coef 0.0
      }
      # Then the training gate margin: 0.05 m, then none, then none with a floor on the action
      # noise (session 13, experiments/notes/race-diary.md, "No training margin").
      [[ -n "$(latest race1sz-r)" ]] ||
        stage race1sm-a 4200 "$(at race1so-c 3900)" --task "$r/race1/cont2_m05.toml" --max-std 1.0 --entropy-coef 0.0
      [[ -n "$(latest race1sz-f)" ]] ||
        stage race1sz-r 4840 "$(at race1sm-a 4200)" --task "$r/race1/cont2_m00.toml" --max-std 1.0 --entropy-coef 0.0 --save-interval 20
      # Going on with the action std floored at 0.02 (it had fallen to 0.02 by 4840) and fresh
      # random streams (seed 3).
      stage race1sz-f 5260 "$(at race1sz-r 4840)" --task "$r/race1/cont2_m00.toml" --seed 3 --min-std 0.02 --max-std 1.0 --entropy-coef 0.0 --save-interval 20
      python_m slung_train.export "$(at race1sz-f 5260)" --out experiments/results/staged/race1.onnx ;;
    race3-staged)
      # Progressive: circle → figure-8 → Split-S (warm starts), action noise std ≤ 1; then
      # low-noise fine-tunes with the training gate margin, the last four with the progress
      # reward measured to the gate openings (the last two with a lighter crash penalty); then
      # a warm start observing the next two gates (grown observation, optimizer kept); then three
      # fine-tunes with the gate passage credited as a potential, and two with less action noise
      # (std 0.08, then 0.04, fixed learning rates); pick by evaluation.
      b=(--max-std 1.0 --entropy-coef 0.005 --set sim.substeps=2)  # the built-ins at the 10 ms step of then
      train --task race3_circle --iterations 300 "${common[@]}" --out runs/race3b-circle --save-interval 50 --no-export "${b[@]}"
      train --task race3_figure8 --init-from runs/race3b-circle/model_299.pt --iterations 300 "${common[@]}" --out runs/race3b-figure8 --save-interval 50 --no-export "${b[@]}"
      train --task race3 --init-from runs/race3b-figure8/model_299.pt --iterations 5201 "${common[@]}" --out runs/race3b-a --save-interval 100 --no-export "${b[@]}"
      train --resume runs/race3b-a/model_5200.pt --task "$r/race3/margin.toml" --iterations 2000 --threads 1 --out runs/race3b-b --save-interval 100 --no-export --reset-std 0.3 --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3b-b/model_7200.pt --task "$r/race3/margin.toml" --iterations 2300 --threads 1 --out runs/race3b-c --save-interval 100 --no-export --reset-std 0.15 --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3b-c/model_9500.pt --task "$r/race3/opening.toml" --iterations 2900 --threads 1 --out runs/race3o-a --save-interval 100 --no-export --reset-std 0.15 --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-a/model_12400.pt --task "$r/race3/opening.toml" --iterations 2800 --threads 1 --out runs/race3o-b --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-b/model_15200.pt --task "$r/race3/opening_bold.toml" --iterations 3000 --threads 1 --out runs/race3o-bold --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3o-bold/model_18200.pt --task "$r/race3/opening_bold.toml" --iterations 1500 --threads 1 --out runs/race3o-bold2 --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --init-from runs/race3o-bold2/model_19700.pt --grow-obs --task "$r/race3/opening_bold2g.toml" --iterations 11101 "${common[@]}" --out runs/race3g2-a --save-interval 100 --no-export --max-std 0.3 --entropy-coef 0.0
      train --resume runs/race3g2-a/model_11100.pt --task "$r/race3/cont2.toml" --iterations 4000 --threads 1 --out runs/race3c-a --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-a/model_15100.pt --task "$r/race3/cont2.toml" --iterations 6700 --threads 1 --out runs/race3c-b --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-b/model_21800.pt --task "$r/race3/cont2.toml" --iterations 2300 --threads 1 --out runs/race3c-e --save-interval 100 --no-export --max-std 1.0 --entropy-coef 0.0
      train --resume runs/race3c-e/model_24100.pt --task "$r/race3/cont2.toml" --iterations 2600 --threads 1 --out runs/race3n-a --save-interval 100 --no-export --reset-std 0.08 --max-std 0.1 --entropy-coef 0.0 --schedule fixed --lr 5e-6
      train --resume runs/race3n-a/model_26700.pt --task "$r/race3/cont2.toml" --iterations 5200 --threads 1 --out runs/race3n-b --save-interval 100 --no-export --reset-std 0.04 --max-std 0.05 --entropy-coef 0.0 --schedule fixed --lr 2.5e-6
      python_m slung_train.export runs/race3n-b/model_31900.pt --out policies/checkpoints/race3n-b_31900.onnx
      # The critic the DAgger planner values a sample's last state with: race3n-b 31900 with a
      # critic fitted to it (anchored to the actor, C = 0.3), 400 iterations (the run was
      # stopped by hand at 400 of --iterations 1400; nothing in it depends on the total).
      [[ -f runs/race3an-03/model_400.pt ]] ||
        train --init-from policies/checkpoints/race3n-b_31900.onnx --task "$r/race3/cont2_m00.toml" --iterations 401 --critic-warmup 200 "${common[@]}" --out runs/race3an-03 --save-interval 50 --no-export --reset-std 0.04 --max-std 0.05 --entropy-coef 0.0 --schedule fixed --lr 5e-6 --anchor-coef 0.3
      # Then DAgger into a student observing its previous action (qs5; task $r/race3/es.toml),
      # and evolution strategies on its weights (policies/README.md, "race3").
      TAG=q SEED_BASE=6000 CRITIC=runs/race3an-03/model_400.pt PLAN_EXTRA="--plan-task $r/race3/cont2.toml" experiments/scripts/race3-prev-dagger.sh 0 4
      cp runs/pa/qs5.onnx policies/checkpoints/race3-qs5.onnx
      OUT=experiments/results/staged/race3.onnx experiments/scripts/race3-es.sh ;;
    *) echo "unknown route $what (race1-staged, race3-staged)" >&2; exit 2 ;;
  esac
done
