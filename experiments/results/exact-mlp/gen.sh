#!/usr/bin/env bash
# Session 28: race1's recipe ES stage (`policies/recipes/race1/recipe.toml`'s [es], seed 0) from
# the recipe's PPO pick (`fine2` 6599, ../race1-recipe4/race1-recipe.onnx) for GENS generations,
# once per CPU code path that numpy can be told to take: OpenBLAS's kernels (OPENBLAS_CORETYPE)
# and numpy's own SIMD dispatch (NPY_DISABLE_CPU_FEATURES). Writes OUT/<variant>/log.jsonl.
# With the exact evaluator (slung.ExactMlp) every variant must log the same scores; with
# numpy's matmul they did not (../race1-recipe4/coretype/).
set -euo pipefail
cd "$(dirname "$0")/../../.."
out="${OUT:-runs/exact-mlp}"
gens="${GENS:-3}"
run() {
  local name="$1"; shift
  rm -rf "$out/$name"
  env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 "$@" python -m slung_train.es \
    experiments/results/race1-recipe4/race1-recipe.onnx --out "$out/$name" --generations "$gens" --seed 0 \
    --export-every 1000 --population 32 --starts 16 --seconds 23.0 --sigma 0.01 --lr 0.001 --objective return \
    --crash-cost 50.0 --lap-target 6.8 --lap-weight 500.0 --start-seed 1000 --openings train >/dev/null
  echo "$name: $(python -c "import json,sys; print([round(json.loads(l)['score_centre'], 9) for l in open(sys.argv[1])])" "$out/$name/log.jsonl")"
}
run default
run Haswell OPENBLAS_CORETYPE=Haswell
run Sandybridge OPENBLAS_CORETYPE=Sandybridge
run SkylakeX OPENBLAS_CORETYPE=SkylakeX
run Zen OPENBLAS_CORETYPE=Zen
run no-avx512 NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
