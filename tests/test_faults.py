"""Sensor faults from Python: injected, flagged in the record, counted in the metrics,
recovered from; the computation delay; the settings' preset values."""

from __future__ import annotations

import numpy as np
import pytest

import slidercrank as sc


def test_a_zero_burst_is_rejected_flagged_and_recovered_from() -> None:
    burst = sc.SensorFault("zero", start=2.0, duration=0.05, channel="a")
    res = sc.simulate("hybrid", t_final=3.0, sensor_faults=[burst])
    assert res.completed
    flagged = np.flatnonzero(res.sensor_fault)
    assert len(flagged) == 50
    assert res.t[flagged[0]] == pytest.approx(2.0) and res.t[flagged[-1]] == pytest.approx(2.049)
    # Every zero reading is rejected (fault code 3: the controller ran on the prediction).
    assert np.all(res.fault[flagged] == 3)
    m = res.metrics
    assert m["sensor_faults"] == 50 and m["faults"] >= 50
    assert m["longest_fault"] == pytest.approx(0.05)
    assert 0.0 <= m["recovery"] <= 0.5
    assert np.max(np.abs(res.force)) <= 40.0


def test_without_faults_the_recovery_is_nan() -> None:
    m = sc.simulate("smc", t_final=1.0).metrics
    assert m["sensor_faults"] == 0 and np.isnan(m["recovery"])


def test_faults_run_in_a_batch_and_random_bursts_are_seeded() -> None:
    a = sc.random_bursts("spike", n=3, t_final=3.0, duration=0.01, value=0.02, t_min=1.0, seed=4)
    assert a == sc.random_bursts(
        "spike", n=3, t_final=3.0, duration=0.01, value=0.02, t_min=1.0, seed=4
    )
    assert all(1.0 <= f.start <= 2.99 for f in a)
    out = sc.simulate_many(
        [
            {"controller": "pid", "t_final": 3.0, "sensor_faults": a},
            {"controller": "pid", "t_final": 3.0},
        ]
    )
    assert out[0].sensor_fault.sum() >= 10 and out[1].sensor_fault.sum() == 0


@pytest.mark.parametrize(
    ("kwargs", "exc", "text"),
    [
        ({"kind": "glitch", "start": 1.0, "duration": 0.1}, ValueError, "kind must be one of"),
        ({"kind": "zero", "start": 1.0, "duration": 0.0}, ValueError, "duration must be > 0"),
        ({"kind": "zero", "start": -1.0, "duration": 0.1}, ValueError, "start must be >= 0"),
        ({"kind": "zero", "start": "1", "duration": 0.1}, TypeError, "start must be a number"),
        ({"kind": "zero", "start": 1.0, "duration": 0.1, "channel": "b"}, ValueError, "channel"),
        ({"kind": "zero", "start": 1.0, "duration": 0.1, "value": 1.0}, ValueError, "value is not"),
    ],
)
def test_bad_faults_name_the_argument(kwargs: dict[str, object], exc: type, text: str) -> None:
    with pytest.raises(exc, match=text):
        sc.SensorFault(**kwargs)  # type: ignore[arg-type]


def test_sensor_faults_must_be_a_list_of_faults() -> None:
    with pytest.raises(TypeError, match="sensor_faults"):
        sc.simulate("smc", t_final=0.5, sensor_faults=sc.SensorFault("zero", 0.1, 0.1))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"sensor_faults\[0\]"):
        sc.simulate("smc", t_final=0.5, sensor_faults=[("zero", "a", 0.1, 0.1, 0.0)])  # type: ignore[list-item]


def test_delay_shifts_the_force_by_whole_samples() -> None:
    a = sc.simulate("pid", t_final=0.5, true_velocity=True)
    b = sc.simulate("pid", t_final=0.5, true_velocity=True, delay=1)
    assert b.force[0] == 0.0
    assert not np.array_equal(a.force, b.force)
    with pytest.raises(TypeError, match=r"delay must be an integer in \[0, 2\*\*64 - 1\]"):
        sc.simulate("pid", t_final=0.5, delay=-1)
    with pytest.raises(TypeError, match="delay must be an integer"):
        sc.simulate("pid", t_final=0.5, delay=1.5)  # type: ignore[arg-type]


def test_settings_show_each_presets_value() -> None:
    kb = next(s for s in sc.settings("hybrid") if s.name == "kb")
    assert (kb.paper, kb.tuned) == (0.01, 1000.0)
    assert "tuned 1000" in kb.line()
    wn = next(s for s in sc.observer_settings() if s.name == "wn")
    assert wn.tuned == pytest.approx(50.0)
    assert wn.search is not None and wn.search[2] is True
    assert "quant_rad" in [s.name for s in sc.run_settings()]
