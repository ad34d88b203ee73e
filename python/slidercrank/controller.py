"""A controller you can step: the observer + controller of :func:`~slidercrank.simulate`,
one sample at a time, in a loop of your own or in python-control.

>>> import slidercrank as sc
>>> ref = sc.Sine(amplitude=0.1, omega=1.5)
>>> ctl = sc.Controller("hybrid", dt=1e-3)
>>> plant = sc.Plant(dt=1e-3, reference=ref)
>>> for k in range(2000):
...     s = ctl.step(plant.q, ref, k * ctl.dt)
...     plant.step(s.force)
>>> res = sc.simulate("hybrid", t_final=2.0, reference=ref)
>>> bool(s.force == res.force[-1])
True

:class:`Controller` wraps the very composition ``simulate`` runs (the Rust runner's
``ObservedController`` of the preset, built by the same preset layer; no copy of it here), and
:class:`~slidercrank.Plant` the runner's plant stepped by the runner's own functions, so a
loop of the two reproduces ``simulate`` bit for bit (the record's ``force``, ``u_smc``,
``q_hat``, ... compare with ``==``). Its state lives in the native object: stepping it changes
it, ``ctl.reset()`` starts it again as built.
"""

from __future__ import annotations

import math
from typing import Any, Self

import numpy as np
from numpy.typing import NDArray

from slidercrank import _native
from slidercrank._native import ControllerStep, Plant, SliderCrank
from slidercrank.interop import _control
from slidercrank.network import SRWNN
from slidercrank.simulate import _CONFIG_TYPES, PRESETS, ControllerConfig, ControllerLike, _spec

__all__ = [
    "CONTROLLER_INPUTS",
    "CONTROLLER_OUTPUTS",
    "CONTROLLER_STATES",
    "Controller",
    "ControllerStep",
    "Plant",
    "sampled_plant",
]

#: Signal names of a controller as an I/O system: the 4 measured positions (rad, rad, rad,
#: m) and the slider reference's position, velocity and acceleration (m, m/s, m/s^2).
CONTROLLER_INPUTS = ("theta1", "theta2", "theta3", "a", "a_d", "da_d", "dda_d")
#: Its output: the force on the slider, N.
CONTROLLER_OUTPUTS = ("F1",)
#: Its one state as python-control sees it: the force commanded at the last sample, N (the
#: rest of its state, observer and network, lives in the object).
CONTROLLER_STATES = ("F1_last",)
#: Signal names of :func:`sampled_plant`'s outputs (the paper's positions).
SAMPLED_PLANT_OUTPUTS = ("theta1", "theta2", "theta3", "a")


def _number(name: str, v: Any) -> None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float, np.floating))):
        raise TypeError(f"{name} must be a number or None, got {v!r}")


class Controller(_native.Controller):
    """The observer and controller of a closed loop, stepped one sample at a time.

    ``Controller(controller="hybrid", dt=None, *, preset=None, nominal=None,
    force_limit=None)`` takes the controller as :func:`~slidercrank.simulate` does (a name, a
    :class:`~slidercrank.ControllerConfig` such as ``sc.SmcConfig(kb=300.0)`` or
    ``sc.HybridConfig(network=net)``, or a dict; the same preset rule), the sample time
    ``dt=`` (s; default ``simulate``'s), the nominal model the controller and its observer are
    built on (default the paper's) and the actuator limit (``None``: the preset's own, 40 N
    for the tuned presets; ``math.inf``: none). Every argument is checked as ``simulate``
    checks it; a bad one is a ``ValueError``/``TypeError`` naming it.

    ``step(measurement, reference_sample, t=None, *, qd=None, commit=True)`` runs one sample
    and returns a :class:`~slidercrank.ControllerStep` (``force``, ``u_smc``, ``u_nn``,
    ``e4``, ``s4``, ``weight_norm``, ``saturated``, ``fault`` as the record's code and
    ``fault_name``, the observer's ``q_hat``, ``qd_hat``):

    - ``measurement``: the 4 measured positions q = (theta1, theta2, theta3, a), rad and m, a
      sequence or array (NaN or infinite readings of a faulty sensor are allowed: the
      observer rejects or holds them and ``fault`` says so; the first sample after a reset
      must be finite, the observer starts there);
    - ``reference_sample``: either a reference (``sc.Sine``, ``sc.PointToPoint``,
      ``sc.MultiSine``, ``sc.SampledReference``) and ``t`` the sample time (s): it is sampled
      on the nominal model exactly as ``simulate`` samples it, crank reference included; or
      a triple ``(a_d, da_d, dda_d)`` of the slider reference (m, m/s, m/s^2) at this
      sample, whose crank reference is taken on the upper branch of the nominal mechanism
      (right for every reference strictly inside the stroke; ``t`` defaults to
      ``samples * dt``);
    - ``qd``: velocities given to the controller instead of the observer's (the ablation
      ``simulate(true_velocity=True)``; the observer still runs);
    - ``commit=False``: a copy of the controller runs the sample and this one is left as it
      was (what :meth:`as_iosys` does when python-control asks for an output).

    The force is the one ``simulate`` records (clipped to ``ctl.force_limit`` when one is given,
    as the runner does). ``reset(q0=None, qd0=None)`` restarts the controller as it was
    built (the hybrid's adapted network is dropped) at ``t = 0``; with ``q0`` the observer
    starts there, else at the next measurement, with the velocity estimate ``qd0`` (default
    zeros). ``ctl.network()`` gives the hybrid's SRWNN as adapted so far. A controller cannot be
    pickled (``TypeError``): its state lives in Rust; pickle :attr:`config` instead.

    Examples
    --------
    A loop of your own, with the plant the simulator integrates, reproduces ``simulate``:

    >>> import slidercrank as sc
    >>> ctl = sc.Controller(sc.SmcConfig(), dt=1e-3)
    >>> plant = sc.Plant(dt=1e-3)
    >>> ref = sc.Sine()
    >>> forces = []
    >>> for k in range(1000):
    ...     s = ctl.step(plant.q, ref, k * 1e-3)
    ...     plant.step(s.force)
    ...     forces.append(s.force)
    >>> bool((sc.simulate("smc", t_final=1.0).force == forces).all())
    True
    >>> s.fault_name, ctl.samples
    ('none', 1000)
    """

    _overrides: dict[str, float | bool | str]
    _network_blob: bytes | None

    def __new__(
        cls,
        controller: ControllerLike = "hybrid",
        dt: float | None = None,
        *,
        preset: str | None = None,
        nominal: SliderCrank | None = None,
        force_limit: float | None = None,
    ) -> Self:
        kind, p, overrides, network = _spec(controller, preset)
        if p not in PRESETS:
            raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {p!r}")
        _number("dt", dt)
        _number("force_limit", force_limit)
        if nominal is not None and not isinstance(nominal, SliderCrank):
            raise TypeError(f"nominal must be a SliderCrank or None, got {type(nominal).__name__}")
        self = super().__new__(cls, kind, p, overrides, network, dt, nominal, force_limit)
        self._overrides = dict(overrides)
        self._network_blob = network
        return self

    @property
    def config(self) -> ControllerConfig:
        """The controller's configuration (kind, preset, settings, network) as a
        :class:`~slidercrank.ControllerConfig`."""
        own: dict[str, Any] = {}
        obs: dict[str, Any] = {}
        for k, v in self._overrides.items():
            if k.startswith("observer."):
                obs[k[len("observer.") :]] = v
            else:
                own[k] = v
        if self._network_blob is not None:
            own["network"] = SRWNN.from_bytes(self._network_blob)
        return _CONFIG_TYPES[self.kind](preset=self.preset, observer=obs, **own)

    def __repr__(self) -> str:
        return f"Controller({self.config!r}, dt={self.dt!r}, samples={self.samples})"

    def as_iosys(self, name: str | None = None) -> Any:
        """This controller as a discrete-time python-control ``NonlinearIOSystem``.

        Sample time ``ctl.dt``; inputs :data:`CONTROLLER_INPUTS` (the 4 measured
        positions ``theta1``, ``theta2``, ``theta3``, ``a`` and the slider reference
        ``a_d``, ``da_d``, ``dda_d``, whose crank reference is taken on the upper branch of
        the nominal mechanism: use a reference strictly inside the stroke); output ``F1``
        (N), computed from the inputs of the same sample, as in ``simulate`` (no delay).

        The system is stateful, and the state is this object's: python-control sees one
        state, ``F1_last`` (the force of the last sample, start it at 0), while the observer
        and the network live in the controller. Its output function runs the sample on a
        copy (``step(..., commit=False)``: ``interconnect`` evaluates outputs several times
        per sample to settle its signals) and its update function commits it, which
        ``input_output_response`` does once per sample; so one simulation steps the
        controller once per sample. Call ``ctl.reset()`` before running another simulation
        with it; two systems made from one controller share its state.

        The plant ``mech.as_iosys()`` is continuous: close the loop with a sampled version
        of it, :func:`sampled_plant` (the force held over each sample, outputs the 4
        positions), by name::

            loop = ct.interconnect([ctl.as_iosys(), sc.sampled_plant(mech, ctl.dt)],
                                   inputs=["a_d", "da_d", "dda_d"], outputs=["a", "F1"])

        ``name`` defaults to ``"controller"``. ImportError without python-control.
        """
        if name is not None and not isinstance(name, str):
            raise TypeError(f"name must be a string or None, got {type(name).__name__}")
        ct = _control()
        dt = self.dt
        # The last output asked for: python-control asks again with the same inputs while its
        # signals settle, and a copy's step is then not needed.
        last: list[Any] = [None, None]

        def outfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
            key = (float(t), self.samples, np.asarray(u, dtype=float).tobytes())
            if last[0] != key:
                last[0] = key
                last[1] = self.step(u[:4], u[4:7], float(t), commit=False).force
            return np.array([last[1]])

        def updfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
            last[0] = None
            s = self.step(u[:4], u[4:7], float(t))
            return np.array([s.force])

        return ct.nlsys(
            updfcn,
            outfcn,
            inputs=list(CONTROLLER_INPUTS),
            outputs=list(CONTROLLER_OUTPUTS),
            states=list(CONTROLLER_STATES),
            dt=dt,
            name=name or "controller",
        )


def sampled_plant(
    mech: SliderCrank,
    dt: float,
    name: str | None = None,
    *,
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> Any:
    """The continuous plant ``mech.as_iosys()`` sampled at ``dt`` (s): a discrete-time
    python-control ``NonlinearIOSystem`` whose update integrates the plant's own right-hand
    side over one sample with the force held (SciPy's ``solve_ivp``, ``DOP853``, tolerances
    ``rtol``, ``atol``), the zero-order hold a sampled controller sees.

    Input ``F1`` (N); states ``theta1``, ``omega`` (rad, rad/s), as ``mech.as_iosys()``;
    outputs :data:`SAMPLED_PLANT_OUTPUTS`, the 4 positions q = (theta1, theta2, theta3, a) a
    controller measures (from the plant's kinematics). ``name`` defaults to
    ``"slidercrank"``.
    """
    from scipy.integrate import solve_ivp  # type: ignore[import-untyped]

    if not isinstance(mech, SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)):
        raise TypeError(f"dt must be a number, got {dt!r}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    if name is not None and not isinstance(name, str):
        raise TypeError(f"name must be a string or None, got {type(name).__name__}")
    ct = _control()
    cont = mech.as_iosys()

    def updfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
        f = np.asarray(u, dtype=float)

        def rhs(s: float, y: NDArray[np.float64]) -> Any:
            return cont.dynamics(s, y, f)

        sol = solve_ivp(rhs, (t, t + dt), np.asarray(x, dtype=float), method="DOP853",
                        rtol=rtol, atol=atol)  # fmt: skip
        return sol.y[:, -1]

    def outfcn(t: float, x: NDArray[np.float64], u: NDArray[np.float64], params: Any) -> Any:
        q, _ = mech.kinematics(float(x[0]))
        return np.asarray(q)

    return ct.nlsys(
        updfcn,
        outfcn,
        inputs=["F1"],
        outputs=list(SAMPLED_PLANT_OUTPUTS),
        states=["theta1", "omega"],
        dt=dt,
        name=name or "slidercrank",
    )
