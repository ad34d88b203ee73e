"""slidercrank: a slider-crank mechanism, its plant simulator and its controllers.

The closed-chain dynamics, the integrators and the controllers are written in Rust (the
``no_std`` crate ``slidercrank-control`` and the simulator ``slidercrank-sim``) and reached
through the extension module ``slidercrank._native``. Arrays are NumPy ``float64`` and
time-first; coordinates are the paper's q = (theta1, theta2, theta3, a); units are SI.

>>> import slidercrank as sc
>>> mech = sc.SliderCrank()
>>> q, dq = mech.kinematics(1.0)
>>> res = sc.open_loop([0.0] * 100, 1e-3, mech)
>>> res.q.shape
(101, 4)

Closed loop: ``sc.simulate("hybrid", preset="tuned")`` with a controller name or a config
object (``sc.SmcConfig(kb=300.0)``, ...), several runs in parallel with ``sc.simulate_many``
(on this machine or on any executor, a Dask cluster included), grids and Monte Carlo draws
with ``sc.sweep``, and the paper's numerical example with ``sc.reproduce(out_dir, preset)``
(``docs/python.md``).
"""

from slidercrank._native import (
    MultiSine,
    PointToPoint,
    SampledReference,
    Sine,
    SliderCrank,
    __version__,
)
from slidercrank.batch import BatchError, SweepResult, simulate_many, sweep
from slidercrank.controller import Controller, ControllerStep, Plant, sampled_plant
from slidercrank.design import DesignResult, design
from slidercrank.faults import SensorFault, random_bursts
from slidercrank.mechanism import OpenLoopResult, default_initial_state, open_loop
from slidercrank.network import SRWNN, teacher_data, train
from slidercrank.normalization import hybrid_normalization
from slidercrank.pil import PilResult, StepCost, Target, TargetError
from slidercrank.reproduce import Reproduction, reproduce
from slidercrank.simulate import (
    ComputedTorqueConfig,
    ComputedTorqueFullConfig,
    ControllerConfig,
    HybridConfig,
    PidConfig,
    Scenario,
    Setting,
    SimulationResult,
    SmcConfig,
    WnnConfig,
    observer_settings,
    run_settings,
    settings,
    simulate,
)
from slidercrank.tune import Criterion, TuneResult, tune

__all__ = [
    "SRWNN",
    "BatchError",
    "ComputedTorqueConfig",
    "ComputedTorqueFullConfig",
    "Controller",
    "ControllerConfig",
    "ControllerStep",
    "Criterion",
    "DesignResult",
    "HybridConfig",
    "MultiSine",
    "OpenLoopResult",
    "PidConfig",
    "PilResult",
    "Plant",
    "PointToPoint",
    "Reproduction",
    "SampledReference",
    "Scenario",
    "SensorFault",
    "Setting",
    "SimulationResult",
    "Sine",
    "SliderCrank",
    "SmcConfig",
    "StepCost",
    "SweepResult",
    "Target",
    "TargetError",
    "TuneResult",
    "WnnConfig",
    "__version__",
    "default_initial_state",
    "design",
    "hybrid_normalization",
    "observer_settings",
    "open_loop",
    "random_bursts",
    "reproduce",
    "run_settings",
    "sampled_plant",
    "settings",
    "simulate",
    "simulate_many",
    "sweep",
    "teacher_data",
    "train",
    "tune",
]
