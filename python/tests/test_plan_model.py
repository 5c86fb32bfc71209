"""The CasADi model of `slung_plan.model` against the Rust one (`slung.Dynamics`).

At 1200 random states of random systems (n = 1, 2, 3, 4; random masses, full inertia
tensors, link lengths, mixer geometry and attachment points rho_i ≠ 0), with random unit
quaternions, random link directions with omega_i ⟂ q_i, random rates and wrench inputs from
random motor thrusts within [0, f_max], the two derivatives and link tensions agree.

Relative error, precisely: the derivative is split into its physical blocks (x0dot, v0dot,
R0dot, Omega0dot; per link q_idot, omega_idot; per quad R_idot, Omega_idot) and for each block
b of each sample ``max_k |casadi_k - rust_k| / max(max_k |rust_k|, 1)`` over the block's
components must be ≤ 1e-9 (so relative to the block's size wherever that exceeds 1 in SI
units, absolute below); tensions likewise with the block of all n tensions of the sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SLUNG_MISSING

pytest.importorskip("casadi", reason="casadi is not installed (python/requirements.txt)")
pytest.importorskip("slung", reason=SLUNG_MISSING)

import casadi as ca  # noqa: E402

import slung  # noqa: E402
from slung_plan import model as cm  # noqa: E402

TOLERANCE = 1e-9
SYSTEMS_PER_N = 5
STATES_PER_SYSTEM = 60


def _toml_floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _random_inertia(rng: np.random.Generator) -> np.ndarray:
    """A symmetric positive definite tensor of a few 1e-3 kg m², not diagonal."""
    a = rng.normal(size=(3, 3)) * 0.03
    j = a @ a.T + np.diag(rng.uniform(1e-3, 4e-3, 3))
    return 0.5 * (j + j.T)


def _inertia_toml(j: np.ndarray) -> str:
    return "[" + ", ".join(_toml_floats(row) for row in j) + "]"


def random_system_toml(n: int, rng: np.random.Generator) -> str:
    """A system spec (TOML) of n quads with random parameters and attachments."""
    lines = [
        f"gravity = {rng.uniform(9.0, 10.0)!r}",
        "[payload]",
        f"mass = {rng.uniform(0.2, 1.5)!r}",
        f"inertia = {_inertia_toml(_random_inertia(rng))}",
    ]
    for _ in range(n):
        lines += [
            "[[quads]]",
            f"mass = {rng.uniform(0.5, 1.0)!r}",
            f"inertia = {_inertia_toml(_random_inertia(rng))}",
            f"link_length = {rng.uniform(0.2, 1.5)!r}",
            f"attachment = {_toml_floats(rng.uniform(-0.3, 0.3, 3))}",
        ]
    lines += [
        "[actuator]",
        f"arm_length = {rng.uniform(0.1, 0.3)!r}",
        f"torque_coefficient = {rng.uniform(0.005, 0.03)!r}",
    ]
    return "\n".join(lines) + "\n"


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def random_state(p: cm.SystemParams, rng: np.random.Generator) -> np.ndarray:
    """A random state on the manifolds (unit quaternions and links, omega_i ⟂ q_i)."""
    x = np.zeros(p.state_dim)
    x[0:3] = rng.uniform(-10.0, 10.0, 3)
    x[3:6] = rng.normal(size=3) * 5.0
    x[6:10] = _unit(rng.normal(size=4))
    x[10:13] = rng.normal(size=3) * 5.0
    for i in range(p.n):
        lo, qo = cm.link_offset(i), cm.quad_offset(p.n, i)
        q = _unit(rng.normal(size=3))
        w = rng.normal(size=3) * 3.0
        x[lo : lo + 3] = q
        x[lo + 3 : lo + 6] = w - np.dot(q, w) * q
        x[qo : qo + 4] = _unit(rng.normal(size=4))
        x[qo + 4 : qo + 7] = rng.uniform(-1.5, 1.5, 3) * p.max_body_rate
    return x


def blocks(n: int) -> list[slice]:
    """The physical blocks of a derivative of n quads."""
    out = [slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13)]
    for i in range(n):
        lo, qo = cm.link_offset(i), cm.quad_offset(n, i)
        out += [slice(lo, lo + 3), slice(lo + 3, lo + 6), slice(qo, qo + 4), slice(qo + 4, qo + 7)]
    return out


def block_error(a: np.ndarray, b: np.ndarray, sl: slice) -> float:
    """max |a - b| over the block, over max(max |b|, 1) there."""
    return float(np.max(np.abs(a[sl] - b[sl])) / max(np.max(np.abs(b[sl])), 1.0))


def _compare_system(dyn: slung.Dynamics, rng: np.random.Generator, states: int) -> dict[str, float]:
    """Largest block errors of derivative, tensions and mixer over `states` random states."""
    p = cm.params_of(dyn)
    f = cm.model_function(p).map(states)
    fmax = p.max_motor_thrust
    xs = np.stack([random_state(p, rng) for _ in range(states)], axis=1)
    motors = rng.uniform(0.0, fmax, (4 * p.n, states))
    wrenches = np.stack([dyn.wrench_from_motors(motors[:, k]) for k in range(states)], axis=1)
    mix = ca.Function("mix", [m := ca.SX.sym("m", 4 * p.n)], [cm.wrench_from_motors(p, m)])
    xdot, tension = (np.array(v) for v in f(xs, wrenches))
    worst = {"derivative": 0.0, "tension": 0.0, "mixer": 0.0}
    for k in range(states):
        rust = dyn.derivative(xs[:, k], wrenches[:, k], "wrench")
        for sl in blocks(p.n):
            worst["derivative"] = max(worst["derivative"], block_error(xdot[:, k], rust, sl))
        rust_t = dyn.link_tensions(xs[:, k], wrenches[:, k], "wrench")
        worst["tension"] = max(worst["tension"], block_error(tension[:, k], rust_t, slice(None)))
        cas_w = np.array(mix(motors[:, k])).ravel()
        worst["mixer"] = max(worst["mixer"], block_error(cas_w, wrenches[:, k], slice(None)))
    return worst


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_casadi_model_matches_rust_at_random_states(n: int) -> None:
    rng = np.random.default_rng(1000 + n)
    for _ in range(SYSTEMS_PER_N):
        dyn = slung.Dynamics.from_system(random_system_toml(n, rng))
        assert dyn.n == n
        assert all(np.any(np.array(q["attachment"]) != 0.0) for q in dyn.params["quads"])
        worst = _compare_system(dyn, rng, STATES_PER_SYSTEM)
        assert max(worst.values()) <= TOLERANCE, worst


def test_task_systems_with_attachments_override() -> None:
    """The tasks' seed systems (rho_i = 0 and an `attachments=` override) agree too."""
    rng = np.random.default_rng(7)
    for task, n in (("race1", 1), ("race3", 3), ("race3_circle", 3)):
        for attachments in (None, rng.uniform(-0.2, 0.2, (n, 3))):
            dyn = slung.Dynamics(task, attachments=attachments)
            if attachments is not None:
                got = np.array([q["attachment"] for q in dyn.params["quads"]])
                np.testing.assert_array_equal(got, attachments)
            worst = _compare_system(dyn, rng, 20)
            assert max(worst.values()) <= TOLERANCE, (task, worst)


def test_symmetric_hover_start_is_at_rest() -> None:
    """The race tasks' nominal start with its hover thrusts: zero accelerations in both models."""
    for task in ("race1", "race3"):
        dyn = slung.Dynamics(task)
        x = np.asarray(dyn.nominal_start)
        p = cm.params_of(dyn)
        thrusts = []
        for i, qp in enumerate(p.quads):
            q = x[cm.link_offset(i) : cm.link_offset(i) + 3]
            tension = p.payload_mass * p.gravity / (p.n * -q[2])
            thrusts.append(np.linalg.norm(qp.mass * p.gravity * np.array([0, 0, 1.0]) - tension * q))
        wrench = np.array([[f, 0.0, 0.0, 0.0] for f in thrusts]).ravel()
        xdot, _ = cm.model_function(p)(x, wrench)
        assert np.max(np.abs(np.array(xdot).ravel())) < 1e-12
        assert np.max(np.abs(dyn.derivative(x, wrench))) < 1e-12


def test_mixer_round_trip() -> None:
    dyn = slung.Dynamics("race3")
    rng = np.random.default_rng(3)
    motors = rng.uniform(0.0, 8.299, 12)
    wrench = dyn.wrench_from_motors(motors)
    np.testing.assert_allclose(dyn.motors_from_wrench(wrench), motors, rtol=0, atol=1e-12)
    big = dyn.motors_from_wrench(np.array([40.0, 0.5, 0.0, 0.0] * 3), saturate=True)
    assert np.all(big >= 0.0) and np.all(big <= 8.299)


NEGATIVE_MASS = """
[payload]
mass = 0.5
inertia = [0.0025, 0.0021, 0.0043]
[[quads]]
mass = -0.752
inertia = [0.0025, 0.0021, 0.0043]
link_length = 0.3
"""


def test_bad_inputs_raise_value_error() -> None:
    dyn = slung.Dynamics("race1")
    x = np.asarray(dyn.nominal_start)
    u = np.array([12.3, 0.0, 0.0, 0.0])
    bad_calls = {
        "short state": lambda: dyn.derivative(x[:-1], u),
        "2-D state": lambda: dyn.derivative(x.reshape(2, -1), u),
        "long input": lambda: dyn.link_tensions(x, np.zeros(5)),
        "NaN in state": lambda: dyn.derivative(np.where(np.arange(x.size) == 4, np.nan, x), u),
        "inf in input": lambda: dyn.derivative(x, np.array([np.inf, 0, 0, 0])),
        "unknown mode": lambda: dyn.derivative(x, u, "thrusts"),
        "motors length": lambda: dyn.wrench_from_motors(np.zeros(3)),
        "wrench NaN": lambda: dyn.motors_from_wrench(np.array([np.nan, 0, 0, 0])),
        "attachments shape": lambda: slung.Dynamics("race3", attachments=np.zeros((2, 3))),
        "attachments NaN": lambda: slung.Dynamics("race1", attachments=[[0.0, np.nan, 0.0]]),
        "unknown preset": lambda: slung.Dynamics.from_system("race7"),
        "incomplete spec": lambda: slung.Dynamics.from_system("[payload]\nmass = 1.0\n"),
        "negative mass": lambda: slung.Dynamics.from_system(NEGATIVE_MASS),
        "unknown task": lambda: slung.Dynamics("no_such_task"),
    }
    for what, call in bad_calls.items():
        with pytest.raises(ValueError) as err:
            call()
        assert str(err.value), what
    with pytest.raises(ValueError, match="mode must be"):
        dyn.derivative(x, u, "thrusts")
    with pytest.raises(ValueError, match=r"state must have shape \(26,\)"):
        dyn.derivative(x[:-1], u)
    with pytest.raises(ValueError, match=r"input\[0\] must be finite"):
        dyn.derivative(x, np.array([np.inf, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"quads\[0\]\.mass"):
        slung.Dynamics.from_system(NEGATIVE_MASS)
    with pytest.raises(TypeError):
        dyn.derivative("not numbers", u)


def test_planner_rk4_interval_matches_rust_integration() -> None:
    """One shooting interval of slung_plan.ocp (projected RK4 steps on the CasADi model, motor
    input) against the same steps on the Rust derivative, n = 3 with attachments."""
    from slung_plan import ocp
    from slung_plan.report import rust_rk4

    rng = np.random.default_rng(11)
    dyn = slung.Dynamics("race3", attachments=rng.uniform(-0.1, 0.1, (3, 3)))
    p = cm.params_of(dyn)
    x0 = random_state(p, rng)
    motors = rng.uniform(0.0, p.max_motor_thrust, 12)
    steps, dt = 4, 0.02
    planned = np.array(ocp.rk4_function(p, steps)(x0, motors, dt)[0]).ravel()
    x = rust_rk4(dyn, p, x0, dyn.wrench_from_motors(motors), dt / steps, steps)
    for sl in blocks(p.n):
        assert block_error(planned, x, sl) <= TOLERANCE


def test_planner_problem_at_the_warm_start() -> None:
    """The first-lap NLP of race3_circle builds, and its functions are finite at a
    straight-line guess that satisfies the start and motor bounds."""
    from slung_plan import ocp, warm_start

    dyn = slung.Dynamics("race3_circle")
    p, start = cm.params_of(dyn), np.array(dyn.nominal_start)
    opt = ocp.Options(intervals=2, rk4_steps=1, cables=True, max_tension=30.0)
    prob = ocp.build(p, ocp.track_of(dyn), start, opt)
    guess = warm_start.straight_lines(p, start, ocp.gates_of(ocp.track_of(dyn)), opt.intervals, 4.0)
    w = prob.pack(guess)
    k, m, nx, nu = prob.shape
    assert (k, m, nx, nu) == (6, 12, 52, 12) and w.size == prob.lbx.size
    assert np.all(w >= prob.lbx) and np.all(w <= prob.ubx)
    g = np.array(ca.Function("g", [prob.nlp["x"]], [prob.nlp["g"]])(w)).ravel()
    assert g.size == prob.lbg.size and np.all(np.isfinite(g))
    t, x, u = prob.unpack(w)
    np.testing.assert_array_equal(x[0], start)


def _quat_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * _unit(axis)])


def test_flying_lap_seam_accepts_the_same_state_only() -> None:
    """`ocp.periodic_residual` is zero when the last node repeats the first (a quad's
    quaternion negated is the same rotation: a full revolution repeats the state) and not
    when a link or a thrust axis is flipped, a quad is yawed, or turned half a revolution."""
    from slung_plan import ocp
    from slung_plan.warm_start import quat_mul

    rng = np.random.default_rng(5)
    for task, attachments in (("race3", None), ("race3", rng.uniform(-0.1, 0.1, (3, 3)))):
        p = cm.params_of(slung.Dynamics(task, attachments=attachments))
        assert ocp.payload_decouples(p) == (attachments is None)
        x0 = random_state(p, rng)
        x0[0:3] = rng.uniform(-1.0, 1.0, 3)

        def residual(xm: np.ndarray) -> float:
            return float(np.max(np.abs(np.array(ocp.periodic_residual(p, x0, xm)))))  # noqa: B023

        qo, lo = cm.quad_offset(p.n, 1), cm.link_offset(2)
        same = x0.copy()
        same[qo : qo + 4] *= -1.0
        same[6:10] *= -1.0
        assert residual(x0) < 1e-12 and residual(same) < 1e-12
        broken = {}
        broken["link flipped"] = x0.copy()
        broken["link flipped"][lo : lo + 3] *= -1.0
        for what, axis, angle in (
            ("thrust axis flipped", [1.0, 0, 0], np.pi),
            ("yawed", [0, 0, 1.0], 0.01),
            ("half a revolution", [0.3, 0.5, 1.0], np.pi),
        ):
            x = x0.copy()
            x[qo : qo + 4] = quat_mul(x0[qo : qo + 4], _quat_about(np.array(axis), angle))
            broken[what] = x
        x = x0.copy()
        x[cm.quad_offset(p.n, 0) + 4] += 1e-3
        broken["body rate"] = x
        if attachments is not None:
            x = x0.copy()
            x[6:10] = quat_mul(x0[6:10], _quat_about(np.array([0, 1.0, 0]), 0.01))
            broken["payload turned"] = x
        for what, x in broken.items():
            assert residual(x) > 1e-4, what
        # The payload's own attitude is free when it decouples (rho_i = 0).
        x = x0.copy()
        x[6:10] = quat_mul(x0[6:10], _quat_about(np.array([0, 1.0, 0]), 0.3))
        assert (residual(x) < 1e-12) == (attachments is None)
