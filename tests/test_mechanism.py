"""The Python API of the mechanism and the open-loop plant: behaviour, errors and physics.

The physics checks use only what Python sees (finite differences, invariants, identities of the
Euler-Lagrange equations), so they test the model through the bindings independently of the
Rust tests.
"""

from __future__ import annotations

import contextlib
import copy
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import cli

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ("m1", "m2", "m3", "l1", "l2", "lc1", "lc2", "izz1", "izz2", "izz3", "gravity")
TABLE1 = dict(
    m1=1.0, m2=1.0, m3=1.0, l1=0.3, l2=0.5, lc1=0.15, lc2=0.25,
    izz1=0.18, izz2=0.18, izz3=0.18, gravity=0.0,
)  # fmt: skip


def random_state(
    mech: sc.SliderCrank, rng: np.random.Generator, turns: float = 3.0
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A state on the closed chain: (q, qd, theta1, omega)."""
    theta = float(rng.uniform(-turns, turns) * 2 * math.pi)
    omega = float(rng.uniform(-5.0, 5.0))
    q, dq = mech.kinematics(theta)
    return q, dq * omega, theta, omega


def random_q(rng: np.random.Generator) -> np.ndarray:
    """An arbitrary point in the four coordinates (not on the closed chain)."""
    return rng.uniform([-10.0, -10.0, -10.0, -1.0], [10.0, 10.0, 10.0, 1.0])


# ---------------------------------------------------------------------------------------------
# Construction, parameters, repr
# ---------------------------------------------------------------------------------------------


def test_defaults_are_table1(mech: sc.SliderCrank) -> None:
    for name, value in TABLE1.items():
        assert getattr(mech, name) == value, name
    assert mech.params() == TABLE1
    assert mech.stroke == pytest.approx(0.6)


def test_keyword_overrides() -> None:
    m = sc.SliderCrank(m1=2.0, l2=0.7, gravity=9.81)
    assert (m.m1, m.l2, m.gravity) == (2.0, 0.7, 9.81)
    assert m.m2 == 1.0 and m.l1 == 0.3
    m2 = m.replace(m2=3)  # integers are fine
    assert (m2.m1, m2.m2, m2.l2) == (2.0, 3.0, 0.7)
    assert m.m2 == 1.0  # replace() does not modify


def test_scaled_inertia() -> None:
    m = sc.SliderCrank().scaled_inertia(1.3)
    assert m.m1 == pytest.approx(1.3) and m.izz2 == pytest.approx(0.234)
    assert m.l1 == 0.3 and m.lc2 == 0.25
    with pytest.raises(ValueError, match="factor"):
        sc.SliderCrank().scaled_inertia(0.0)


def test_repr_round_trips(mech: sc.SliderCrank) -> None:
    m = sc.SliderCrank(m1=1.25, lc2=0.1, gravity=9.81)
    text = repr(m)
    assert text.startswith("SliderCrank(") and "lc2=0.1" in text and "gravity=9.81" in text
    assert eval(text, {"SliderCrank": sc.SliderCrank}) == m
    assert m != mech and mech == sc.SliderCrank() and mech != "SliderCrank()"
    assert hash(mech) == hash(sc.SliderCrank())


def test_immutable_picklable_copyable(mech: sc.SliderCrank) -> None:
    with pytest.raises(AttributeError):
        mech.m1 = 2.0  # type: ignore[misc]
    m = sc.SliderCrank(m3=2.5, izz1=0.01)
    assert pickle.loads(pickle.dumps(m)) == m
    assert copy.deepcopy(m) == m


@pytest.mark.parametrize("name", ["m1", "m2", "m3"])
@pytest.mark.parametrize("value", [-1.0, 0.0])
def test_masses_must_be_positive(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=name):
        sc.SliderCrank(**{name: value})


@pytest.mark.parametrize("name", ["lc1", "lc2", "izz1", "izz2", "izz3"])
def test_negative_lengths_and_inertias_rejected(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        sc.SliderCrank(**{name: -0.01})


@pytest.mark.parametrize("l2", [0.3, 0.2])
def test_rod_must_be_longer_than_crank(l2: float) -> None:
    with pytest.raises(ValueError, match="l2"):
        sc.SliderCrank(l2=l2)
    with pytest.raises(ValueError, match="l2"):
        sc.SliderCrank().replace(l1=0.6)


@pytest.mark.parametrize("name", PARAMS)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_parameters_rejected(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=name):
        sc.SliderCrank(**{name: value})


def test_unknown_or_positional_arguments_are_type_errors() -> None:
    with pytest.raises(TypeError, match="mass"):
        sc.SliderCrank(mass=1.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        sc.SliderCrank(1.0)  # type: ignore[misc]
    with pytest.raises(TypeError, match="m1"):
        sc.SliderCrank(m1="heavy")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="wheel"):
        sc.SliderCrank().replace(wheel=1.0)  # type: ignore[call-arg]


# ---------------------------------------------------------------------------------------------
# Array arguments: shapes, types, layouts, bad values
# ---------------------------------------------------------------------------------------------


def test_outputs_shapes_and_dtypes(mech: sc.SliderCrank) -> None:
    q, dq = mech.kinematics(0.7)
    qd = 1.5 * dq
    expect = {
        "q": (q, (4,)),
        "dq": (dq, (4,)),
        "ddq": (mech.kinematics_second(0.7), (4,)),
        "D": (mech.mass_matrix(q), (4, 4)),
        "C": (mech.coriolis(q, qd), (4, 4)),
        "g": (mech.gravity_vector(q), (4,)),
        "phi": (mech.constraints(q), (3,)),
        "A": (mech.constraint_jacobian(q), (3, 4)),
        "bias": (mech.constraint_bias(q, qd), (3,)),
        "qdd": (mech.forward_dynamics(q, qd, 1.0), (4,)),
    }
    for name, (arr, shape) in expect.items():
        assert isinstance(arr, np.ndarray) and arr.dtype == np.float64, name
        assert arr.shape == shape, name
        assert arr.flags.c_contiguous and arr.flags.writeable, name
    assert isinstance(mech.energy(q, qd), float)
    assert isinstance(mech.theta_from_slider(0.3), float)


def test_array_likes_and_layouts_give_the_same_result(
    mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    q = random_q(rng)
    qd = rng.normal(size=4)
    ref = mech.coriolis(q, qd)
    wide = np.zeros((4, 3))
    wide[:, 1] = q  # a strided (non-contiguous) column
    rev = np.array(qd[::-1])[::-1]  # negative strides
    for q_in, qd_in in [(list(q), tuple(qd)), (wide[:, 1], rev), (wide[:, 1], list(qd))]:
        np.testing.assert_array_equal(mech.coriolis(q_in, qd_in), ref)
    assert not wide[:, 1].flags.c_contiguous and rev.strides[0] < 0
    # float32 and integer inputs are converted to float64
    q32 = q.astype(np.float32)
    np.testing.assert_array_equal(mech.mass_matrix(q32), mech.mass_matrix(q32.astype(np.float64)))
    np.testing.assert_array_equal(mech.mass_matrix([0, 1, 2, 0]), mech.mass_matrix([0.0, 1, 2, 0]))


def test_outputs_do_not_alias(mech: sc.SliderCrank) -> None:
    q, _ = mech.kinematics(0.4)
    d1 = mech.mass_matrix(q)
    d1[:] = 0.0
    assert mech.mass_matrix(q)[0, 0] > 0
    q[:] = np.nan  # modifying a returned array changes nothing inside
    assert np.all(np.isfinite(mech.kinematics(0.4)[0]))


BAD_SHAPES = [np.zeros(3), np.zeros(5), np.zeros((4, 1)), np.zeros((2, 2)), 1.0, []]


@pytest.mark.parametrize("bad", BAD_SHAPES, ids=lambda b: str(np.shape(b)))
def test_wrong_shapes_name_the_argument(mech: sc.SliderCrank, bad: object) -> None:
    good = np.zeros(4)
    with pytest.raises(ValueError, match=r"^q must have shape \(4,\)"):
        mech.mass_matrix(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^qd must have shape \(4,\)"):
        mech.coriolis(good, bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^q must have shape"):
        mech.constraint_jacobian(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^qd "):
        mech.forward_dynamics(good, bad, 0.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^qd "):
        mech.energy(good, bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_arrays_name_the_argument(mech: sc.SliderCrank, value: float) -> None:
    good = np.zeros(4)
    bad = np.array([0.0, 0.0, value, 0.0])
    for call, name in [
        (lambda: mech.mass_matrix(bad), "q"),
        (lambda: mech.gravity_vector(bad), "q"),
        (lambda: mech.constraints(bad), "q"),
        (lambda: mech.coriolis(good, bad), "qd"),
        (lambda: mech.constraint_bias(bad, good), "q"),
        (lambda: mech.forward_dynamics(good, bad, 1.0), "qd"),
        (lambda: mech.forward_dynamics(good, good, value), "force"),
        (lambda: mech.energy(bad, good), "q"),
        (lambda: mech.kinematics(value), "theta1"),
        (lambda: mech.slider_position(value), "theta1"),
        (lambda: mech.reduced(value), "theta1"),
        (lambda: mech.theta_from_slider(value), "a"),
        (lambda: mech.reduced_acceleration(0.0, value, 0.0), "omega"),
    ]:
        with pytest.raises(ValueError, match=f"^{name} "):
            call()


def test_forward_dynamics_rejects_q_off_the_constraints(mech: sc.SliderCrank) -> None:
    q, dq = mech.kinematics(1.0)
    qd = dq * -2.0
    # Exactly on the constraints, and a few ulps off (rounded coordinates): accepted.
    mech.forward_dynamics(q, qd, 1.0)
    mech.forward_dynamics(q + 1e-13, qd, 1.0)
    # The slider 1 mm (or 1 um) away from where the crank puts it: not a configuration.
    for offset in (1e-3, 1e-6):
        off = q.copy()
        off[3] += offset
        with pytest.raises(ValueError, match=r"^q violates the loop-closure constraints"):
            mech.forward_dynamics(off, qd, 1.0)
    with pytest.raises(ValueError, match=r"^q "):
        mech.forward_dynamics(np.zeros(4), qd, 1.0)


def test_wrong_types_are_type_errors_naming_the_argument(mech: sc.SliderCrank) -> None:
    with pytest.raises(TypeError, match="^q "):
        mech.mass_matrix(None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="^q "):
        mech.mass_matrix(["a", "b", "c", "d"])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="theta1"):
        mech.kinematics("1.0")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="upper"):
        mech.theta_from_slider(0.3, upper="yes")  # type: ignore[arg-type]


@pytest.mark.parametrize("a", [-1e-9, -0.1, 0.6 + 1e-9, 1.0])
def test_slider_outside_the_stroke(mech: sc.SliderCrank, a: float) -> None:
    with pytest.raises(ValueError, match="^a .*stroke"):
        mech.theta_from_slider(a)
    with pytest.raises(ValueError, match="^a "):
        mech.theta_from_slider(a, upper=False)


def test_huge_inputs_never_panic(mech: sc.SliderCrank, rng: np.random.Generator) -> None:
    # Finite but absurd values: either a finite answer or a clean ValueError, never a Rust panic
    # (which would surface as pyo3_runtime.PanicException, a BaseException).
    for _ in range(50):
        q = rng.uniform(-1e300, 1e300, size=4)
        qd = rng.uniform(-1e200, 1e200, size=4)
        for call, args in (
            (mech.mass_matrix, (q,)),
            (mech.coriolis, (q, qd)),
            (mech.energy, (q, qd)),
            (mech.forward_dynamics, (q, qd, 1e300)),
            (mech.kinematics, (float(q[0]),)),
        ):
            with contextlib.suppress(ValueError):
                call(*args)


# ---------------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------------


def test_kinematics_satisfies_the_constraints(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    for theta in np.concatenate(
        [rng.uniform(-20, 20, 200), [0.0, math.pi, -math.pi, 13 * math.pi]]
    ):
        q, dq = any_mech.kinematics(float(theta))
        assert q[0] == theta  # angles are not wrapped
        assert np.max(np.abs(any_mech.constraints(q))) < 1e-14
        a_mat = any_mech.constraint_jacobian(q)
        assert np.max(np.abs(a_mat @ dq)) < 1e-14
        assert 0.0 - 1e-15 <= q[3] <= any_mech.stroke + 1e-15
        assert any_mech.slider_position(float(theta)) == pytest.approx(q[3], abs=1e-15)


def test_kinematic_derivatives_match_finite_differences(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    h = 1e-5
    for theta in rng.uniform(-7, 7, 30):
        _q, dq = any_mech.kinematics(float(theta))
        qp, dqp = any_mech.kinematics(float(theta + h))
        qm, dqm = any_mech.kinematics(float(theta - h))
        np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-9)
        ddq = any_mech.kinematics_second(float(theta))
        np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-8)


def test_dead_centres_and_stroke(mech: sc.SliderCrank) -> None:
    assert mech.kinematics(0.0)[0][3] == pytest.approx(0.6, abs=1e-15)  # top dead centre
    assert mech.kinematics(math.pi)[0][3] == pytest.approx(0.0, abs=1e-15)  # bottom
    assert abs(mech.kinematics(0.0)[1][3]) < 1e-15  # da/dtheta1 = 0 at the dead centres
    assert mech.theta_from_slider(0.6) == pytest.approx(0.0, abs=1e-7)
    assert mech.theta_from_slider(0.0) == pytest.approx(math.pi, abs=1e-7)
    assert mech.theta_from_slider(0.0, upper=False) == pytest.approx(-math.pi, abs=1e-7)


def test_theta_from_slider_inverts_the_kinematics(any_mech: sc.SliderCrank) -> None:
    for theta in np.linspace(-math.pi + 1e-3, math.pi - 1e-3, 101):
        a = any_mech.slider_position(float(theta))
        upper = bool(theta >= 0)
        back = any_mech.theta_from_slider(a, upper=upper)
        assert back == pytest.approx(theta, abs=1e-9)
        assert (0 <= back <= math.pi) if upper else (-math.pi <= back <= 0)


# ---------------------------------------------------------------------------------------------
# Dynamics terms
# ---------------------------------------------------------------------------------------------


def test_mass_matrix_symmetric_positive_definite(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    for _ in range(100):
        d = any_mech.mass_matrix(random_q(rng))
        np.testing.assert_array_equal(d, d.T)
        assert np.linalg.eigvalsh(d).min() > 1e-6
        np.testing.assert_array_equal(d[3, :3], 0.0)  # D4j = 0 (the paper's structure)
        assert d[3, 3] == any_mech.m3  # D44 = m3


def test_coriolis_skew_symmetry(any_mech: sc.SliderCrank, rng: np.random.Generator) -> None:
    # dD/dt along qd by central differences; dD/dt - 2C must be skew-symmetric.
    h = 1e-6
    for _ in range(50):
        q, qd = random_q(rng), rng.normal(scale=3.0, size=4)
        d_dot = (any_mech.mass_matrix(q + h * qd) - any_mech.mass_matrix(q - h * qd)) / (2 * h)
        n = d_dot - 2.0 * any_mech.coriolis(q, qd)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-7)


def test_coriolis_matches_the_lagrangian(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    # Euler-Lagrange: C(q, qd) qd = dD/dt qd - 1/2 d/dq (qd^T D(q) qd). Independent of how C is
    # split; differences of D only.
    h = 1e-6
    for _ in range(50):
        q, qd = random_q(rng), rng.normal(scale=3.0, size=4)
        d_dot = (any_mech.mass_matrix(q + h * qd) - any_mech.mass_matrix(q - h * qd)) / (2 * h)
        grad_t = np.empty(4)
        for i in range(4):
            e = np.zeros(4)
            e[i] = h
            tp = qd @ any_mech.mass_matrix(q + e) @ qd
            tm = qd @ any_mech.mass_matrix(q - e) @ qd
            grad_t[i] = 0.5 * (tp - tm) / (2 * h)
        np.testing.assert_allclose(any_mech.coriolis(q, qd) @ qd, d_dot @ qd - grad_t, atol=1e-7)


def test_gravity_is_the_gradient_of_the_potential(rng: np.random.Generator) -> None:
    vertical = sc.SliderCrank(m1=1.3, m2=0.7, gravity=9.81)
    h = 1e-6
    for _ in range(30):
        q = random_q(rng)
        grad = np.array(
            [
                (vertical.potential_energy(q + h * e) - vertical.potential_energy(q - h * e))
                / (2 * h)
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(vertical.gravity_vector(q), grad, atol=1e-7)
        assert vertical.gravity_vector(q)[2:].tolist() == [0.0, 0.0]  # g3 = g4 = 0
    horizontal = sc.SliderCrank()
    np.testing.assert_array_equal(horizontal.gravity_vector(random_q(rng)), 0.0)


def test_constraint_jacobian_and_bias_match_finite_differences(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    h = 1e-6
    for _ in range(30):
        q, qd = random_q(rng), rng.normal(size=4)
        jac = np.stack(
            [
                (any_mech.constraints(q + h * e) - any_mech.constraints(q - h * e)) / (2 * h)
                for e in np.eye(4)
            ],
            axis=1,
        )
        np.testing.assert_allclose(any_mech.constraint_jacobian(q), jac, atol=1e-8)
        a_dot = (
            any_mech.constraint_jacobian(q + h * qd) - any_mech.constraint_jacobian(q - h * qd)
        ) / (2 * h)
        np.testing.assert_allclose(any_mech.constraint_bias(q, qd), a_dot @ qd, atol=1e-7)


def test_kkt_dynamics_agree_with_the_reduced_equation(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    for _ in range(50):
        q, qd, theta, omega = random_state(any_mech, rng)
        force = float(rng.normal(scale=10.0))
        qdd = any_mech.forward_dynamics(q, qd, force)
        _, dq = any_mech.kinematics(theta)
        thetadd = any_mech.reduced_acceleration(theta, omega, force)
        expect = dq * thetadd + any_mech.kinematics_second(theta) * omega**2
        np.testing.assert_allclose(qdd, expect, atol=1e-9 * max(1.0, np.max(np.abs(expect))))
        # and the accelerations stay on the constraint manifold: A qdd + dA/dt qd = 0
        resid = any_mech.constraint_jacobian(q) @ qdd + any_mech.constraint_bias(q, qd)
        assert np.max(np.abs(resid)) < 1e-9


def test_energy_matches_the_reduced_inertia(
    any_mech: sc.SliderCrank, rng: np.random.Generator
) -> None:
    for _ in range(30):
        q, qd, theta, omega = random_state(any_mech, rng)
        red = any_mech.reduced(theta)
        assert set(red) == {"a", "da", "dda", "j", "dj", "dv"}
        expect = 0.5 * red["j"] * omega**2 + any_mech.potential_energy(q)
        assert any_mech.energy(q, qd) == pytest.approx(expect, rel=1e-12, abs=1e-14)
        d = any_mech.mass_matrix(q)
        assert 0.5 * qd @ d @ qd == pytest.approx(0.5 * red["j"] * omega**2, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Open loop
# ---------------------------------------------------------------------------------------------


def test_open_loop_result_layout(mech: sc.SliderCrank) -> None:
    force = np.linspace(-1.0, 1.0, 250)
    res = sc.open_loop(force, 2e-3, mech)
    assert isinstance(res, sc.OpenLoopResult)
    n = force.shape[0]
    assert res.t.shape == (n + 1,) and res.q.shape == (n + 1, 4) and res.qd.shape == (n + 1, 4)
    assert res.force.shape == (n,) and res.energy.shape == (n + 1,)
    np.testing.assert_array_equal(res.force, force)
    np.testing.assert_allclose(res.t, np.arange(n + 1) * 2e-3, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.theta, res.q[:, 0])
    np.testing.assert_array_equal(res.omega, res.qd[:, 0])
    np.testing.assert_array_equal(res.a, res.q[:, 3])
    assert res.stats["accepted"] >= n and res.stats["rhs_evals"] > 0
    assert res.mech == mech and res.dt == 2e-3
    assert "samples=250" in repr(res)
    table = res.to_dict()
    assert {"t", "q_a", "qd_theta1", "force", "energy"} <= set(table)
    assert all(len(v) == n + 1 for v in table.values())


def test_open_loop_default_initial_state(mech: sc.SliderCrank) -> None:
    theta0, omega0 = sc.default_initial_state()
    assert 0 < theta0 < math.pi and omega0 < 0  # upper branch, the crank turns clockwise
    res = sc.open_loop([0.0], 1e-3)
    assert res.theta[0] == theta0 and res.omega[0] == omega0
    assert res.a[0] == pytest.approx(0.3, abs=1e-14)
    assert res.slider_velocity[0] == pytest.approx(0.3 * 2.5133, rel=1e-12)
    # explicit initial state and a heavier mechanism
    heavy = mech.replace(m3=2.0)
    assert sc.default_initial_state(heavy) == pytest.approx((theta0, omega0))
    res = sc.open_loop([0.0, 0.0], 1e-3, heavy, theta0=0.5, omega0=1.0)
    assert (res.theta[0], res.omega[0]) == (0.5, 1.0) and res.mech == heavy


def test_open_loop_stays_on_the_closed_chain(mech: sc.SliderCrank) -> None:
    res = sc.open_loop(np.full(500, 3.0), 1e-3, mech)
    for k in range(0, 501, 50):
        assert np.max(np.abs(mech.constraints(res.q[k]))) < 1e-13
        assert np.max(np.abs(mech.constraint_jacobian(res.q[k]) @ res.qd[k])) < 1e-12
        assert mech.energy(res.q[k], res.qd[k]) == pytest.approx(res.energy[k], rel=1e-12)


def test_energy_conserved_without_force(any_mech: sc.SliderCrank) -> None:
    # Zero force, no friction: relative energy drift below 1e-9 over 20 s at tight tolerances.
    res = sc.open_loop(np.zeros(20_000), 1e-3, any_mech, rtol=1e-11, atol=1e-13)
    e0 = res.energy[0]
    pairs = zip(res.q[::100], res.qd[::100], strict=True)
    energy = np.array([any_mech.energy(q, qd) for q, qd in pairs])
    drift = np.max(np.abs(energy - e0)) / abs(e0)
    assert drift < 1e-9, drift
    assert abs(res.theta[-1] - res.theta[0]) > 4 * math.pi  # it really moved (several turns)


def test_energy_balance_with_a_force(any_mech: sc.SliderCrank) -> None:
    # The force is constant on each interval, so its work there is exactly F_k (a[k+1] - a[k]).
    dt = 1e-3
    t = np.arange(5000) * dt
    force = 4.0 * np.sin(2.5133 * t) + 1.0
    res = sc.open_loop(force, dt, any_mech, rtol=1e-11, atol=1e-13)
    work = np.concatenate([[0.0], np.cumsum(force * np.diff(res.a))])
    scale = np.max(np.abs(work)) + abs(res.energy[0])
    np.testing.assert_allclose(res.energy - res.energy[0], work, atol=1e-9 * scale)
    np.testing.assert_allclose(res.work, work, atol=1e-9 * scale)
    assert np.max(np.abs(work)) > 0.1  # the force did noticeable work
    assert np.max(np.abs(res.energy_residual)) < 1e-9 * scale


def test_friction_dissipates(mech: sc.SliderCrank) -> None:
    res = sc.open_loop(np.zeros(3000), 1e-3, mech, friction=0.05)
    assert np.all(np.diff(res.energy) <= 1e-12)
    assert res.energy[-1] < 0.9 * res.energy[0]
    np.testing.assert_allclose(res.energy - res.energy[0], res.work_other, atol=1e-9)
    np.testing.assert_array_equal(res.work, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "exc", "name"),
    [
        (dict(dt=0.0), ValueError, "dt"),
        (dict(dt=-1e-3), ValueError, "dt"),
        (dict(dt=math.nan), ValueError, "dt"),
        (dict(dt=math.inf), ValueError, "dt"),
        (dict(force=np.zeros((10, 1))), ValueError, "force"),
        (dict(force=[]), ValueError, "force"),
        (dict(force=[0.0, math.nan]), ValueError, "force"),
        (dict(force=[0.0, math.inf]), ValueError, "force"),
        (dict(force=None), TypeError, "force"),
        (dict(force="abc"), TypeError, "force"),
        (dict(theta0=math.nan), ValueError, "theta0"),
        (dict(omega0=math.inf), ValueError, "omega0"),
        (dict(rtol=0.0), ValueError, "rtol"),
        (dict(atol=-1.0), ValueError, "atol"),
        (dict(friction=-0.1), ValueError, "friction"),
        (dict(load_torque=math.nan), ValueError, "load_torque"),
        (dict(max_steps=0), ValueError, "max_steps"),
        (dict(mech="default"), TypeError, "mech"),
    ],
)
def test_open_loop_bad_arguments(kwargs: dict[str, object], exc: type, name: str) -> None:
    args: dict[str, object] = dict(force=np.zeros(10), dt=1e-3)
    args.update(kwargs)
    with pytest.raises(exc, match=name):
        sc.open_loop(**args)  # type: ignore[arg-type]


def test_open_loop_accepts_lists_and_strided_arrays(mech: sc.SliderCrank) -> None:
    base = np.sin(np.arange(400) * 0.01)
    ref = sc.open_loop(base[::2].copy(), 1e-3, mech)
    for f in (base[::2], list(base[::2]), np.asfortranarray(base.reshape(200, 2))[:, 0]):
        res = sc.open_loop(f, 1e-3, mech)
        np.testing.assert_array_equal(res.q, ref.q)


def test_open_loop_integrator_failure_is_a_runtime_error(mech: sc.SliderCrank) -> None:
    # A step budget of one integration step per 1 s sample cannot be met at these tolerances.
    with pytest.raises(RuntimeError, match="integrat"):
        sc.open_loop([0.0, 0.0], 1.0, mech, rtol=1e-12, atol=1e-14, max_steps=1)


def test_plot_returns_handles(mech: sc.SliderCrank) -> None:
    import matplotlib.pyplot as plt

    res = sc.open_loop(np.ones(100), 1e-3, mech)
    lines = res.plot()
    assert len(lines) == 3
    np.testing.assert_array_equal(lines[0].get_ydata(), res.a)
    _fig, ax = plt.subplots()
    assert len(res.plot(ax)) == 1
    _fig2, axes = plt.subplots(3, 1)
    assert len(res.plot(axes)) == 3
    with pytest.raises(ValueError, match="ax"):
        res.plot([ax, ax])
    plt.close("all")


# ---------------------------------------------------------------------------------------------
# Command line and example
# ---------------------------------------------------------------------------------------------


def test_cli_demo_writes_the_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "--out", str(tmp_path), "--t-final", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "open-loop demo" in out and "energy balance" in out
    png = tmp_path / "open_loop.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "--out", str(tmp_path), "--dt", "0"]) == 2
    assert "dt" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        cli.main(["no-such-command"])
    assert info.value.code == 2


def test_python_dash_m_and_example(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "slidercrank", "--version"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert run.stdout.strip() == f"slidercrank {sc.__version__}"
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "demo.py"), "--out", str(tmp_path),
         "--t-final", "0.3"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "work of F1" in run.stdout
    assert (tmp_path / "open_loop.png").exists()
