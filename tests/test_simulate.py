"""Closed-loop simulation from Python: bounds on error and force, the result's shape, bad
input, determinism with noise. (Bounds, not exact trajectories.)"""

from __future__ import annotations

import importlib
import math
import re

import numpy as np
import pytest

import slidercrank as sc
from slidercrank.batch import simulate_many
from slidercrank.simulate import (
    CONTROLLERS,
    ControllerLike,
    HybridConfig,
    PidConfig,
    SmcConfig,
)

SHORT = {"t_final": 4.0, "window": (2.0, 4.0)}

# (The package attributes sc.simulate and sc.reproduce are the functions, which hide the
# submodules of the same name: the modules come from importlib.)
_SIM = importlib.import_module("slidercrank.simulate")
_REP = importlib.import_module("slidercrank.reproduce")
_BATCH = importlib.import_module("slidercrank.batch")


@pytest.mark.parametrize(
    ("name", "module"),
    [
        ("ControllerConfig", _SIM),
        ("HybridConfig", _SIM),
        ("SmcConfig", _SIM),
        ("ComputedTorqueConfig", _SIM),
        ("ComputedTorqueFullConfig", _SIM),
        ("WnnConfig", _SIM),
        ("PidConfig", _SIM),
        ("SimulationResult", _SIM),
        ("simulate", _SIM),
        ("simulate_many", _BATCH),
        ("reproduce", _REP),
        ("Reproduction", _REP),
    ],
)
def test_package_exports_the_closed_loop_api(name: str, module: object) -> None:
    assert getattr(sc, name) is getattr(module, name)
    assert name in sc.__all__


def test_package_all_is_in_sync() -> None:
    assert sorted(set(sc.__all__)) == sorted(sc.__all__), "duplicates in __all__"
    for name in sc.__all__:
        assert hasattr(sc, name), name
    # Every config class of simulate.py is exported.
    configs = {
        n
        for n, v in vars(_SIM).items()
        if isinstance(v, type) and issubclass(v, _SIM.ControllerConfig)
    }
    assert configs <= set(sc.__all__), configs - set(sc.__all__)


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


def test_infinite_force_limit_removes_the_presets_limit() -> None:
    # A start 0.3 rad off the reference asks for more than the tuned SMC's own 40 N.
    theta0, omega0 = sc.default_initial_state()
    kw = {"t_final": 0.5, "window": (0.0, 0.5), "theta0": theta0 + 0.3, "omega0": omega0}
    kept = sc.simulate("smc", **kw)
    assert np.max(np.abs(kept.force)) == pytest.approx(40.0)
    removed = sc.simulate("smc", force_limit=math.inf, **kw)
    assert np.max(np.abs(removed.force)) > 41.0
    with pytest.raises(ValueError, match="force_limit"):
        sc.simulate("smc", force_limit=-math.inf, t_final=0.1)


def test_observer_model_term_is_selectable() -> None:
    closed = sc.simulate(SmcConfig(observer={"model_term": "closed_chain"}), **SHORT)
    paper = sc.simulate(SmcConfig(observer={"model_term": "paper"}), **SHORT)
    # The open-chain term ignores the linkage's reaction: a clearly worse velocity estimate
    # (measured about 0.0001 % vs several %), and the loop still closes.
    assert closed.metrics["observer_rms_v_pct"] < 0.01
    assert 1.0 < paper.metrics["observer_rms_v_pct"] < 20.0, paper.metrics
    assert paper.completed
    with pytest.raises(ValueError, match="model_term"):
        sc.simulate(SmcConfig(observer={"model_term": "kkt"}), t_final=0.1)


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


def test_preset_argument_applies_to_a_controller_given_by_name() -> None:
    assert sc.simulate("pid", t_final=0.1).preset == "tuned"
    assert sc.simulate("pid", preset=None, t_final=0.1).preset == "tuned"
    assert sc.simulate("pid", preset="paper", t_final=0.1).preset == "paper"


@pytest.mark.parametrize(
    "controller",
    [PidConfig(kp=100.0), {"kind": "pid", "kp": 100.0}],
    ids=["config", "dict"],
)
def test_preset_argument_applies_to_a_config_without_a_preset(controller: ControllerLike) -> None:
    assert PidConfig().preset is None
    tuned = sc.simulate(controller, t_final=0.5)
    paper = sc.simulate(controller, preset="paper", t_final=0.5)
    assert (tuned.preset, paper.preset) == ("tuned", "paper")
    assert not np.array_equal(tuned.force, paper.force)


@pytest.mark.parametrize(
    "controller",
    [PidConfig(preset="paper"), {"kind": "pid", "preset": "paper"}],
    ids=["config", "dict"],
)
def test_own_preset_of_a_config_or_dict_wins(controller: ControllerLike) -> None:
    own = sc.simulate(controller, t_final=0.5)
    assert own.preset == "paper"
    by_name = sc.simulate("pid", preset="paper", t_final=0.5)
    np.testing.assert_array_equal(own.force, by_name.force)
    # The same preset again is no conflict.
    again = sc.simulate(controller, preset="paper", t_final=0.5)
    np.testing.assert_array_equal(again.force, own.force)
    # ... also through simulate_many.
    (many,) = simulate_many([{"controller": controller, "t_final": 0.5}])
    assert many.preset == "paper"


@pytest.mark.parametrize(
    ("controller", "other"),
    [
        (PidConfig(preset="paper"), "tuned"),
        ({"kind": "pid", "preset": "paper"}, "tuned"),
        (SmcConfig(preset="tuned"), "paper"),
        ({"kind": "smc", "preset": "tuned"}, "paper"),
    ],
    ids=["config", "dict", "config-tuned", "dict-tuned"],
)
def test_preset_argument_contradicting_the_own_preset_is_an_error(
    controller: ControllerLike, other: str
) -> None:
    with pytest.raises(ValueError, match=r"^preset="):
        sc.simulate(controller, preset=other, t_final=0.1)
    with pytest.raises(ValueError, match=r"^scenarios\[0\]: preset="):
        simulate_many([{"controller": controller, "preset": other, "t_final": 0.1}])


def test_preset_of_the_wrong_type_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="^preset"):
        sc.simulate("pid", preset=1, t_final=0.1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="^preset"):
        sc.simulate({"kind": "pid", "preset": 1}, t_final=0.1)


_HEAVY = sc.SliderCrank().scaled_inertia(1.3)


@pytest.mark.parametrize("heavy", [False, True], ids=["nominal", "heavy"])
@pytest.mark.parametrize("controller", ["hybrid", "computed_torque", "wnn", "computed_torque_full"])
def test_paper_preset_divergence_is_reported(controller: str, heavy: bool) -> None:
    # README: with the paper preset every run of the reproduction diverges between 2.8 and
    # 6.6 s, except the WNN on the heavier plant, which completes but tracks with ~0.23 m RMS.
    res = sc.simulate(controller, preset="paper", t_final=10.0, plant=_HEAVY if heavy else None)
    if controller == "wnn" and heavy:
        assert res.status == "completed", res.message
        assert len(res.t) == 10_000
        assert np.max(np.abs(res.e4)) <= 0.5
        # Completing is not tracking: the metrics must show the error.
        assert res.metrics["rms_e4"] > 0.1, res.metrics
        return
    assert res.status == "diverged", res.message
    assert not res.completed
    m = re.fullmatch(r"diverged at t = (\d+\.\d{3}) s: (.*)", res.message)
    assert m is not None, res.message
    t_div = float(m.group(1))
    assert 2.75 <= t_div <= 6.65, t_div  # "between 2.8 and 6.6 s" at the README's precision
    # The record stops at the sample that crossed a divergence bound (|e4| > 0.5 m or a crank
    # speed above 1000 rad/s).
    assert len(res.t) < 10_000
    assert res.t[-1] == pytest.approx(t_div, abs=1e-3)
    assert abs(res.e4[-1]) > 0.5 or abs(res.qd[-1, 0]) > 1000.0
    # The message names the bound that was crossed.
    if abs(res.e4[-1]) > 0.5:
        assert "divergence_bound = 0.5 m" in m.group(2), res.message
    else:
        assert "divergence_speed = 1000 rad/s" in m.group(2), res.message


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
        ({"controller": {"kind": "smc", "bogus": 1.0}}, ValueError, "^bogus is not a setting"),
        ({"controller": {"kind": "smc", "kb": -1.0}}, ValueError, "kb"),
        ({"controller": {"kind": "smc", "observer": {"nope": 1.0}}}, ValueError, "observer nope"),
        ({"quant_m": -1.0}, ValueError, "quant_m"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict, exc: type, name: str) -> None:
    kw = {"t_final": 0.1, **kwargs}
    with pytest.raises(exc, match=name):
        sc.simulate(**kw)
