"""Closed-loop simulation from Python: bounds on error and force, the result's shape, bad
input, determinism with noise. (Bounds, not exact trajectories.)"""

from __future__ import annotations

import numpy as np
import pytest

import slidercrank as sc
from slidercrank.simulate import (
    CONTROLLERS,
    HybridConfig,
    PidConfig,
    SmcConfig,
    simulate_many,
)

SHORT = {"t_final": 4.0, "window": (2.0, 4.0)}


def test_result_arrays_are_time_first_and_consistent() -> None:
    res = sc.simulate("computed_torque_full", **SHORT)
    n = 4000
    assert res.completed and res.status == "completed"
    assert res.t.shape == (n,)
    for name in ("q", "qd", "q_hat", "qd_hat", "q_meas"):
        assert getattr(res, name).shape == (n, 4), name
    assert res.reference.shape == (n, 3)
    for name in ("force", "u_smc", "u_nn", "e4", "s4", "weight_norm", "saturated", "fault"):
        assert getattr(res, name).shape == (n,), name
    np.testing.assert_allclose(res.t, np.arange(n) * 1e-3, atol=1e-12)
    # e4 is the true error a_d - a.
    np.testing.assert_allclose(res.e4, res.a_d - res.q[:, 3], atol=1e-15)
    # t_k = 2.000 .. 3.999 s (the last sample is at t_final - dt).
    assert res.metrics["samples"] == 2000
    assert set(res.metrics) >= {
        "rms_e4", "max_e4", "rms_force", "max_force", "rms_theta1", "max_theta1",
        "observer_rms_v", "observer_rms_v_pct", "chattering", "saturation_fraction", "faults",
    }  # fmt: skip


@pytest.mark.parametrize(
    ("controller", "rms_e4_max", "max_force_max"),
    [
        # Tuned presets on the nominal plant with the observer (the reproduction's runs).
        ("computed_torque_full", 1e-5, 40.0),
        ("hybrid", 1e-3, 40.0 + 1e-9),
        ("smc", 5e-3, 40.0 + 1e-9),
        ("computed_torque", 2e-2, 60.0),
        ("wnn", 1e-3, 60.0),
        ("pid", 1e-3, 60.0),
    ],
)
def test_tuned_controllers_track_within_bounds(
    controller: str, rms_e4_max: float, max_force_max: float
) -> None:
    res = sc.simulate(controller, **SHORT)
    assert res.completed, res.message
    m = res.metrics
    assert np.isfinite(m["rms_e4"])
    assert m["rms_e4"] < rms_e4_max, m
    assert m["max_force"] < max_force_max, m
    assert m["faults"] == 0


def test_all_kinds_and_presets_run() -> None:
    scen = [
        {"controller": c, "preset": p, "t_final": 0.5, "window": (0.0, 0.5)}
        for c in CONTROLLERS
        for p in ("paper", "tuned")
    ]
    res = simulate_many(scen)
    assert [(r.controller, r.preset) for r in res] == [(s["controller"], s["preset"]) for s in scen]
    for r in res:
        assert len(r.t) > 0
        assert np.all(np.isfinite(r.force))


def test_model_mismatch_makes_computed_torque_worse() -> None:
    nominal = sc.simulate("computed_torque_full", **SHORT)
    heavy = sc.simulate("computed_torque_full", plant=sc.SliderCrank().scaled_inertia(1.3), **SHORT)
    assert heavy.metrics["rms_e4"] > 10 * nominal.metrics["rms_e4"]


def test_true_velocity_ablation_and_observer_error() -> None:
    obs = sc.simulate("smc", **SHORT)
    true = sc.simulate("smc", true_velocity=True, **SHORT)
    # With true velocities the recorded estimate is still the observer's, and it is good.
    assert obs.metrics["observer_rms_v_pct"] < 1.0
    assert true.metrics["rms_e4"] < 2 * obs.metrics["rms_e4"] + 1e-6


def test_same_seed_same_result_with_noise() -> None:
    kw = dict(SHORT, noise_std=[1e-4, 0.0, 0.0, 1e-5])
    a = sc.simulate("pid", seed=3, **kw)
    b = sc.simulate("pid", seed=3, **kw)
    c = sc.simulate("pid", seed=4, **kw)
    np.testing.assert_array_equal(a.force, b.force)
    np.testing.assert_array_equal(a.q_meas, b.q_meas)
    assert not np.array_equal(a.force, c.force)
    # The noise is on the measurement, with the requested spread.
    sd = np.std(a.q_meas[:, 3] - a.q[:, 3])
    assert 0.9e-5 < sd < 1.1e-5


def test_force_limit_is_respected() -> None:
    res = sc.simulate("computed_torque", force_limit=5.0, **SHORT)
    assert np.max(np.abs(res.force)) <= 5.0 + 1e-12
    assert res.metrics["saturation_fraction"] > 0


def test_config_objects_and_dicts() -> None:
    base = sc.simulate("smc", **SHORT)
    soft = sc.simulate(SmcConfig(kb=30.0), **SHORT)
    same = sc.simulate({"kind": "smc", "kb": 30.0}, **SHORT)
    assert soft.metrics["rms_e4"] > base.metrics["rms_e4"]
    np.testing.assert_array_equal(soft.force, same.force)
    off = sc.simulate(HybridConfig(adapt=False), **SHORT)
    assert np.ptp(off.weight_norm) == 0.0
    on = sc.simulate("hybrid", **SHORT)
    assert np.ptp(on.weight_norm) > 0.0
    pid = sc.simulate(PidConfig(preset="paper"), **SHORT)
    assert pid.preset == "paper"


def test_paper_preset_divergence_is_reported() -> None:
    res = sc.simulate("hybrid", preset="paper", t_final=10.0)
    assert res.status in ("completed", "diverged", "plant_failed")
    if not res.completed:
        assert "diverged" in res.message or "failed" in res.message
        assert len(res.t) < 10_000


@pytest.mark.parametrize(
    ("kwargs", "exc", "name"),
    [
        ({"controller": "nope"}, ValueError, "controller"),
        ({"controller": 3}, TypeError, "controller"),
        ({"preset": "best"}, ValueError, "preset"),
        ({"dt": 0.0}, ValueError, "dt"),
        ({"dt": float("nan")}, ValueError, "dt"),
        ({"t_final": -1.0}, ValueError, "t_final"),
        ({"dt": 2.0, "t_final": 1.0}, ValueError, "dt"),
        ({"noise_std": -1.0}, ValueError, "noise_std"),
        ({"noise_std": [1.0, 2.0]}, ValueError, "noise_std"),
        ({"force_limit": 0.0}, ValueError, "force_limit"),
        ({"seed": -1}, TypeError, "seed"),
        ({"seed": 1.5}, TypeError, "seed"),
        ({"plant": "heavy"}, TypeError, "plant"),
        ({"nominal": 1.0}, TypeError, "nominal"),
        ({"true_velocity": "yes"}, TypeError, "true_velocity"),
        ({"controller": {"kind": "smc", "bogus": 1.0}}, ValueError, "controller"),
        ({"controller": {"kind": "smc", "kb": -1.0}}, ValueError, "kb"),
        ({"controller": SmcConfig(observer={"nope": 1.0})}, ValueError, "observer.nope"),
        ({"quant_m": -1.0}, ValueError, "quant_m"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict, exc: type, name: str) -> None:
    kw = {"t_final": 0.1, **kwargs}
    with pytest.raises(exc, match=name):
        sc.simulate(**kw)
