"""python-control interop: the plant as a NonlinearIOSystem against sc.open_loop, a closed-loop
record as a TimeResponseData with named signals."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import slidercrank as sc


def test_iosys_signals_and_name(mech: sc.SliderCrank) -> None:
    sys = mech.as_iosys(name="crank")
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert sys.name == "crank"
    assert sys.input_labels == ["F1"]
    assert sys.output_labels == ["a", "da", "theta1"]
    assert sys.state_labels == ["theta1", "omega"]
    assert mech.as_iosys().name == "slidercrank"
    with pytest.raises(TypeError, match="^name"):
        mech.as_iosys(name=3)  # type: ignore[arg-type]


def held_force_response(
    sys: ct.NonlinearIOSystem,
    force: np.ndarray,
    dt: float,
    x0: tuple[float, float],
    **params: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The I/O system driven by a zero-order hold: one python-control run per held sample,
    each starting from the last state. Returns the outputs and states at the sample times."""
    x = np.array(x0, dtype=float)
    ys, xs = [], [x]
    y0 = sys.output(0.0, x, [force[0]])
    ys.append(y0)
    for k, f in enumerate(force):
        resp = ct.input_output_response(
            sys, [k * dt, (k + 1) * dt], f, x, params=params, return_states=True,
            solve_ivp_method="DOP853", solve_ivp_kwargs={"rtol": 1e-12, "atol": 1e-13},
        )  # fmt: skip
        x = resp.states[:, -1]
        xs.append(x)
        ys.append(resp.outputs[:, -1])
    return np.array(ys), np.array(xs)


@pytest.mark.parametrize(("friction", "load_torque"), [(0.0, 0.0), (0.3, -0.5)])
def test_iosys_matches_open_loop(
    any_mech: sc.SliderCrank, friction: float, load_torque: float
) -> None:
    dt = 0.02
    t = np.arange(40) * dt
    force = 8.0 * np.sin(3.0 * t) + 2.0
    x0 = sc.default_initial_state(any_mech)
    ref = sc.open_loop(
        force, dt, any_mech, rtol=1e-12, atol=1e-14, friction=friction, load_torque=load_torque
    )
    y, x = held_force_response(
        any_mech.as_iosys(), force, dt, x0, friction=friction, load_torque=load_torque
    )
    assert np.max(np.abs(y[:, 0] - ref.a)) < 1e-8
    assert np.max(np.abs(y[:, 1] - ref.slider_velocity)) < 1e-7
    assert np.max(np.abs(x[:, 0] - ref.theta)) < 1e-8
    assert np.max(np.abs(x[:, 1] - ref.omega)) < 1e-7
    np.testing.assert_array_equal(y[:, 2], x[:, 0])
    # The force moves the slider: the comparison is not between two resting plants.
    assert np.ptp(ref.a) > 0.05


def test_time_response_has_named_signals() -> None:
    res = sc.simulate("smc", t_final=1.0, window=(0.5, 1.0), label="short")
    resp = res.to_time_response()
    assert isinstance(resp, ct.TimeResponseData)
    assert resp.input_labels == ["a_d", "da_d"]
    assert resp.output_labels == ["a", "da", "theta1", "F1", "e4", "a_hat", "u_smc", "u_nn"]
    assert resp.state_labels == ["theta1", "omega"]
    np.testing.assert_array_equal(resp.time, res.t)
    outputs = dict(zip(resp.output_labels, resp.outputs, strict=True))
    np.testing.assert_array_equal(outputs["a"], res.q[:, 3])
    np.testing.assert_array_equal(outputs["F1"], res.force)
    np.testing.assert_array_equal(outputs["e4"], res.a_d - res.q[:, 3])
    np.testing.assert_array_equal(resp.inputs[0], res.a_d)
    np.testing.assert_array_equal(resp.states[1], res.qd[:, 0])
    assert "smc" in resp.title and "short" in resp.title
    df = resp.to_pandas()
    assert {"time", "a_d", "a", "F1", "theta1", "omega"} <= set(df.columns)
    # python-control's own plotting applies.
    cplt = resp.plot()
    assert len(cplt.lines.flat) > 0
