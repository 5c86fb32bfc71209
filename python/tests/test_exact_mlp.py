"""`slung.ExactMlp`, the evaluator under `slung_train.policy` and the ES population: its
arithmetic is fixed (the same bits on every CPU and in every process, whatever kernels numpy's
OpenBLAS picks), it is the definition it states, and bad input is refused by name."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

slung = pytest.importorskip("slung")

#: sha256 of `_outputs()`'s bytes, recorded when the evaluator was written (session 28). A CPU,
#: compiler or library whose arithmetic differed (another order of summation, a fused
#: multiply-add, another expm1) would change it: the ES stage's reproducibility across machines
#: rests on it.
RECORDED = "99c940a0ae60f5ccf26fb6a01651251701af3a37a734f8badd2542b9ab0bc087"

SCRIPT = """
import hashlib, sys
sys.path.insert(0, {here!r})
from test_exact_mlp import _outputs
print(hashlib.sha256(_outputs().tobytes()).hexdigest())
"""


def _net(members: int = 3, sizes=(42, 128, 128, 4), seed: int = 0):
    """A race-sized MLP of `members` weight sets, values from numpy's generator (exact integer
    and float64 arithmetic, the same on every machine), and its float32 arrays."""
    rng = np.random.default_rng(seed)
    mean = rng.uniform(-1, 1, sizes[0]).astype(np.float32)
    denom = rng.uniform(0.5, 2, sizes[0]).astype(np.float32)
    ws = [rng.uniform(-0.3, 0.3, (members, o, i)).astype(np.float32) for i, o in zip(sizes, sizes[1:])]
    bs = [rng.uniform(-0.3, 0.3, (members, o)).astype(np.float32) for o in sizes[1:]]
    return mean, denom, ws, bs


def _outputs() -> np.ndarray:
    mean, denom, ws, bs = _net()
    obs = np.random.default_rng(1).uniform(-4, 4, (3, 10, 42)).astype(np.float32)
    return slung.ExactMlp(mean, denom, ws, bs).forward(obs)


def _definition(mean, denom, ws, bs, p, row) -> np.ndarray:
    """The stated arithmetic one float32 operation at a time: products summed in input order
    from 0, then the bias; ELU's expm1 from float64 (musl's float32 expm1 is within an ulp of it)."""
    x = (row - mean) / denom
    for k, (w, b) in enumerate(zip(ws, bs)):
        y = np.zeros(w.shape[1], np.float32)
        for i in range(w.shape[2]):
            y = y + x[i] * w[p, :, i]
        y = y + b[p]
        if k < len(ws) - 1:
            neg = np.expm1(np.minimum(y, 0).astype(np.float64)).astype(np.float32)
            y = np.where(y > 0, y, neg)
        x = y
    return x


def test_the_outputs_are_the_recorded_bits():
    assert hashlib.sha256(_outputs().tobytes()).hexdigest() == RECORDED


@pytest.mark.parametrize(
    "env",
    [{"OPENBLAS_CORETYPE": "Haswell"}, {"OPENBLAS_CORETYPE": "Sandybridge"}, {"OPENBLAS_CORETYPE": "Zen"}],
    ids=lambda e: e["OPENBLAS_CORETYPE"],
)
def test_numpy_kernels_chosen_by_cpu_do_not_change_a_bit(env):
    """In a fresh process told to use another CPU's BLAS kernels (which changes numpy's matmul:
    experiments/results/exact-mlp/digest.txt), the same bits."""
    here = os.path.dirname(__file__)
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(here=here)],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        check=True,
    )
    assert done.stdout.strip() == hashlib.sha256(_outputs().tobytes()).hexdigest()


def test_it_computes_its_stated_arithmetic():
    """Sums in input order, float32 throughout: equal to the definition, step by step, up to
    the expm1 (musl's float32 one against float64's rounded: an ulp at most)."""
    mean, denom, ws, bs = _net(members=2, sizes=(9, 16, 12, 3), seed=4)
    obs = np.random.default_rng(5).uniform(-3, 3, (2, 5, 9)).astype(np.float32)
    got = slung.ExactMlp(mean, denom, ws, bs).forward(obs)
    assert got.shape == (2, 5, 3) and got.dtype == np.float32
    want = np.array([[_definition(mean, denom, ws, bs, p, obs[p, r]) for r in range(5)] for p in range(2)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    # Without a hidden layer there is no expm1: then it is the definition to the bit.
    mean, denom, ws, bs = _net(members=2, sizes=(9, 3), seed=6)
    got = slung.ExactMlp(mean, denom, ws, bs).forward(obs)
    want = np.array([[_definition(mean, denom, ws, bs, p, obs[p, r]) for r in range(5)] for p in range(2)])
    np.testing.assert_array_equal(got, want)


def test_each_member_runs_its_own_weights_on_its_own_rows():
    mean, denom, ws, bs = _net(members=3)
    obs = np.random.default_rng(2).uniform(-2, 2, (3, 4, 42)).astype(np.float32)
    all3 = slung.ExactMlp(mean, denom, ws, bs).forward(obs)
    for p in range(3):
        one = slung.ExactMlp(mean, denom, [w[p : p + 1] for w in ws], [b[p : p + 1] for b in bs]).forward(
            obs[p : p + 1]
        )
        np.testing.assert_array_equal(one[0], all3[p])
    assert not np.array_equal(all3[0], all3[1])


def test_bad_input_is_refused_by_name():
    mean, denom, ws, bs = _net(members=2, sizes=(5, 4, 2))
    with pytest.raises(TypeError, match="mean must have dtype float32"):
        slung.ExactMlp(mean.astype(np.float64), denom, ws, bs)
    with pytest.raises(ValueError, match="weights\\[1\\] has 1 members"):
        slung.ExactMlp(mean, denom, [ws[0], ws[1][:1]], [bs[0], bs[1][:1]])
    with pytest.raises(ValueError, match="layer 1 takes 3 inputs"):
        slung.ExactMlp(mean, denom, [ws[0], ws[1][:, :, :3]], bs)
    with pytest.raises(ValueError, match="one of each per layer"):
        slung.ExactMlp(mean, denom, ws, bs[:1])
    with pytest.raises(ValueError, match="positive"):
        slung.ExactMlp(mean, -denom, ws, bs)
    net = slung.ExactMlp(mean, denom, ws, bs)
    assert (net.members, net.obs_dim, net.act_dim) == (2, 5, 2)
    with pytest.raises(ValueError, match=r"obs must have shape \(2, rows, 5\)"):
        net.forward(np.zeros((3, 1, 5), np.float32))
    with pytest.raises(TypeError, match="obs must be a 3-D numpy.ndarray"):
        net.forward([[0.0] * 5])
