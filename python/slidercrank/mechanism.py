"""The mechanism and the open-loop plant: ``SliderCrank``, ``open_loop`` and its result.

The numerical work is done in Rust (``slidercrank._native``); this module adds the result
object with named, time-first arrays (``res.q[:, 3]`` is the slider displacement over time)
and a ``plot`` method, in the style of python-control's ``TimeResponseData``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slidercrank import _native
from slidercrank._native import SliderCrank

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

__all__ = ["OpenLoopResult", "SliderCrank", "default_initial_state", "open_loop"]

FloatArray = NDArray[np.float64]

#: Names and units of the four paper coordinates q = (theta1, theta2, theta3, a).
COORDINATES: tuple[tuple[str, str], ...] = (
    ("theta1", "rad"),
    ("theta2", "rad"),
    ("theta3", "rad"),
    ("a", "m"),
)


@dataclass(frozen=True, repr=False)
class OpenLoopResult:
    """The record of an open-loop run of the plant.

    Arrays are time-first: ``t`` has shape (N+1,), ``q`` and ``qd`` (N+1, 4) in the paper's
    coordinates (theta1, theta2, theta3, a), ``force`` (N,) with ``force[k]`` held on
    ``[t[k], t[k+1])``. ``energy`` is the total energy, ``work`` the work of the force and
    ``work_other`` that of friction and load torque since the start, all (N+1,), in J; the
    energy balance ``energy - energy[0] == work + work_other`` holds up to the integration error.
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    force: FloatArray
    energy: FloatArray
    work: FloatArray
    work_other: FloatArray
    mech: SliderCrank
    dt: float
    stats: dict[str, int] = field(default_factory=dict)
    success: bool = True
    message: str = "integration finished"

    @property
    def theta(self) -> FloatArray:
        """Crank angle theta1 over time, rad (N+1,)."""
        return self.q[:, 0]

    @property
    def omega(self) -> FloatArray:
        """Crank speed d(theta1)/dt over time, rad/s (N+1,)."""
        return self.qd[:, 0]

    @property
    def a(self) -> FloatArray:
        """Slider displacement over time, m (N+1,)."""
        return self.q[:, 3]

    @property
    def slider_velocity(self) -> FloatArray:
        """Slider velocity over time, m/s (N+1,)."""
        return self.qd[:, 3]

    @property
    def energy_residual(self) -> FloatArray:
        """``energy - energy[0] - work - work_other`` (J): the integration error of the balance."""
        out: FloatArray = self.energy - self.energy[0] - self.work - self.work_other
        return out

    def __repr__(self) -> str:
        n = self.force.shape[0]
        return (
            f"OpenLoopResult(samples={n}, dt={self.dt!r}, t_final={float(self.t[-1])!r}, "
            f"success={self.success!r}, stats={self.stats!r})"
        )

    def to_dict(self) -> dict[str, Any]:
        """The arrays by name (``q_theta1`` ... ``qd_a`` for the columns), e.g. for pandas."""
        out: dict[str, Any] = {"t": self.t}
        for i, (name, _unit) in enumerate(COORDINATES):
            out[f"q_{name}"] = self.q[:, i]
            out[f"qd_{name}"] = self.qd[:, i]
        # The force is held over each interval: repeat the last value at t[-1] for a table.
        out["force"] = np.append(self.force, self.force[-1])
        out["energy"] = self.energy
        out["work"] = self.work
        out["work_other"] = self.work_other
        return out

    def plot(self, ax: Axes | Sequence[Axes] | None = None) -> list[Line2D]:
        """Plots the slider displacement, the crank angle and the force against time.

        ``ax``: ``None`` (a new figure with three stacked axes), a sequence of three axes, or a
        single axes (then only the slider displacement is drawn). Returns the line handles.
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _fig, axes_arr = plt.subplots(3, 1, sharex=True, figsize=(7.0, 7.0))
            axes: list[Axes] = list(axes_arr)
        elif hasattr(ax, "plot"):
            axes = [ax]  # type: ignore[list-item]
        else:
            axes = list(np.ravel(np.asarray(ax, dtype=object)))
            if len(axes) not in (1, 3):
                raise ValueError(f"ax must be one axes or three, got {len(axes)}")
        lines: list[Line2D] = []
        lines += axes[0].plot(self.t, self.a, label="a (slider)")
        axes[0].set_ylabel("slider displacement a [m]")
        if len(axes) == 3:
            lines += axes[1].plot(self.t, self.theta, label="theta1 (crank)")
            axes[1].set_ylabel("crank angle theta1 [rad]")
            lines += axes[2].step(self.t[:-1], self.force, where="post", label="F1")
            axes[2].set_ylabel("slider force F1 [N]")
        for a in axes:
            a.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time t [s]")
        return lines


def default_initial_state(mech: SliderCrank | None = None) -> tuple[float, float]:
    """The reference-consistent initial state ``(theta0, omega0)`` of the spec.

    a(0) = 0.3 m with theta1 in (0, pi) and da/dt(0) = 0.3 * 2.5133 m/s (the crank turns
    clockwise, so omega0 < 0).
    """
    return _native.default_initial_state(mech)


def open_loop(
    force: ArrayLike,
    dt: float,
    mech: SliderCrank | None = None,
    theta0: float | None = None,
    omega0: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    *,
    friction: float = 0.0,
    load_torque: ArrayLike | None = None,
    max_steps: int = 100_000,
    coulomb: float = 0.0,
    coulomb_band: float | None = None,
    disturbance_force: ArrayLike | None = None,
) -> OpenLoopResult:
    """Runs the plant open loop: ``force[k]`` (N) on the slider, held for ``dt`` (s) each.

    The plant integrates the exact reduced equation in the crank angle with adaptive
    Dormand-Prince 5(4) (``rtol``, ``atol``) between the samples; q and qd come from the
    closed-chain kinematics, so the constraints hold at every sample.

    ``mech``: the mechanism (default ``SliderCrank()``). ``theta0`` (rad) and ``omega0``
    (rad/s) default to :func:`default_initial_state`, each on its own: with only ``theta0``
    given, the speed is still the default one (that of the reference at its default angle).
    ``friction`` is viscous friction on the crank (N m s/rad, >= 0), ``coulomb`` Coulomb
    friction on the crank (N m, >= 0, smoothed over ``coulomb_band`` rad/s as in
    :func:`slidercrank.simulate`), ``load_torque`` a crank torque (N m) and
    ``disturbance_force`` a slider force (N), each a number or one value per force, held like
    it; ``max_steps`` the integration steps allowed per sample. The same sample cap as the
    closed loop applies (``MemoryError`` when the record cannot be allocated).

    Raises ValueError naming the argument for bad shapes or values (``force`` must be 1-D,
    non-empty and finite; ``dt`` > 0; ...) and RuntimeError if the integrator fails.
    """
    raw = _native.open_loop(
        force,
        dt,
        mech,
        theta0,
        omega0,
        rtol,
        atol,
        friction=friction,
        load_torque=load_torque,
        max_steps=max_steps,
        coulomb=coulomb,
        coulomb_band=coulomb_band,
        disturbance_force=disturbance_force,
    )
    return OpenLoopResult(
        t=raw["t"],
        q=raw["q"],
        qd=raw["qd"],
        force=raw["force"],
        energy=raw["energy"],
        work=raw["work"],
        work_other=raw["work_other"],
        mech=mech if mech is not None else SliderCrank(),
        dt=float(dt),
        stats={k: int(raw[k]) for k in ("accepted", "rejected", "rhs_evals")},
    )
