"""The one style of every figure slidercrank draws, and the drawing of the mechanism.

Every figure of the package (the reproduction's figures, the summary, ``res.plot()``,
``res.animate()``, the examples' figures) is drawn inside :func:`style` and saved by
:func:`save`, so that fonts, line widths, colours and resolution are set in one place:

* :data:`PRINT_DPI` (300 dpi) for figures written to files, :data:`SCREEN_DPI` for
  animations;
* one colour per controller (:data:`COLORS`), the reference always black and dashed
  (:data:`REFERENCE`), drawn on top of the controllers' curves;
* widths that fit a journal column (:data:`SINGLE_COLUMN`, 3.5 in) or a page
  (:data:`DOUBLE_COLUMN`, 7.2 in).

:func:`draw_mechanism` draws the slider-crank (crank, connecting rod, slider on its rail) at a
crank angle, optionally labelled; :class:`MechanismArtists` moves it (the animation uses it).

>>> import slidercrank as sc
>>> from slidercrank import figures
>>> with figures.style():
...     fig, ax = figures.new_figure(1, 1)
...     art = figures.draw_mechanism(ax, sc.SliderCrank(), 1.0, labels=True)
>>> round(art.slider_x(), 6) == round(sc.SliderCrank().slider_position(1.0) + 0.2, 6)
True
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    from slidercrank._native import SliderCrank
    from slidercrank.simulate import SimulationResult

__all__ = [
    "COLORS",
    "DOUBLE_COLUMN",
    "LABELS",
    "PRINT_DPI",
    "REFERENCE",
    "SCREEN_DPI",
    "SINGLE_COLUMN",
    "MechanismArtists",
    "color",
    "draw_mechanism",
    "new_figure",
    "plot_record",
    "save",
    "style",
]

#: Resolution of every figure written to a file, dots per inch (print quality).
PRINT_DPI = 300
#: Resolution of animation frames, dots per inch.
SCREEN_DPI = 100
#: Figure widths, inches: one journal column and a whole page width.
SINGLE_COLUMN = 3.5
DOUBLE_COLUMN = 7.2

#: One colour per controller (colour-blind safe: Okabe and Ito's palette).
COLORS: dict[str, str] = {
    "hybrid": "#D55E00",  # vermilion: the proposed controller
    "computed_torque": "#0072B2",  # blue
    "wnn": "#009E73",  # bluish green
    "computed_torque_full": "#666666",  # grey: the ideal model-based reference
    "pid": "#CC79A7",  # reddish purple
    "smc": "#E69F00",  # orange
}
#: How every figure draws the reference: black, dashed, on top of the controllers' curves.
REFERENCE: dict[str, Any] = {"color": "black", "ls": (0, (4, 2)), "lw": 1.0, "zorder": 5}
#: The controllers' names in figures.
LABELS: dict[str, str] = {
    "hybrid": "hybrid SRWNN + SMC",
    "computed_torque": "computed torque (paper form)",
    "wnn": "WNN (Wai 2003)",
    "computed_torque_full": "full computed torque",
    "pid": "PID",
    "smc": "SMC",
}

_RC: dict[str, Any] = {
    "font.size": 8.0,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8.0,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "lines.linewidth": 1.0,
    "axes.linewidth": 0.6,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "legend.frameon": False,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "savefig.dpi": PRINT_DPI,
    "figure.dpi": SCREEN_DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03,
    "image.cmap": "viridis",
}


def color(controller: str) -> str:
    """The colour of a controller's curves (``"0.2"`` for a name without one)."""
    return COLORS.get(controller, "0.2")


@contextmanager
def style() -> Iterator[None]:
    """The package's matplotlib settings, for the ``with`` block (restored afterwards)."""
    import matplotlib

    rc: Any = _RC  # (matplotlib's stubs list the known keys as literals)
    with matplotlib.rc_context(rc):
        yield


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    width: float = DOUBLE_COLUMN,
    height: float | None = None,
    **subplots: Any,
) -> tuple[Figure, Any]:
    """A figure (not registered with pyplot, so nothing leaks into a session's figures) with
    ``nrows x ncols`` axes and constrained layout; ``height`` defaults to 2 in per row.
    Returns ``(fig, axes)`` as ``Figure.subplots`` does."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 2.0 * nrows if height is None else height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, **subplots)


def save(fig: Figure, path: str | Path, dpi: int = PRINT_DPI) -> Path:
    """Writes ``fig`` at ``dpi`` (print resolution by default); returns the path."""
    p = Path(path)
    fig.savefig(p, dpi=dpi)
    return p


def plot_record(res: SimulationResult, ax: Sequence[Axes] | None = None) -> list[Line2D]:
    """``res.plot()``: e4 (mm), the slider position with its reference (drawn on top) and F1
    on three axes (a new pyplot figure when ``ax`` is None); returns the line handles."""
    import matplotlib.pyplot as plt

    with style():
        if ax is None:
            _, axes = plt.subplots(3, 1, sharex=True, figsize=(DOUBLE_COLUMN, 6))
            ax = list(axes)
        if len(ax) < 3:
            raise ValueError(f"ax must hold 3 axes, got {len(ax)}")
        name = f"{res.controller} ({res.preset})"
        c = color(res.controller)
        lines: list[Line2D] = []
        lines += ax[0].plot(res.t, 1e3 * res.e4, color=c, label=name)
        ax[0].set_ylabel("e4 = a_d - a [mm]")
        lines += ax[1].plot(res.t, res.q[:, 3], color=c, label=name)
        lines += ax[1].plot(res.t, res.a_d, label="reference", **REFERENCE)
        ax[1].set_ylabel("a [m]")
        lines += ax[2].plot(res.t, res.force, color=c, label=name)
        ax[2].set_ylabel("F1 [N]")
        ax[2].set_xlabel("t [s]")
        for a in ax[:3]:
            a.grid(True, alpha=0.3)
            a.legend(loc="upper right")
    return lines


@dataclass
class MechanismArtists:
    """The artists of one drawn mechanism; :meth:`update` moves them to another crank angle.

    The slider is a rectangle centred on the wrist pin B, whose x is ``a + l2 - l1``
    (``a``: the slider displacement, 0 at bottom dead centre)."""

    mech: SliderCrank
    crank: Line2D
    rod: Line2D
    slider: Rectangle
    pins: Line2D
    width: float

    def update(self, theta1: float) -> None:
        """Draws the mechanism at crank angle ``theta1`` (rad)."""
        ax_, ay_, bx = _joints(self.mech, theta1)
        self.crank.set_data([0.0, ax_], [0.0, ay_])
        self.rod.set_data([ax_, bx], [ay_, 0.0])
        self.slider.set_x(bx - 0.5 * self.width)
        self.pins.set_data([0.0, ax_, bx], [0.0, ay_, 0.0])

    def slider_x(self) -> float:
        """x of the drawn slider's centre (the wrist pin), m."""
        return float(self.slider.get_x()) + 0.5 * self.width


def _joints(mech: SliderCrank, theta1: float) -> tuple[float, float, float]:
    """Crank pin A = l1 (cos theta1, sin theta1) and the wrist pin's x, a + l2 - l1."""
    l1, l2 = mech.l1, mech.l2
    return (
        l1 * math.cos(theta1),
        l1 * math.sin(theta1),
        mech.slider_position(theta1) + l2 - l1,
    )


def draw_mechanism(
    ax: Axes,
    mech: SliderCrank,
    theta1: float,
    *,
    labels: bool = False,
    force: float | None = None,
) -> MechanismArtists:
    """Draws the mechanism at crank angle ``theta1`` (rad) into ``ax``: the crank O-A, the
    connecting rod A-B, the slider on its rail (y = 0) and the pins, with an equal aspect
    ratio and limits that hold every crank angle. ``labels``: names the links, pins,
    lengths, the angle theta1, the displacement a and the force F1 (an arrow of
    ``force`` N's sign, right if ``None``). Returns the artists (to move them)."""
    from matplotlib.patches import Arc, FancyArrowPatch, Rectangle

    l1, l2 = mech.l1, mech.l2
    w, h = 0.16 * (l1 + l2) / 0.8, 0.09 * (l1 + l2) / 0.8
    ax_, ay_, bx = _joints(mech, theta1)
    x_max = l1 + l2 + w
    ax.plot([-l1 - 0.05, x_max], [-0.5 * h, -0.5 * h], color="0.4", lw=0.8, zorder=1)
    ax.fill_between([l2 - l1 - w, x_max], -0.5 * h - 0.02, -0.5 * h, color="0.85", lw=0, zorder=0)
    (crank,) = ax.plot(
        [0, ax_], [0, ay_], color="#0072B2", lw=3.0, solid_capstyle="round", zorder=3
    )
    (rod,) = ax.plot([ax_, bx], [ay_, 0], color="#009E73", lw=2.4, solid_capstyle="round", zorder=3)
    slider = Rectangle(
        (bx - 0.5 * w, -0.5 * h), w, h, facecolor="#E69F00", edgecolor="0.2", lw=0.8, zorder=2
    )
    ax.add_patch(slider)
    (pins,) = ax.plot(
        [0, ax_, bx], [0, ay_, 0], "o", ms=4, mfc="white", mec="0.1", mew=0.8, zorder=4
    )
    ax.plot([0], [0], marker=(3, 0, 0), ms=11, color="0.3", zorder=1, transform=ax.transData)
    ax.set_aspect("equal")
    ax.set_xlim(-l1 - 0.06, x_max + 0.04)
    ax.set_ylim(-l1 - 0.06, l1 + 0.08)
    ax.grid(False)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    art = MechanismArtists(mech, crank, rod, slider, pins, w)
    if not labels:
        return art
    ax.annotate("O", (0, 0), xytext=(-10, -10), textcoords="offset points")
    ax.annotate("A", (ax_, ay_), xytext=(4, 5), textcoords="offset points")
    ax.annotate("B", (bx, 0), xytext=(-3, 14), textcoords="offset points")
    ax.annotate(
        f"crank, l1 = {l1:g} m",
        (0.5 * ax_, 0.5 * ay_),
        xytext=(-100, 4),
        textcoords="offset points",
        color="#0072B2",
        arrowprops={"arrowstyle": "-", "color": "#0072B2", "lw": 0.6},
    )
    ax.annotate(
        f"connecting rod, l2 = {l2:g} m",
        (0.5 * (ax_ + bx), 0.5 * ay_),
        xytext=(6, 16),
        textcoords="offset points",
        color="#009E73",
        arrowprops={"arrowstyle": "-", "color": "#009E73", "lw": 0.6},
    )
    ax.annotate("slider", (bx + 0.5 * w, 0.5 * h), xytext=(3, 3), textcoords="offset points")
    r = 0.35 * l1
    deg = math.degrees(math.atan2(ay_, ax_))
    ax.add_patch(Arc((0, 0), 2 * r, 2 * r, theta1=min(0, deg), theta2=max(0, deg), lw=0.7))
    mid = math.radians(0.5 * deg)
    ax.annotate("θ1", (r * math.cos(mid), r * math.sin(mid)), xytext=(3, -2),
                textcoords="offset points")  # fmt: skip
    # a: from the bottom-dead-centre position of B (x = l2 - l1) to B.
    y_a = -0.5 * h - 0.045
    x0 = l2 - l1
    ax.add_patch(FancyArrowPatch((x0, y_a), (bx, y_a), arrowstyle="|-|,widthA=2,widthB=2", lw=0.7,
                                 mutation_scale=3, zorder=4))  # fmt: skip
    ax.annotate("a", (0.5 * (x0 + bx), y_a), xytext=(0, -9), textcoords="offset points")
    sign = 1.0 if force is None or force >= 0 else -1.0
    x_f = bx + sign * 0.5 * w
    ax.add_patch(FancyArrowPatch((x_f, 0.0), (x_f + sign * 0.12, 0.0), arrowstyle="-|>",
                                 mutation_scale=9, color="#D55E00", lw=1.4, zorder=5))  # fmt: skip
    ax.annotate("F1", (x_f + sign * 0.06, 0.0), xytext=(-4, 5), textcoords="offset points",
                color="#D55E00")  # fmt: skip
    return art
