"""The controller stepped from Python (`sc.Controller`) and the plant stepped likewise
(`sc.Plant`): a plain Python loop of the two reproduces `sc.simulate` bit for bit, the
controller closes a loop with the plant in python-control, and bad inputs are errors that
name the argument."""

from __future__ import annotations

import math
import pickle
from typing import Any

import numpy as np
import pytest

import slidercrank as sc

DT = 1e-3


def python_loop(
    ctl: sc.Controller,
    plant: sc.Plant,
    reference: Any,
    n: int,
    *,
    corrupt: Any = None,
    true_velocity: bool = False,
    load_torque: float = 0.0,
) -> dict[str, np.ndarray]:
    """Runs `n` samples: measure, step the controller, step the plant (the runner's order)."""
    rec: dict[str, list[Any]] = {k: [] for k in ("q", "q_meas", "force", "u_smc", "u_nn")}
    rec.update({k: [] for k in ("q_hat", "qd_hat", "fault", "saturated", "e4_ctl")})
    for k in range(n):
        t = k * ctl.dt
        q = plant.q
        m = q.copy() if corrupt is None else corrupt(t, q.copy())
        s = ctl.step(m, reference, t, qd=plant.qd if true_velocity else None)
        plant.step(s.force, load_torque)
        for key, v in (
            ("q", q), ("q_meas", m), ("force", s.force), ("u_smc", s.u_smc), ("u_nn", s.u_nn),
            ("q_hat", s.q_hat), ("qd_hat", s.qd_hat), ("fault", s.fault),
            ("saturated", s.saturated), ("e4_ctl", s.e4),
        ):  # fmt: skip
            rec[key].append(v)
    return {k: np.array(v) for k, v in rec.items()}


def assert_same_run(loop: dict[str, np.ndarray], res: sc.SimulationResult) -> None:
    """Every recorded signal of the loop equals the simulator's, bit for bit."""
    assert len(loop["force"]) == len(res.force)
    for key in ("force", "u_smc", "u_nn", "q", "q_hat", "qd_hat"):
        np.testing.assert_array_equal(loop[key], getattr(res, key), err_msg=key)
    np.testing.assert_array_equal(loop["q_meas"], res.q_meas)
    np.testing.assert_array_equal(loop["fault"], res.fault)
    np.testing.assert_array_equal(loop["saturated"], res.saturated)
    assert (loop["force"] == res.force).all()


def test_tuned_hybrid_loop_reproduces_simulate_bit_for_bit() -> None:
    ref = sc.Sine()
    res = sc.simulate("hybrid", preset="tuned", t_final=3.0, reference=ref)
    ctl = sc.Controller("hybrid", dt=DT, preset="tuned")
    loop = python_loop(ctl, sc.Plant(dt=DT, reference=ref), ref, len(res.force))
    assert_same_run(loop, res)
    # The network adapted on the way, and the controller gives it as simulate does.
    net, final = ctl.network(), res.final_network
    assert net is not None and final is not None
    assert net.to_bytes("f64") == final.to_bytes("f64")
    assert ctl.samples == len(res.force)


def test_smc_on_a_mismatched_plant_with_disturbances_bit_for_bit() -> None:
    """Another controller, a plant 30% heavier than the nominal model with friction and a load
    torque, and a point-to-point reference."""
    heavy = sc.SliderCrank().scaled_inertia(1.3)
    ref = sc.PointToPoint(start=0.1, end=0.5, t_start=0.2, duration=1.0)
    cfg = sc.SmcConfig(preset="paper", kb=300.0)
    res = sc.simulate(
        cfg, t_final=1.5, plant=heavy, reference=ref, friction=0.02, coulomb=0.05,
        load_torque=0.1, force_limit=15.0,
    )  # fmt: skip
    ctl = sc.Controller(cfg, dt=DT, force_limit=15.0)
    plant = sc.Plant(heavy, DT, reference=ref, friction=0.02, coulomb=0.05)
    loop = python_loop(ctl, plant, ref, len(res.force), load_torque=0.1)
    assert_same_run(loop, res)
    assert loop["saturated"].any(), "the limit should clip some samples of this run"
    assert np.abs(loop["force"]).max() <= 15.0


def test_sensor_fault_and_true_velocity_bit_for_bit() -> None:
    """A slider dropout that reads NaN (the tuned observer rejects it, fault code 3) and the
    ablation with the true velocities."""
    fault = sc.SensorFault("dropout_nan", start=0.5, duration=0.05, channel="a")

    def corrupt(t: float, q: np.ndarray) -> np.ndarray:
        if fault.start <= t < fault.start + fault.duration:
            q[3] = math.nan
        return q

    res = sc.simulate("hybrid", t_final=1.0, sensor_faults=[fault])
    loop = python_loop(sc.Controller("hybrid"), sc.Plant(), sc.Sine(), 1000, corrupt=corrupt)
    assert_same_run(loop, res)
    assert (loop["fault"] == 3).sum() >= 50

    res = sc.simulate("computed_torque_full", t_final=1.0, true_velocity=True)
    ctl = sc.Controller("computed_torque_full")
    loop = python_loop(ctl, sc.Plant(), sc.Sine(), 1000, true_velocity=True)
    assert_same_run(loop, res)


def test_slider_triple_matches_the_reference_object() -> None:
    """A reference strictly inside the stroke given as (a_d, da_d, dda_d) samples gives the
    same crank reference (upper branch) and so the same forces as the reference object."""
    ref = sc.PointToPoint(start=0.2, end=0.45, t_start=0.1, duration=0.6)
    t = np.arange(800) * DT
    r = ref.sample(t)
    a, b = sc.Controller("hybrid"), sc.Controller("hybrid")
    pa, pb = sc.Plant(reference=ref), sc.Plant(reference=ref)
    for k in range(len(t)):
        fa = a.step(pa.q, ref, t[k]).force
        fb = b.step(pb.q, (r["a"][k], r["da"][k], r["dda"][k]), t[k]).force
        assert fa == fb, k
        pa.step(fa)
        pb.step(fb)


def test_reset_restarts_as_built() -> None:
    ref = sc.Sine()
    ctl = sc.Controller("hybrid")
    first = python_loop(ctl, sc.Plant(), ref, 300)
    ctl.reset()
    assert ctl.samples == 0
    again = python_loop(ctl, sc.Plant(), ref, 300)
    np.testing.assert_array_equal(first["force"], again["force"])
    # An explicit start at the first measurement is the same as starting there implicitly.
    ctl.reset(sc.Plant().q, qd0=[0.0, 0.0, 0.0, 0.0])
    explicit = python_loop(ctl, sc.Plant(), ref, 300)
    np.testing.assert_array_equal(first["force"], explicit["force"])
    # A different initial velocity estimate changes the run.
    ctl.reset(sc.Plant().q, qd0=[1.0, 0.0, 0.0, 0.3])
    other = python_loop(ctl, sc.Plant(), ref, 300)
    assert (other["force"] != first["force"]).any()


def test_commit_false_leaves_the_controller_unchanged() -> None:
    ctl, plant, ref = sc.Controller("hybrid"), sc.Plant(), sc.Sine()
    for k in range(50):
        tried = ctl.step(plant.q, ref, k * DT, commit=False)
        assert ctl.samples == k
        done = ctl.step(plant.q, ref, k * DT)
        assert tried.force == done.force and (tried.q_hat == done.q_hat).all()
        plant.step(done.force)


def test_properties_config_and_pickling() -> None:
    net = sc.SRWNN.tuned()
    ctl = sc.Controller(
        sc.HybridConfig(network=net, observer={"wn": 40.0}, kb=20.0), dt=2e-3, force_limit=30.0
    )
    assert (ctl.kind, ctl.preset, ctl.dt, ctl.force_limit) == ("hybrid", "tuned", 2e-3, 30.0)
    assert ctl.overrides == {"kb": 20.0, "observer.wn": 40.0}
    assert ctl.nominal == sc.SliderCrank()
    cfg = ctl.config
    assert isinstance(cfg, sc.HybridConfig) and cfg.settings() == {"kb": 20.0}
    assert cfg.network is not None and cfg.network.to_bytes("f64") == net.to_bytes("f64")
    assert "Controller(HybridConfig(" in repr(ctl)
    # A controller rebuilt from its config steps identically.
    twin = sc.Controller(cfg, dt=2e-3, force_limit=30.0)
    q, ref = sc.Plant().q, sc.Sine()
    assert ctl.step(q, ref, 0.0).force == twin.step(q, ref, 0.0).force
    with pytest.raises(TypeError, match="Controller cannot be pickled"):
        pickle.dumps(ctl)
    assert sc.Controller("smc").network() is None
    step = ctl.step(q, ref, 2e-3)
    assert step.fault_name == "none" and step.fault == 0
    assert "ControllerStep(" in repr(step)


@pytest.mark.parametrize(
    ("kwargs", "exc", "name"),
    [
        ({"controller": "nope"}, ValueError, "controller"),
        ({"controller": 3}, TypeError, "controller"),
        ({"preset": "fast"}, ValueError, "preset"),
        ({"dt": -1.0}, ValueError, "dt"),
        ({"dt": math.nan}, ValueError, "dt"),
        ({"dt": True}, TypeError, "dt"),
        ({"dt": "1e-3"}, TypeError, "dt"),
        ({"force_limit": -1.0}, ValueError, "force_limit"),
        ({"nominal": "paper"}, TypeError, "nominal"),
        ({"controller": {"kind": "smc", "kb": -1.0}}, ValueError, "kb"),
        ({"controller": {"kind": "smc", "nope": 1.0}}, ValueError, "nope"),
    ],
)
def test_bad_construction_names_the_argument(
    kwargs: dict[str, Any], exc: type[Exception], name: str
) -> None:
    with pytest.raises(exc, match=name):
        sc.Controller(**kwargs)


def test_bad_steps_name_the_argument() -> None:
    ctl = sc.Controller("hybrid")
    q, ref = sc.Plant().q, sc.Sine()
    bad: list[tuple[Any, type[Exception], str]] = [
        (lambda: ctl.step(q[:3], ref, 0.0), ValueError, "measurement"),
        (lambda: ctl.step("q", ref, 0.0), TypeError, "measurement"),
        (lambda: ctl.step(None, ref, 0.0), TypeError, "measurement"),
        (lambda: ctl.step(q, ref), TypeError, "^t must be given"),
        (lambda: ctl.step(q, ref, math.inf), ValueError, "^t must be finite"),
        (lambda: ctl.step(q, "sine", 0.0), TypeError, "reference_sample"),
        (lambda: ctl.step(q, (0.3, 0.0), 0.0), ValueError, "reference_sample"),
        (lambda: ctl.step(q, (0.7, 0.0, 0.0), 0.0), ValueError, "reference_sample"),
        (lambda: ctl.step(q, (0.3, math.nan, 0.0), 0.0), ValueError, "reference_sample"),
        (lambda: ctl.step(q, sc.Sine(amplitude=0.5), 0.0), ValueError, "reference_sample"),
        (lambda: ctl.step(q, ref, 0.0, qd=[0.0] * 3), ValueError, "qd"),
        (lambda: ctl.step([math.nan] * 4, ref, 0.0), ValueError, "measurement"),
        (lambda: ctl.reset([0.0, math.nan, 0.0, 0.0]), ValueError, "q0"),
        (lambda: ctl.reset(q, qd0=[0.0, 0.0]), ValueError, "qd0"),
        (lambda: sc.Plant(dt=0.0), ValueError, "dt"),
        (lambda: sc.Plant(friction=-1.0), ValueError, "friction"),
        (lambda: sc.Plant(reference=sc.Sine(amplitude=0.5)), ValueError, "reference"),
        (lambda: sc.Plant(reference="sine"), TypeError, "reference"),
        (lambda: sc.Plant().step(math.nan), ValueError, "force"),
        (lambda: sc.Plant().step(0.0, math.inf), ValueError, "load_torque"),
    ]
    for call, exc, name in bad:
        with pytest.raises(exc, match=name):
            call()
    # Nothing was stepped by the failed calls; a faulty reading once started is the
    # observer's business, not an error.
    assert ctl.samples == 0
    ctl.step(q, ref, 0.0)
    s = ctl.step([math.nan, 0.0, 0.0, math.inf], ref, DT)
    assert math.isfinite(s.force) and s.fault != 0


def test_plant_steps_like_open_loop_from_rest() -> None:
    """The plant alone: equal to the runner's record of an open loop (a zero-gain controller is
    not needed: the closed-loop tests cover the runner's plant); here its clock and shapes."""
    p = sc.Plant(dt=0.01, theta0=1.0, omega0=0.0)
    for _ in range(5):
        p.step(1.0)
    assert p.samples == 5 and p.t == 5 * 0.01
    assert p.q.shape == (4,) and p.qd.shape == (4,)
    assert p.plant == sc.SliderCrank() and p.dt == 0.01
    assert "Plant(dt=0.01" in repr(p)


def test_as_iosys_closes_the_loop_in_python_control() -> None:
    ct = pytest.importorskip("control")
    mech = sc.SliderCrank()
    ref = sc.Sine(amplitude=0.1, omega=1.5)
    ctl = sc.Controller("hybrid", dt=DT)
    csys = ctl.as_iosys()
    assert csys.dt == DT and csys.ninputs == 7 and csys.noutputs == 1 and csys.nstates == 1
    psys = sc.sampled_plant(mech, DT)
    loop = ct.interconnect([csys, psys], inputs=["a_d", "da_d", "dda_d"], outputs=["a", "F1"])
    t_final = 1.0
    t = np.arange(round(t_final / DT) + 1) * DT
    r = ref.sample(t)
    theta0, omega0 = ref.initial_state(mech)
    resp = ct.input_output_response(loop, t, [r["a"], r["da"], r["dda"]], X0=[0.0, theta0, omega0])
    # One committed sample per time point.
    assert ctl.samples == len(t)
    a, force = resp.outputs
    e4 = r["a"] - a
    after = t >= 0.5
    # The tuned hybrid tracks within 10 um after the first 0.5 s (1.6 um measured); the
    # forces stay in the tuned limit.
    assert np.abs(e4[after]).max() < 1e-5, np.abs(e4[after]).max()
    assert np.abs(force).max() <= 40.0
    # The same scenario in the simulator: the two plant integrators (SciPy's DOP853 here, the
    # runner's Dormand-Prince there) differ by tolerance-sized errors only (1e-15 m and
    # 1e-9 N measured over 2 s), so the loops agree closely.
    res = sc.simulate("hybrid", t_final=t_final, reference=ref)
    np.testing.assert_allclose(e4[:-1], res.e4, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(force[:-1], res.force, rtol=0.0, atol=1e-6)
