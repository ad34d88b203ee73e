"""Processor in the loop from Python (slidercrank.pil, docs/pil.md): the firmware's pil binary
under QEMU controls the simulated plant, its forces equal the host's f32 run bit for bit,
its step costs agree with firmware/step_count.sh's, a changed configuration is refused at the
handshake, and the serial-port path (pyserial on QEMU's pty) runs the same loop.

The QEMU tests need qemu-system-arm and the firmware's pil binary: `make firmware` (run by
`make test` before the Python checks) installs the one and builds the other; without them
they skip, saying so. Time: about 1,300 samples through QEMU (20-80 ms each on this project's
2-core machine, depending on its load).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import pil

ELF = pil.default_elf()
needs_qemu = pytest.mark.skipif(
    shutil.which(pil.QEMU) is None or ELF is None,
    reason="needs qemu-system-arm and the firmware's pil binary: `make firmware` installs QEMU "
    "and builds firmware/target/thumbv7em-none-eabihf/checked/pil (`make test` runs it first)",
)
BUDGET = Path(__file__).resolve().parents[1] / "firmware/target/budget-thumbv7em-none-eabihf.txt"

# What the simulator offers around the controller: noise, disturbances, a sensor fault, a
# computation delay, a reference of its own.
SCENARIO: dict[str, Any] = {
    "t_final": 1.0,
    "noise_std": [1e-5, 1e-5, 1e-5, 1e-6],
    "seed": 7,
    "load_torque": 0.05,
    "disturbance_force": 0.5,
    "delay": 1,
    "reference": sc.Sine(amplitude=0.25, omega=2.0),
    "sensor_faults": [sc.SensorFault("spike", start=0.4, duration=0.003, value=2e-3)],
}


def bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)


@pytest.fixture(scope="module")
def qemu_run() -> sc.PilResult:
    res = sc.simulate("hybrid", target=sc.Target.qemu(), **SCENARIO)
    assert isinstance(res, sc.PilResult)
    return res


@pytest.fixture(scope="module")
def host_run() -> sc.PilResult:
    return sc.simulate("hybrid", target=sc.Target.host(), **SCENARIO)


@needs_qemu
def test_qemu_forces_equal_the_host_f32_run_bit_for_bit(
    qemu_run: sc.PilResult, host_run: sc.PilResult
) -> None:
    assert qemu_run.completed, qemu_run.message
    assert len(qemu_run.t) == 1000
    np.testing.assert_array_equal(bits(qemu_run.force), bits(host_run.force))
    np.testing.assert_array_equal(bits(qemu_run.q), bits(host_run.q))
    # The loop did something: the force moved and the fault was seen by the target's gates.
    assert np.ptp(qemu_run.force) > 1.0
    assert qemu_run.sensor_fault.any()
    # With delay=1 the first applied force is the actuator's 0 N.
    assert qemu_run.force[0] == 0.0
    # The target does not report its estimates.
    assert np.isnan(qemu_run.q_hat).all()


@needs_qemu
def test_step_cost_agrees_with_step_count(qemu_run: sc.PilResult) -> None:
    cost = qemu_run.step_cost
    assert cost is not None
    assert cost.unit == "instructions" and cost.per_tick == pil.QEMU_INSTRUCTIONS_PER_TICK
    assert cost.ticks.shape == (1000,)
    assert (cost.ticks > 0).all()
    if not BUDGET.is_file():
        pytest.skip(f"{BUDGET} is written by `make firmware` (step_count.sh)")
    rows = {
        ln.split()[1]: ln.split()
        for ln in BUDGET.read_text().splitlines()
        if ln.startswith("step ")
    }
    lo, hi = int(rows["f32-hybrid-5x8"][3]), int(rows["f32-hybrid-5x8"][4])
    worst = int(rows["f32-hybrid-5x8-projecting"][4])
    # step_count.sh counts every instruction of a step on the firmware's own stand-in loop
    # (lo..hi, and `worst` for the step whose projection acts, the dearest branch); the PIL
    # counts 40-instruction ticks of the same step on another trajectory (noise, a delay, a
    # fault), whose branches (dead zone, gates) are taken at other rates: the median in the
    # same range to within 5%, no step above the dearest branch.
    tick = pil.QEMU_INSTRUCTIONS_PER_TICK
    assert 0.95 * lo <= cost.median <= 1.05 * hi, (str(cost), lo, hi)
    assert cost.max <= worst + tick, (str(cost), worst)


@needs_qemu
def test_plot_step_cost_is_labelled(qemu_run: sc.PilResult) -> None:
    import matplotlib.pyplot as plt

    ax = qemu_run.plot_step_cost()
    assert "instructions" in ax.get_xlabel()
    assert ax.get_ylabel() == "samples"
    assert len(ax.get_legend().get_texts()) == 3
    plt.close(ax.figure)


@needs_qemu
def test_a_changed_configuration_is_refused_at_the_handshake() -> None:
    kb = next(s.tuned for s in sc.settings("hybrid") if s.name == "kb")
    assert kb is not None
    with pytest.raises(sc.TargetError, match="configuration hash differs"):
        sc.simulate(sc.HybridConfig(kb=kb + 1.0), t_final=0.1, target=sc.Target.qemu())
    with pytest.raises(sc.TargetError, match="configuration hash differs"):
        sc.simulate("hybrid", force_limit=30.0, t_final=0.1, target=sc.Target.qemu())
    # The tuned values given explicitly are the firmware's configuration.
    res = sc.simulate(
        sc.HybridConfig(kb=kb), force_limit=40.0, t_final=0.01, target=sc.Target.qemu()
    )
    assert res.completed


@needs_qemu
def test_serial_port_path_through_qemu_pty() -> None:
    run: dict[str, Any] = {"t_final": 0.2, "delay": 1, "noise_std": 1e-5, "seed": 3}
    with pil.qemu_serial() as target:
        assert target.kind == "serial" and target.port is not None
        res = sc.simulate("hybrid", target=target, **run)
        # The port stays usable for a second run (a new handshake and reset).
        again = sc.simulate("hybrid", target=target, **run)
    host = sc.simulate("hybrid", target=sc.Target.host(), **run)
    assert res.completed and len(res.t) == 200
    np.testing.assert_array_equal(bits(res.force), bits(host.force))
    np.testing.assert_array_equal(bits(again.force), bits(host.force))
    assert res.step_cost is not None and (res.step_cost.ticks > 0).all()


def test_simulate_many_on_a_target_is_a_monte_carlo() -> None:
    runs = sc.simulate_many(
        [{"t_final": 0.3, "noise_std": 1e-5, "seed": s} for s in range(3)],
        target=sc.Target.host(),
    )
    assert all(isinstance(r, sc.PilResult) and r.completed for r in runs)
    one = sc.simulate(t_final=0.3, noise_std=1e-5, seed=1, target=sc.Target.host())
    np.testing.assert_array_equal(bits(runs[1].force), bits(one.force))
    assert not np.array_equal(runs[0].force, runs[1].force)
    with pytest.raises(ValueError, match="threads"):
        sc.simulate_many([{"t_final": 0.1}], target=sc.Target.host(), threads=2)


def test_host_target_is_the_f32_controller_not_the_f64_one() -> None:
    f32 = sc.simulate(t_final=0.5, target=sc.Target.host())
    f64 = sc.simulate(t_final=0.5)
    assert f32.completed
    # Same controller, other precision: close, not equal.
    assert not np.array_equal(f32.force, f64.force)
    assert np.max(np.abs(f32.e4 - f64.e4)) < 1e-3


def test_bad_targets_are_clear_errors() -> None:
    with pytest.raises(TypeError, match="target must be an sc.Target"):
        sc.simulate(t_final=0.1, target="qemu")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="controller must be the firmware's"):
        sc.simulate("smc", t_final=0.1, target=sc.Target.host())
    with pytest.raises(ValueError, match="true_velocity"):
        sc.simulate(t_final=0.1, true_velocity=True, target=sc.Target.host())
    with pytest.raises(TypeError, match="baudrate"):
        sc.Target.serial("/dev/ttyACM0", baudrate=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="baudrate"):
        sc.Target.serial("/dev/ttyACM0", baudrate=0)
    with pytest.raises(FileNotFoundError, match="make firmware|qemu-system-arm"):
        sc.Target.qemu(elf="/nonexistent/pil")
    with pytest.raises(TypeError, match="unexpected keyword argument 'target'"):
        sc.simulate_many([{"t_final": 0.1, "target": sc.Target.host()}])
