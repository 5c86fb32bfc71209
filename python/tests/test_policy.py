"""`slung_train.policy`: the one Python evaluator of an exported policy, against references that
do not run it (the Rust runtime, onnx's reference evaluator, a float64 forward from the file's raw
constants), and the users that run it (`es`, `flight`)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import REPO, rust_actions

onnx = pytest.importorskip("onnx")
from onnx import numpy_helper  # noqa: E402
from onnx.reference import ReferenceEvaluator  # noqa: E402

from slung_train import policy  # noqa: E402

#: The shipped policies (hover: 1 and 3 quads; race: 1 and 3 quads).
SHIPPED = [REPO / "policies" / f"{name}.onnx" for name in ("hover1", "hover3", "race1", "race3")]


def _observations(obs_dim: int, rows: int = 32, seed: int = 0) -> np.ndarray:
    """Observations on the scale the policies see (normalized ones about N(0, 1)) and some far
    outside it, float32."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(0.0, 1.0, size=(rows, obs_dim)).astype(np.float32)
    obs[-4:] *= 50.0
    return obs


def _float64_forward(path, obs: np.ndarray, magnitudes: bool = False) -> np.ndarray:
    """The exported graph in float64, from its raw initializers (Sub, Div, Gemm transB=1, Elu).
    With `magnitudes`, |normalized obs| through |weights| and |biases| instead, ELU (1-Lipschitz)
    left out: per output, the size of the sums whose float32 rounding the outputs carry (their
    worst case is several epsilons of it; the shipped policies' differences are below 0.15)."""
    model = onnx.load(str(path))
    inits = {i.name: numpy_helper.to_array(i).astype(np.float64) for i in model.graph.initializer}
    size = np.abs if magnitudes else (lambda v: v)
    x = obs.astype(np.float64)
    for node in model.graph.node:
        if node.op_type == "Sub":
            x = x - inits[node.input[1]]
        elif node.op_type == "Div":
            x = size(x / inits[node.input[1]])
        elif node.op_type == "Gemm":
            x = x @ size(inits[node.input[1]]).T + size(inits[node.input[2]])
        elif node.op_type == "Elu":
            if not magnitudes:
                x = np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))
        else:
            raise AssertionError(f"unexpected node {node.op_type}")
    return x


def _assert_float32_close(got: np.ndarray, want: np.ndarray, path, obs: np.ndarray) -> None:
    """`got` equals `want` up to float32 rounding: within one float32 epsilon of the rounding
    scale, plus 1e-6. (A fixed tolerance fails on large inputs: hover3's policy of session 25
    differs from float64 by 1.8e-5 at -0.474 on a row of observations 50 sigma out.)"""
    tol = np.finfo(np.float32).eps * _float64_forward(path, obs, magnitudes=True) + 1e-6
    err = np.abs(got.astype(np.float64) - want.astype(np.float64))
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol), f"{path.name}: {err[worst]:.3g} at {worst}, tolerance {tol[worst]:.3g}"


def test_the_rounding_tolerance_fails_a_wrong_graph():
    """The tolerance above catches an error far smaller than any wrong operation: the first
    layer's weights rounded to float16 (a relative error of at most 4.9e-4 each)."""
    path = SHIPPED[1]
    obs = _observations(policy.OnnxPolicy(path).obs_dim)
    model = onnx.load(str(path))
    gemm = next(n for n in model.graph.node if n.op_type == "Gemm")
    init = next(i for i in model.graph.initializer if i.name == gemm.input[1])
    w = numpy_helper.to_array(init).astype(np.float16).astype(np.float32)
    init.CopyFrom(numpy_helper.from_array(w, init.name))
    wrong = ReferenceEvaluator(model).run(None, {"obs": obs})[0]
    with pytest.raises(AssertionError):
        _assert_float32_close(wrong, _float64_forward(path, obs), path, obs)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_the_evaluator_computes_the_exported_graph(path):
    pol = policy.OnnxPolicy(path)
    obs = _observations(pol.obs_dim)
    got = pol(obs)
    assert got.dtype == np.float32 and got.shape == (len(obs), pol.act_dim)
    # float32 rounding only: against float64 maths and onnx's own evaluator of the graph.
    _assert_float32_close(got, _float64_forward(path, obs), path, obs)
    _assert_float32_close(got, ReferenceEvaluator(str(path)).run(None, {"obs": obs})[0], path, obs)
    # The metadata comes with it.
    assert pol.task_name == path.stem and "[" in pol.task_spec


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_the_evaluator_matches_the_rust_runtime(path, tmp_path):
    """What `slung eval` computes (tract, `slung policy-run`), to float32 rounding."""
    pol = policy.OnnxPolicy(path)
    obs = _observations(pol.obs_dim, seed=1)
    np.save(tmp_path / "obs.npy", obs)
    want = rust_actions(path, tmp_path / "obs.npy")
    _assert_float32_close(pol(obs), want, path, obs)


def test_rows_are_independent_and_the_batch_shape_is_free():
    pol = policy.OnnxPolicy(SHIPPED[3])
    obs = _observations(pol.obs_dim, rows=6)
    full = pol(obs)
    # A fixed order of arithmetic per row (slung.ExactMlp): one row at a time, or in another
    # batch shape, gives the same bits.
    np.testing.assert_array_equal(np.concatenate([pol(obs[i : i + 1]) for i in range(6)]), full)
    np.testing.assert_array_equal(pol(obs.reshape(2, 3, -1)).reshape(6, -1), full)


def test_members_with_the_policy_weights_compute_it_bit_for_bit():
    """`forward_members` (the ES population) with every member holding the file's weights gives
    exactly what `OnnxPolicy` does, member by member; a member's own weights change only its rows."""
    pol = policy.OnnxPolicy(SHIPPED[3])
    obs = _observations(pol.obs_dim, rows=3 * 8, seed=2).reshape(3, 8, -1)
    layers = [(np.stack([w] * 3), np.stack([b] * 3)) for w, b in pol.layers]
    layers[-1][1][1, 0] += 1.0  # member 1: the first action's bias, one more
    acts = policy.forward_members(pol.mean, pol.denom, layers, obs)
    for p in (0, 2):
        np.testing.assert_array_equal(acts[p], pol(obs[p]))
    diff = acts[1] - pol(obs[1])
    np.testing.assert_allclose(diff[:, 0], 1.0, atol=1e-5)
    np.testing.assert_array_equal(diff[:, 1:], 0.0)


def test_the_former_evaluators_are_this_one():
    """`es` and `flight` run this evaluator: the same arrays, bit for bit."""
    pytest.importorskip("slung")
    from slung_train import es, flight

    path = REPO / "policies" / "race3.onnx"
    pol = policy.OnnxPolicy(path)
    obs = _observations(pol.obs_dim, rows=5, seed=3)
    pop = es.Population(str(path))
    np.testing.assert_array_equal(pop.act(pop.members(pop.theta0[None]), obs[None])[0], pol(obs))
    assert flight.OnnxPolicy is policy.OnnxPolicy


def test_a_graph_of_another_form_is_refused(tmp_path):
    # The runtime's fixture has no normalizer and a Tanh head: not an exported slung policy.
    with pytest.raises(ValueError, match="expected the exported form Sub, Div"):
        policy.read_policy(REPO / "crates" / "policy-runtime" / "fixtures" / "mlp48x12.onnx")
    model = onnx.load(str(SHIPPED[0]))
    elu = next(n for n in model.graph.node if n.op_type == "Elu")
    elu.op_type = "Relu"
    onnx.save(model, str(tmp_path / "relu.onnx"))
    with pytest.raises(ValueError, match="expected the ELU after a layer"):
        policy.read_policy(tmp_path / "relu.onnx")
    del model.metadata_props[:]
    onnx.save(model, str(tmp_path / "bare.onnx"))
    with pytest.raises(ValueError, match="not a slung policy"):
        policy.read_policy(tmp_path / "bare.onnx")
