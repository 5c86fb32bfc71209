#!/usr/bin/env bash
# digest.py under each CPU path numpy can be told to take (see gen.sh).
set -euo pipefail
cd "$(dirname "$0")/../../.."
for v in "" OPENBLAS_CORETYPE=Haswell OPENBLAS_CORETYPE=Sandybridge OPENBLAS_CORETYPE=SkylakeX OPENBLAS_CORETYPE=Zen \
         "NPY_DISABLE_CPU_FEATURES=AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"; do
  printf '%-40s ' "${v:-default}"
  env OPENBLAS_NUM_THREADS=1 ${v:+"$v"} python experiments/results/exact-mlp/digest.py
done
