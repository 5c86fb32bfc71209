"""Session 28: sha256 (first 16 hex digits) of the ES population's actions for fixed weights
and observations (race1's recipe pick, 33 members × 16 rows, perturbed as ES does), computed by
numpy's batched matmul and np.expm1 (the evaluator before this session) and by slung.ExactMlp.
Run under different OPENBLAS_CORETYPE / NPY_DISABLE_CPU_FEATURES (digest.sh): the numpy digest
moves with the CPU path, the exact one must not."""

import hashlib

import numpy as np

from slung_train import es, policy


def numpy_members(mean, denom, layers, obs):
    x = (obs - mean) / denom
    for i, (w, b) in enumerate(layers):
        x = np.matmul(x, w.transpose(0, 2, 1)) + b[:, None, :]
        if i < len(layers) - 1:
            x = policy.elu(x)
    return x


pop = es.Population("experiments/results/race1-recipe4/race1-recipe.onnx")
rng = np.random.default_rng(0)
theta = (pop.theta0[None] + 0.01 * pop.scale * rng.standard_normal((33, pop.theta0.size))).astype(np.float32)
obs = (pop.mean + 3 * pop.denom * rng.standard_normal((33, 16, pop.obs_dim))).astype(np.float32)
old = numpy_members(pop.mean, pop.denom, pop.unflat(theta), obs)
new = pop.act(pop.members(theta), obs)
h = lambda a: hashlib.sha256(np.ascontiguousarray(a, np.float32).tobytes()).hexdigest()[:16]
print(f"numpy {h(old)}  exact {h(new)}  max |numpy - exact| {float(np.abs(old - new).max()):.2e}")
