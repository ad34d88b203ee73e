"""The user's own scenarios from Python: every reference kind, the disturbed plant, and the
tuned controllers held to one actuator limit. Bounds on error and force, not trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

import slidercrank as sc
from slidercrank.simulate import _CONFIG_TYPES, CONTROLLERS

T_FINAL = 6.0
PAPER = sc.SliderCrank()

SCENARIOS: dict[str, dict[str, object]] = {
    "paper_sine": {"reference": sc.Sine()},
    "small_sine": {"reference": sc.Sine(offset=0.3, amplitude=0.1, omega=1.5)},
    "point_to_point": {"reference": sc.PointToPoint(start=0.1, end=0.5, t_start=0.5, duration=1.5)},
    "multi_sine": {
        "reference": sc.MultiSine(
            offset=0.3, amplitudes=[0.08, 0.04, 0.02], omegas=[1.0, 2.3, 4.1], phases=[0, 1, 2]
        )
    },
    "sampled": {
        "reference": sc.SampledReference(
            np.arange(0, 6.001, 0.05), 0.3 + 0.1 * np.sin(0.9 * np.arange(0, 6.001, 0.05)) ** 3
        )
    },
    "disturbed": {
        "reference": sc.Sine(),
        "friction": 0.02,
        "coulomb": 0.05,
        "load_torque": 0.1,
        "disturbance_force": 2.0 * np.sign(np.sin(2.0 * np.arange(6000) * 1e-3)),
    },
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_tuned_hybrid_tracks_every_scenario(name: str) -> None:
    res = sc.simulate("hybrid", t_final=T_FINAL, **SCENARIOS[name])  # type: ignore[arg-type]
    assert res.completed, res.message
    m = res.metrics
    assert m["window_start"] == 1.5 and m["window_end"] == T_FINAL
    # The reference is the one asked for.
    ref = SCENARIOS[name]["reference"]
    expect = ref.sample(res.t)["a"]  # type: ignore[attr-defined]
    np.testing.assert_allclose(res.a_d, expect, atol=1e-12)
    assert m["max_force"] <= 40.0 + 1e-9, m
    assert m["rms_e4"] < 1e-3, m
    assert m["max_e4"] < 5e-3, m


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_tuned_controller_is_held_to_40_newton(controller: str) -> None:
    res = sc.simulate(controller, t_final=3.0)
    assert np.max(np.abs(res.force)) <= 40.0 + 1e-9
    # math.inf removes the limit.
    free = sc.simulate(controller, t_final=0.2, force_limit=math.inf)
    assert free.completed


def test_initial_state_defaults_to_the_reference() -> None:
    ref = sc.PointToPoint(start=0.1, end=0.5, t_start=1.0, duration=1.5)
    res = sc.simulate("computed_torque_full", t_final=0.5, reference=ref)
    th0, om0 = ref.initial_state()
    assert res.q[0, 0] == pytest.approx(th0, abs=1e-12)
    assert res.q[0, 3] == pytest.approx(0.1, abs=1e-12)
    assert om0 == 0.0 and res.qd[0, 0] == 0.0


def test_disturbances_reach_the_record_and_hurt_without_being_told() -> None:
    n = 3000
    d = np.linspace(-3.0, 3.0, n)
    base = sc.simulate("smc", t_final=3.0)
    dist = sc.simulate("smc", t_final=3.0, load_torque=0.2, disturbance_force=d, coulomb=0.05)
    np.testing.assert_array_equal(dist.disturbance_force, d)
    np.testing.assert_array_equal(dist.load_torque, np.full(n, 0.2))
    assert dist.metrics["rms_e4"] > base.metrics["rms_e4"]


def test_disturbed_closed_loop_replays_open_loop() -> None:
    d = 2.0 * np.sign(np.sin(3.0 * np.arange(2000) * 1e-3))
    kw = {"friction": 0.02, "coulomb": 0.05}
    res = sc.simulate("hybrid", t_final=2.0, load_torque=0.1, disturbance_force=d, **kw)
    ol = sc.open_loop(
        res.force, 1e-3, theta0=res.q[0, 0], omega0=res.qd[0, 0],
        load_torque=res.load_torque, disturbance_force=res.disturbance_force, **kw,
    )  # fmt: skip
    np.testing.assert_allclose(ol.q[:-1], res.q, atol=1e-11)
    np.testing.assert_allclose(ol.qd[:-1], res.qd, atol=1e-9)
    # Energy balance with every term on.
    bal = ol.energy - ol.energy[0] - ol.work - ol.work_other
    assert np.max(np.abs(bal)) < 1e-8 * max(1e-3, np.max(np.abs(ol.energy)))


def test_results_a_user_can_take_away() -> None:
    res = sc.simulate("pid", t_final=0.5)
    d = res.to_dict()
    assert {"t_s", "a_m", "force_N", "e4_m", "a_d_m", "load_torque_Nm"} <= set(d)
    df = res.to_pandas()
    assert len(df) == len(res.t)
    np.testing.assert_array_equal(df["a_m"].to_numpy(), res.a)
    np.testing.assert_array_equal(res.theta1, res.q[:, 0])
    np.testing.assert_array_equal(res.a_hat, res.q_hat[:, 3])
    assert df.attrs["controller"] == "pid"
    again = sc.simulate("pid", t_final=0.5)
    assert res == again
    assert res != sc.simulate("pid", t_final=0.5, seed=1, noise_std=1e-5)
    assert res != "not a result"


def test_window_rule_and_warning() -> None:
    short = sc.simulate("pid", t_final=1.0)
    assert short.metrics["window_start"] == 0.25 and short.metrics["samples"] == 750
    assert math.isfinite(short.metrics["rms_e4"])
    with pytest.warns(UserWarning, match="holds no sample"):
        empty = sc.simulate("pid", t_final=1.0, window=(2.0, 3.0))
    assert math.isnan(empty.metrics["rms_e4"])


def test_python_exposes_exactly_the_rust_schema() -> None:
    native = sc._native.closed_loop_schema()
    assert tuple(native["controllers"]) == CONTROLLERS
    for kind, raw in native["controllers"].items():
        names = [s["name"] for s in raw]
        assert [s.name for s in sc.settings(kind)] == names
        cls = _CONFIG_TYPES[kind]
        # Each setting of the schema is accepted under its name, and documented.
        for s in sc.settings(kind):
            value = True if s.type == "bool" else 1.0
            assert cls(**{s.name: value}).settings() == {s.name: value}
            assert s.name in (cls.__doc__ or "")
        with pytest.raises(ValueError, match="not a setting of") as e:
            cls(bogus_name=1.0)
        for n in names:
            assert n in str(e.value)
    assert [s.name for s in sc.observer_settings()] == [s["name"] for s in native["observer"]]


def test_settings_errors_name_the_field_as_spelled() -> None:
    with pytest.raises(ValueError, match=r"^observer wn must be > 0"):
        sc.SmcConfig(observer={"wn": 0.0})
    with pytest.raises(TypeError, match="^kb must be a number"):
        sc.SmcConfig(kb="abc")
    with pytest.raises(TypeError, match="^adapt must be a bool"):
        sc.HybridConfig(adapt=0.5)
    with pytest.raises(ValueError, match="^kb must be >= 0"):
        sc.SmcConfig(kb=-1.0)
    with pytest.raises(ValueError, match="^observer model_term must be one of"):
        sc.SmcConfig(observer={"model_term": "kkt"})
