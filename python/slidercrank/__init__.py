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
"""

from slidercrank._native import SliderCrank, __version__
from slidercrank.mechanism import OpenLoopResult, default_initial_state, open_loop
from slidercrank.network import SRWNN, train
from slidercrank.simulate import SimulationResult, simulate

__all__ = [
    "SRWNN",
    "OpenLoopResult",
    "SimulationResult",
    "SliderCrank",
    "__version__",
    "default_initial_state",
    "open_loop",
    "simulate",
    "train",
]
