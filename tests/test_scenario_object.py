"""``sc.Scenario``: a run's settings checked once, frozen, run by ``simulate``,
``simulate_many`` and ``sweep`` as they are, and pickled for a cluster."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import _native

KW: dict[str, Any] = {
    "controller": sc.SmcConfig(kb=300.0, observer={"wn": 60.0}),
    "t_final": 0.4,
    "noise_std": 1e-5,
    "seed": 7,
    "disturbance_force": np.linspace(0.0, 1.0, 400),
    "sensor_faults": [sc.SensorFault("bias", start=0.1, duration=0.1, channel="a", value=1e-3)],
    "label": "one",
}


def test_simulate_of_a_scenario_is_simulate_of_its_keywords() -> None:
    s = sc.Scenario(**KW)
    assert sc.simulate(s) == sc.simulate(**KW)


def test_a_scenario_is_frozen() -> None:
    s = sc.Scenario(controller="pid", t_final=0.2)
    with pytest.raises(AttributeError):
        s.t_final = 1.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        s.anything = 1  # type: ignore[attr-defined]


def test_equality_is_of_the_parsed_scenario() -> None:
    a = sc.Scenario(controller="smc", t_final=0.5)
    assert a == sc.Scenario(controller=sc.SmcConfig(), t_final=0.5, seed=0)
    assert a == sc.Scenario(controller={"kind": "smc"}, t_final=0.5, preset="tuned")
    assert a != sc.Scenario(controller="smc", t_final=0.6)
    assert a != sc.Scenario(controller="smc", t_final=0.5, preset="paper")
    assert a != {"controller": "smc", "t_final": 0.5}


def test_replace_to_dict_and_repr() -> None:
    a = sc.Scenario(controller="smc", t_final=0.5, seed=3)
    assert a.to_dict() == {"controller": "smc", "t_final": 0.5, "seed": 3}
    assert repr(a) == "Scenario(controller='smc', t_final=0.5, seed=3)"
    b = a.replace(t_final=0.25, seed=None)
    assert b.to_dict() == {"controller": "smc", "t_final": 0.25}
    assert b.t_final == 0.25 and b.controller == "smc" and b.preset == "tuned"
    assert a.t_final == 0.5  # a is unchanged
    with pytest.raises(ValueError, match=r"^dt must be > 0"):
        a.replace(dt=-1.0)


def test_pickle_round_trip_keeps_the_scenario() -> None:
    s = sc.Scenario(**KW)
    back = pickle.loads(pickle.dumps(s))
    assert isinstance(back, sc.Scenario)
    assert back == s
    assert back.to_dict().keys() == s.to_dict().keys()
    assert sc.simulate(back) == sc.simulate(s)


def test_errors_name_the_argument_as_spelled() -> None:
    with pytest.raises(TypeError, match=r"unexpected keyword argument 't_fnal'"):
        sc.Scenario(t_fnal=1.0)
    with pytest.raises(ValueError, match=r"^t_final must be > 0"):
        sc.Scenario(t_final=-1.0)
    with pytest.raises(TypeError, match=r"^quant_rad must be a number, got the string '1'"):
        sc.Scenario(quant_rad="1")
    with pytest.raises(ValueError, match=r"^observer wn "):
        sc.Scenario(controller=sc.SmcConfig(observer={"wn": -1.0}))
    with pytest.raises(TypeError, match=r"^observer_after must be a number, got the string"):
        sc.Scenario(observer_after="0.5")


def test_simulate_of_a_scenario_takes_no_other_setting() -> None:
    s = sc.Scenario(controller="pid", t_final=0.2)
    with pytest.raises(TypeError, match=r"t_final: use scenario.replace\(t_final=...\)"):
        sc.simulate(s, t_final=0.3)


def test_batches_take_scenarios_and_dicts() -> None:
    s = sc.Scenario(controller="pid", t_final=0.2, seed=1)
    d = {"controller": "pid", "t_final": 0.2, "seed": 2}
    runs = sc.simulate_many([s, d])
    assert runs[0] == sc.simulate(s) and runs[1] == sc.simulate(**d)
    # The native functions take them as they are, and name the index of a bad dict.
    out = _native.closed_loop_batch_run([s, sc.Scenario(**d)], threads=1)
    assert [o["status"] for o in out] == ["completed", "completed"]
    with pytest.raises(TypeError, match=r"^scenarios\[1\]: scenario must be a Scenario or a dict"):
        _native.closed_loop_batch_check([s, 3])  # type: ignore[list-item]


def test_sweep_takes_a_scenario_as_its_base() -> None:
    base = sc.Scenario(controller="smc", t_final=0.3)
    table, runs, scenarios = sc.sweep(base, grid={"seed": [0, 1]})
    assert len(table) == 2 and scenarios[1]["seed"] == 1
    assert runs[1] == sc.simulate(base.replace(seed=1))
