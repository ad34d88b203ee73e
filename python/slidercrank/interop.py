"""python-control interop: the plant as an I/O system, a closed-loop record as a time response.

Needs the optional package ``control`` (``pip install slidercrank[control]``); it is imported
only when one of these functions is called.

>>> import slidercrank as sc
>>> plant = sc.SliderCrank().as_iosys(name="crank")      # doctest: +SKIP
>>> plant.input_labels, plant.output_labels, plant.state_labels  # doctest: +SKIP
(['F1'], ['a', 'da', 'theta1'], ['theta1', 'omega'])
>>> sc.simulate("smc", t_final=1.0).to_time_response().plot()  # doctest: +SKIP

The I/O system integrates the same reduced equation as :func:`slidercrank.open_loop` (one
state less than the paper's 4 coordinates and 3 constraints: the crank angle and speed),

    J(theta1) theta1'' + 1/2 J'(theta1) theta1'^2 + V'(theta1) = F1 a'(theta1) + tau,
    tau = load_torque - friction theta1',

each right-hand side evaluated by the Rust model (``SliderCrank.reduced_acceleration``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from slidercrank._native import SliderCrank
    from slidercrank.simulate import SimulationResult

__all__ = ["PLANT_INPUTS", "PLANT_OUTPUTS", "PLANT_STATES", "as_iosys", "time_response"]

#: Signal names of the plant as an I/O system (units: N; m, m/s, rad; rad, rad/s).
PLANT_INPUTS = ("F1",)
PLANT_OUTPUTS = ("a", "da", "theta1")
PLANT_STATES = ("theta1", "omega")

#: Signals of a closed-loop record as a time response, with their units.
RESPONSE_INPUTS = (("a_d", "m"), ("da_d", "m/s"))
RESPONSE_OUTPUTS = (
    ("a", "m"),
    ("da", "m/s"),
    ("theta1", "rad"),
    ("F1", "N"),
    ("e4", "m"),
    ("a_hat", "m"),
    ("u_smc", "N"),
    ("u_nn", "N"),
)
RESPONSE_STATES = (("theta1", "rad"), ("omega", "rad/s"))


def _control() -> Any:
    try:
        import control
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "this needs python-control: pip install 'slidercrank[control]' (or control)"
        ) from e
    return control


def as_iosys(mech: SliderCrank, name: str | None = None) -> Any:
    """The plant ``mech`` as a ``control.NonlinearIOSystem``.

    Input ``F1`` (slider force, N); states ``theta1`` (crank angle, rad) and ``omega`` (crank
    speed, rad/s); outputs ``a`` (slider displacement, m), ``da`` (slider velocity, m/s) and
    ``theta1``. Parameters (python-control's ``params``): ``friction`` (viscous, on the
    crank, N m s/rad) and ``load_torque`` (N m on the crank), both 0 by default.
    ``name`` defaults to ``"slidercrank"``.

    Start it where :func:`slidercrank.open_loop` starts by default with
    ``X0=sc.default_initial_state(mech)``.
    """
    from slidercrank._native import SliderCrank

    if not isinstance(mech, SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    if name is not None and not isinstance(name, str):
        raise TypeError(f"name must be a string or None, got {type(name).__name__}")
    ct = _control()

    def updfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
        theta, omega = float(x[0]), float(x[1])
        p = params or {}
        tau = float(p.get("load_torque", 0.0)) - float(p.get("friction", 0.0)) * omega
        return np.array([omega, mech.reduced_acceleration(theta, omega, float(u[0]), tau)])

    def outfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
        r = mech.reduced(float(x[0]))
        return np.array([r["a"], r["da"] * float(x[1]), float(x[0])])

    return ct.nlsys(
        updfcn,
        outfcn,
        inputs=list(PLANT_INPUTS),
        outputs=list(PLANT_OUTPUTS),
        states=list(PLANT_STATES),
        name=name or "slidercrank",
        params={"friction": 0.0, "load_torque": 0.0},
    )


def time_response(res: SimulationResult) -> Any:
    """A closed-loop record as a ``control.TimeResponseData`` with named signals.

    Inputs: the reference ``a_d``, ``da_d``; outputs ``a``, ``da``, ``theta1``, the applied
    force ``F1``, the error ``e4 = a_d - a``, the observer's ``a_hat`` and the force's parts
    ``u_smc``, ``u_nn``; states ``theta1``, ``omega`` (the true plant's). Units: SI, as in
    :class:`~slidercrank.SimulationResult`. ``response.plot()`` and python-control's
    analysis apply; ``response.to_pandas()`` gives a table.
    """
    ct = _control()
    q, qd = res.q, res.qd
    series = {
        "a_d": res.reference[:, 0],
        "da_d": res.reference[:, 1],
        "a": q[:, 3],
        "da": qd[:, 3],
        "theta1": q[:, 0],
        "F1": res.force,
        "e4": res.e4,
        "a_hat": res.q_hat[:, 3],
        "u_smc": res.u_smc,
        "u_nn": res.u_nn,
        "omega": qd[:, 0],
    }

    def rows(names: tuple[tuple[str, str], ...]) -> NDArray[np.float64]:
        return np.vstack([np.asarray(series[n], dtype=float) for n, _ in names])

    title = f"{res.controller} ({res.preset})" + (f": {res.label}" if res.label else "")
    return ct.TimeResponseData(
        np.asarray(res.t, dtype=float),
        rows(RESPONSE_OUTPUTS),
        states=rows(RESPONSE_STATES),
        inputs=rows(RESPONSE_INPUTS),
        output_labels=[n for n, _ in RESPONSE_OUTPUTS],
        state_labels=[n for n, _ in RESPONSE_STATES],
        input_labels=[n for n, _ in RESPONSE_INPUTS],
        title=title,
        sysname=res.controller,
    )
