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
    """The record of an open-loop run of the plant, as returned by :func:`open_loop`.

    Arrays are time-first. A failed integration raises instead of returning a result, so
    every ``OpenLoopResult`` holds a complete run.

    Parameters
    ----------
    t : ndarray, shape (N+1,)
        Sample times, s.
    q, qd : ndarray, shape (N+1, 4)
        Positions (theta1, theta2, theta3 in rad, a in m) and velocities (rad/s, m/s).
    force : ndarray, shape (N,)
        Slider force F1, N; ``force[k]`` is held on ``[t[k], t[k+1])``.
    energy, work, work_other : ndarray, shape (N+1,)
        Total energy, work of the force, and work of friction and load torque since the
        start, J. ``energy - energy[0] == work + work_other`` up to the integration error.
    mech : SliderCrank
        The mechanism that was simulated.
    dt : float
        Sample time, s.
    stats : dict of str to int
        Integrator counts: ``accepted``, ``rejected`` steps and ``rhs_evals``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> res = sc.open_loop([0.0] * 10, 1e-3)
    >>> res.q.shape, res.force.shape
    ((11, 4), (10,))
    >>> bool(abs(res.energy_residual).max() < 1e-9)
    True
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
            f"stats={self.stats!r})"
        )

    def to_dict(self) -> dict[str, Any]:
        """The arrays by name, one column each, for a table (pandas, CSV).

        Returns
        -------
        dict of str to ndarray
            ``t``, ``q_theta1`` ... ``q_a`` and ``qd_theta1`` ... ``qd_a`` (rad, m, rad/s,
            m/s), ``force`` (N; the last value repeated at ``t[-1]`` so that every column
            has N+1 rows), ``energy``, ``work`` and ``work_other`` (J).

        Examples
        --------
        >>> import slidercrank as sc
        >>> cols = sc.open_loop([1.0] * 5, 1e-3).to_dict()
        >>> sorted(cols)[:3], len(cols["force"])
        (['energy', 'force', 'q_a'], 6)
        """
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

        Parameters
        ----------
        ax : matplotlib Axes, sequence of three Axes, or None
            ``None``: a new figure with three stacked axes; three axes: displacement (m),
            crank angle (rad) and force (N), top to bottom; one axes: only the slider
            displacement.

        Returns
        -------
        list of matplotlib Line2D
            The line handles.

        Raises
        ------
        ValueError
            If ``ax`` is a sequence of neither one nor three axes.

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import slidercrank as sc
        >>> lines = sc.open_loop([1.0] * 5, 1e-3).plot()
        >>> len(lines)
        3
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

    The state in which the slider is on the paper's reference at t = 0: a(0) = 0.3 m with
    theta1 in (0, pi) and da/dt(0) = 0.3 * 2.5133 m/s (the crank turns clockwise, so
    omega0 < 0).

    Parameters
    ----------
    mech : SliderCrank, optional
        The mechanism (default ``SliderCrank()``, the paper's).

    Returns
    -------
    tuple of float
        ``(theta0, omega0)``: crank angle in rad and crank speed in rad/s.

    Raises
    ------
    TypeError
        If ``mech`` is not a ``SliderCrank``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> theta0, omega0 = sc.default_initial_state()
    >>> round(sc.SliderCrank().slider_position(theta0), 12), omega0 < 0
    (0.3, True)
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
    """Runs the plant open loop: ``force[k]`` on the slider, held for ``dt`` each.

    The plant integrates the exact reduced equation in the crank angle with adaptive
    Dormand-Prince 5(4) between the samples; q and qd come from the closed-chain kinematics,
    so the constraints hold at every sample.

    Parameters
    ----------
    force : array_like, shape (N,)
        Slider force F1 for each sample, N (finite, at least one).
    dt : float
        Sample time, s (> 0).
    mech : SliderCrank, optional
        The mechanism (default ``SliderCrank()``, the paper's).
    theta0 : float, optional
        Initial crank angle, rad (default: that of :func:`default_initial_state`).
    omega0 : float, optional
        Initial crank speed, rad/s (default: that of :func:`default_initial_state`, also
        when only ``theta0`` is given).
    rtol, atol : float
        Relative and absolute tolerances of the integrator (> 0).
    friction : float
        Viscous friction on the crank, N m s/rad (>= 0).
    load_torque : float or array_like, shape (N,), optional
        Load torque on the crank, N m: one value, or one per force, held like it.
    max_steps : int
        Integration steps allowed per sample (> 0).
    coulomb : float
        Coulomb friction on the crank, N m (>= 0), smoothed over ``coulomb_band``.
    coulomb_band : float, optional
        Speed band of the Coulomb friction's smoothing, rad/s (> 0; default as in
        :func:`slidercrank.simulate`).
    disturbance_force : float or array_like, shape (N,), optional
        Force on the slider added to F1, N: one value, or one per force, held like it.

    Returns
    -------
    OpenLoopResult
        The N+1 samples and the N forces.

    Raises
    ------
    ValueError
        For a bad shape or value, naming the argument (``force`` not 1-D, empty or not
        finite; ``dt <= 0``; negative ``friction``; ...).
    TypeError
        For an argument of the wrong kind (``mech`` not a ``SliderCrank``, a string for
        ``force``, ...).
    RuntimeError
        If the integrator gives up (step size too small, ``max_steps`` used up).
    MemoryError
        If the record would exceed the sample cap shared with the closed loop, or the memory
        the machine has.

    Examples
    --------
    >>> import slidercrank as sc
    >>> res = sc.open_loop([2.0] * 100, 1e-3, friction=0.01)
    >>> float(res.t[-1]), res.stats["rejected"]
    (0.1, 0)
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
