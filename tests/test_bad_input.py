"""Bad input to the public API: wrong types, NaN/inf, huge sizes, empty arrays, out-of-range
values. Each is a ValueError/TypeError (or MemoryError) naming the argument; nothing crashes,
hangs or returns a silent NaN. Then a property-based test draws arguments at random and
accepts only a result or one of those errors."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import slidercrank as sc

NAN, INF = math.nan, math.inf

SIMULATE_CASES: list[tuple[dict[str, Any], type[Exception], str]] = [
    ({"t_final": NAN}, ValueError, "t_final"),
    ({"t_final": INF}, ValueError, "t_final"),
    ({"t_final": "10"}, TypeError, "t_final"),
    ({"dt": -1e-3}, ValueError, "dt"),
    ({"t_final": 1e9}, ValueError, "t_final"),
    ({"reference": "sine"}, TypeError, "reference"),
    ({"reference": sc.Sine(offset=0.5, amplitude=0.3)}, ValueError, "reference"),
    ({"plant": sc.SliderCrank(l1=0.2)}, ValueError, "reference"),
    ({"friction": -1.0}, ValueError, "friction"),
    ({"friction": NAN}, ValueError, "friction"),
    ({"coulomb": -0.1}, ValueError, "coulomb"),
    ({"coulomb_band": 0.0}, ValueError, "coulomb_band"),
    ({"load_torque": NAN}, ValueError, "load_torque"),
    ({"load_torque": np.zeros(7)}, ValueError, "load_torque"),
    ({"load_torque": []}, ValueError, "load_torque"),
    ({"disturbance_force": [[1.0]]}, ValueError, "disturbance_force"),
    ({"disturbance_force": "x"}, TypeError, "disturbance_force"),
    ({"disturbance_force": np.full(100, INF)}, ValueError, "disturbance_force"),
    ({"window": (1.0,)}, TypeError, "window"),
    ({"window": (0.5, 0.2)}, ValueError, "window"),
    ({"window": (NAN, 1.0)}, ValueError, "window"),
    ({"observer_qd0": [0.0, 0.0]}, ValueError, "observer_qd0"),
    ({"theta0": INF}, ValueError, "theta0"),
    ({"rtol": 0.0}, ValueError, "rtol"),
    ({"label": 3}, TypeError, "label"),
    ({"controller": {"kind": "smc", "kb": "abc"}}, TypeError, "kb"),
    ({"controller": {"kind": "hybrid", "adapt": 0.5}}, TypeError, "adapt"),
    ({"controller": {"kind": "hybrid", "lamda": 60.0}}, ValueError, "lamda"),
    ({"controller": {"kind": "smc", "observer": {"wn": -1.0}}}, ValueError, "observer wn"),
    ({"controller": {"kind": "pid", "kp": INF}}, ValueError, "kp"),
]


@pytest.mark.parametrize(("kwargs", "exc", "name"), SIMULATE_CASES)
def test_simulate_bad_input(kwargs: dict[str, Any], exc: type[Exception], name: str) -> None:
    kw = {"t_final": 0.1, **kwargs}
    with pytest.raises(exc, match=name):
        sc.simulate(**kw)
    # The same through a batch.
    with pytest.raises(exc, match=name):
        sc.simulate_many([kw])


def test_unknown_setting_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"^lamda is not a setting of hybrid \(valid: lambda"):
        sc.HybridConfig(lamda=60.0)


REFERENCE_CASES: list[tuple[Any, type[Exception], str]] = [
    (lambda: sc.Sine(omega=0.0), ValueError, "omega"),
    (lambda: sc.Sine(amplitude=-0.1), ValueError, "amplitude"),
    (lambda: sc.Sine(offset=NAN), ValueError, "offset"),
    (lambda: sc.PointToPoint(start=0.1, end=0.5, duration=0.0), ValueError, "duration"),
    (lambda: sc.PointToPoint(start=0.1, end=INF, duration=1.0), ValueError, "end"),
    (lambda: sc.MultiSine(offset=0.3, amplitudes=[], omegas=[]), ValueError, "amplitudes"),
    (lambda: sc.MultiSine(offset=0.3, amplitudes=[0.1], omegas=[1, 2]), ValueError, "omegas"),
    (
        lambda: sc.MultiSine(offset=0.3, amplitudes=[0.1] * 9, omegas=[1] * 9),
        ValueError,
        "amplitudes",
    ),
    (lambda: sc.SampledReference([0.0, 1.0, 3.0], [0.3, 0.3, 0.3]), ValueError, "uniform"),
    (lambda: sc.SampledReference([0.0], [0.3]), ValueError, "t"),
    (lambda: sc.SampledReference([0.0, 1.0], [0.3]), ValueError, "a"),
    (lambda: sc.SampledReference([1.0, 0.0], [0.3, 0.3]), ValueError, "increasing"),
    (lambda: sc.SampledReference([0.0, 1.0], [0.3, NAN]), ValueError, "a"),
    (
        lambda: sc.PointToPoint(start=0.1, end=0.7, duration=1.0).validate(),
        ValueError,
        "point_to_point",
    ),
    (
        lambda: sc.PointToPoint(start=0.0, end=0.5, duration=1.0).validate(),
        ValueError,
        "dead centre",
    ),
    (lambda: sc.Sine().sample([[0.0]]), ValueError, "t"),
]


@pytest.mark.parametrize(("make", "exc", "name"), REFERENCE_CASES)
def test_reference_bad_input(make: Any, exc: type[Exception], name: str) -> None:
    with pytest.raises(exc, match=name):
        make()


OPEN_LOOP_CASES: list[tuple[dict[str, Any], type[Exception], str]] = [
    ({"force": []}, ValueError, "force"),
    ({"force": [NAN]}, ValueError, "force"),
    ({"force": "abc"}, TypeError, "force"),
    ({"coulomb": -1.0}, ValueError, "coulomb"),
    ({"coulomb_band": -1.0}, ValueError, "coulomb_band"),
    ({"load_torque": [1.0, 2.0]}, ValueError, "load_torque"),
    ({"disturbance_force": [NAN] * 10}, ValueError, "disturbance_force"),
]


@pytest.mark.parametrize(("kwargs", "exc", "name"), OPEN_LOOP_CASES)
def test_open_loop_bad_input(kwargs: dict[str, Any], exc: type[Exception], name: str) -> None:
    kw: dict[str, Any] = {"force": np.zeros(10), "dt": 1e-3, **kwargs}
    with pytest.raises(exc, match=name):
        sc.open_loop(**kw)


def test_open_loop_sample_cap_is_the_closed_loops() -> None:
    cap = sc._native.closed_loop_defaults()["max_samples"]
    force = np.zeros(cap + 1)
    with pytest.raises(ValueError, match="more than the limit"):
        sc.open_loop(force, 1e-3)


def test_huge_run_is_an_error_before_any_work() -> None:
    with pytest.raises((ValueError, MemoryError)):
        sc.simulate("pid", t_final=5e4)


finite = st.floats(allow_nan=True, allow_infinity=True, width=64)
anything = st.one_of(
    finite,
    st.integers(-10, 10),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
    st.lists(finite, max_size=5),
)
ERRORS = (ValueError, TypeError, MemoryError)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    # Sizes stay small (a legal run of 1e8 samples is not bad input, only slow).
    t_final=st.one_of(st.floats(-1.0, 0.3), st.sampled_from([NAN, INF, -INF, 1e300]), st.none()),
    dt=st.one_of(st.floats(-1e-3, 0.0), st.floats(1e-4, 0.05), st.sampled_from([NAN, 1e-300])),
    friction=anything,
    coulomb=anything,
    load_torque=anything,
    disturbance_force=anything,
    noise_std=anything,
    window=st.one_of(st.none(), st.tuples(finite, finite)),
    controller=st.sampled_from(["hybrid", "smc", "pid", "wnn", "nope", 3]),
)
def test_simulate_property(**kw: Any) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = sc.simulate(**kw)
        except ERRORS:
            return
    assert np.all(np.isfinite(res.force))
    assert len(res.t) > 0
    # Never a silent NaN: NaN metrics come with a warning naming the window.
    if not math.isfinite(res.metrics["rms_e4"]):
        assert any("holds no sample" in str(w.message) for w in caught), res.metrics


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["sine", "p2p", "multi", "sampled"]),
    a=finite,
    b=finite,
    c=finite,
    t=st.one_of(finite, st.lists(finite, max_size=4)),
)
def test_reference_property(kind: str, a: float, b: float, c: float, t: Any) -> None:
    try:
        if kind == "sine":
            r: Any = sc.Sine(offset=a, amplitude=b, omega=c)
        elif kind == "p2p":
            r = sc.PointToPoint(start=a, end=b, duration=c)
        elif kind == "multi":
            r = sc.MultiSine(offset=a, amplitudes=[b], omegas=[c])
        else:
            r = sc.SampledReference([0.0, 1.0, 2.0], [a, b, c])
        out = r.sample(t)
    except ERRORS:
        return
    for v in out.values():
        assert np.all(np.isfinite(v))


@settings(max_examples=40, deadline=None)
@given(
    force=st.one_of(st.lists(finite, max_size=50), finite, st.text(max_size=2)),
    dt=finite,
    friction=finite,
    coulomb=finite,
)
def test_open_loop_property(force: Any, dt: float, friction: float, coulomb: float) -> None:
    try:
        res = sc.open_loop(force, dt, friction=friction, coulomb=coulomb)
    except (*ERRORS, RuntimeError):
        # RuntimeError: the integrator gave up on a legal but extreme input (documented).
        return
    assert np.all(np.isfinite(res.q))


@settings(max_examples=60, deadline=None)
@given(
    params=st.dictionaries(
        st.sampled_from(["m1", "m2", "m3", "l1", "l2", "lc1", "lc2", "izz1", "gravity", "bogus"]),
        st.one_of(finite, st.text(max_size=2)),
        max_size=3,
    )
)
def test_slider_crank_property(params: dict[str, Any]) -> None:
    try:
        mech = sc.SliderCrank(**params)
    except ERRORS:
        return
    assert mech.stroke > 0


# --- The bad inputs of issue 17: each a clear error naming the argument as spelled ---------


def test_open_loop_too_many_steps_names_dt_or_omega0_and_the_limit() -> None:
    with pytest.raises(ValueError, match=r"dt = 1000000 s is too long.*max_steps = 100000"):
        sc.open_loop([2.0] * 10, 1e6)
    with pytest.raises(ValueError, match=r"omega0 = 100000000 rad/s is too fast.*max_steps"):
        sc.open_loop([0.0] * 10, 1e-3, omega0=1e8)


@pytest.mark.parametrize(
    ("kwargs", "exc", "message"),
    [
        ({"t_final": "10"}, TypeError, "t_final must be a number, got the string '10'"),
        ({"dt": "1e-3"}, TypeError, "dt must be a number, got the string '1e-3'"),
        (
            {"disturbance_force": "2"},
            TypeError,
            "disturbance_force must be a number, got the string '2'",
        ),
        ({"seed": 2**70}, TypeError, r"seed must be an integer in \[0, 2\*\*64 - 1\]"),
        ({"seed": -1}, TypeError, r"seed must be an integer in \[0, 2\*\*64 - 1\]"),
    ],
)
def test_simulate_strings_and_seed(
    kwargs: dict[str, Any], exc: type[Exception], message: str
) -> None:
    kw = {"t_final": 0.1, **kwargs}
    with pytest.raises(exc, match=message):
        sc.simulate("smc", **kw)
    # The same through a batch, with the scenario's index.
    with pytest.raises(exc, match=r"scenarios\[0\]: " + message):
        sc.simulate_many([{"controller": "smc", **kw}])


def test_sampled_reference_outside_the_run_is_an_error() -> None:
    # Logger time stamps: the table starts at 1000 s, the run covers 0-1 s.
    t = 1000.0 + np.arange(0.0, 2.0, 1e-3)
    ref = sc.SampledReference(t, 0.3 + 0.1 * np.sin(t))
    with pytest.raises(ValueError, match=r"reference: .* from 1000 s .* pass t - t\[0\]"):
        sc.simulate("smc", t_final=1.0, reference=ref)


def test_sampled_reference_held_at_the_ends_warns() -> None:
    t = np.arange(0.2, 0.8, 1e-3)
    ref = sc.SampledReference(t, 0.3 + 0.1 * np.sin(t))
    with pytest.warns(UserWarning, match="reference: the SampledReference") as got:
        sc.simulate("smc", t_final=1.0, reference=ref)
    messages = [str(w.message) for w in got]
    assert any("starts at t = 0.2 s; before it" in m for m in messages), messages
    assert any("ends at t = 0.8 s, before t_final = 1 s" in m for m in messages), messages
    # A table covering the run does not warn.
    full = sc.SampledReference(
        np.arange(0.0, 1.5, 1e-3), 0.3 + 0.1 * np.sin(np.arange(0.0, 1.5, 1e-3))
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc.simulate("smc", t_final=1.0, reference=full)


def test_sampled_reference_jitter_is_accepted_and_a_non_uniform_grid_says_how_to_resample() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 1.0, 1e-3)
    a = 0.3 + 0.1 * np.sin(t)
    jittered = sc.SampledReference(t + rng.uniform(-1e-9, 1e-9, t.size), a)
    # Within the stated tolerance the table is the uniform grid (the same reference).
    exact = sc.SampledReference(t, a)
    np.testing.assert_allclose(jittered.sample(0.5)["a"], exact.sample(0.5)["a"], atol=1e-9)
    bent = t + 0.3 * t**2  # truly non-uniform
    with pytest.raises(ValueError, match=r"t must be a uniform grid.*numpy.interp"):
        sc.SampledReference(bent, a)


def test_sweep_names_the_grid_key_and_the_scenario() -> None:
    with pytest.raises(
        ValueError, match=r"^scenarios\[1\]: friction.*\(the sweep's grid\['friction'\]=-1.0\)"
    ):
        sc.sweep({"controller": "smc", "t_final": 0.1}, grid={"friction": [0.0, -1.0]})


def test_srwnn_from_dict_says_what_is_expected() -> None:
    with pytest.raises(ValueError, match=r"expected the dict SRWNN.to_dict\(\) writes.*\['a'\]"):
        sc.SRWNN.from_dict({"a": 1})


def test_teacher_data_too_many_runs_blames_runs() -> None:
    with pytest.raises(ValueError, match=r"^runs = 1000000 with t_final = 5 s"):
        sc.teacher_data(runs=10**6)


def test_fit_with_2d_x_is_a_value_error() -> None:
    from slidercrank import training

    net = training.initial_network()
    with pytest.raises(ValueError, match=r"x must have shape \(runs, N, n_inputs = 5\)"):
        training.fit(net, np.zeros((100, 5)), np.zeros(100), epochs=1, progress=False)


def test_to_bytes_f32_names_the_weight_index_and_value() -> None:
    net = sc.SRWNN.paper()
    w = net.weights
    w[3] = 1e300
    net.weights = w
    with pytest.raises(
        ValueError, match=r"weight at index 3 of the flat weight vector \(value 1e300"
    ):
        net.to_bytes("f32")


def test_mechanism_whose_dynamics_overflow_is_refused() -> None:
    with pytest.raises(ValueError, match="l1 is too large"):
        sc.SliderCrank(l1=1e200, l2=2e200)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--bogus"], "--bogus"),
        (["demo", "--bogus"], "--bogus"),
        (["demo", "--dt", "1e-12", "-q"], "dt"),
        (["train-hybrid", "--out", "x.rs", "--t-final", "0"], "--t-final"),
    ],
)
def test_cli_bad_arguments_exit_2_with_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str], tmp_path: Any
) -> None:
    from slidercrank.cli import main

    argv = [a if a != "x.rs" else str(tmp_path / "x.rs") for a in argv]
    if argv[0] == "demo":
        argv += ["--out", str(tmp_path)]
    try:
        status = main(argv)
    except SystemExit as e:
        status = int(e.code or 0)
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert needle in err and "\n" not in err, err


def test_cli_reproduce_into_a_file_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Any
) -> None:
    from slidercrank.cli import main

    path = tmp_path / "results.txt"
    path.write_text("not a folder")
    assert main(["reproduce", "--out", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--out" in err and "\n" not in err, err


def test_a_diverged_run_says_which_bound_it_crossed() -> None:
    # A 1e4 rad/s sine: the plant starts at the reference's crank speed, far above the
    # divergence bound; the message names the bound and the likely cause.
    with pytest.warns(UserWarning, match="metrics window"):
        res = sc.simulate("hybrid", reference=sc.Sine(amplitude=0.1, omega=1e4), t_final=1.0)
    assert res.status == "diverged"
    assert "crank speed" in res.message and "divergence_speed = 1000 rad/s" in res.message
    assert "too fast" in res.message
