"""The animated mechanism of a closed-loop run: ``res.animate(path)``.

Each frame shows the slider-crank at the recorded crank angle, the reference position of the
slider as a dashed outline, and, beside it, the tracking error e4 and the force F1 up to the
frame's time. A GIF by default (matplotlib's ``PillowWriter``; Pillow comes with
matplotlib), an MP4 when ``path`` ends in ``.mp4`` and ffmpeg is installed.

>>> import slidercrank as sc, tempfile, pathlib
>>> res = sc.simulate("hybrid", t_final=0.2)
>>> out = pathlib.Path(tempfile.mkdtemp()) / "run.gif"
>>> anim = res.animate(out, fps=10)
>>> anim.frames, out.exists()
(2, True)
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from slidercrank import figures

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from slidercrank._native import SliderCrank
    from slidercrank.simulate import SimulationResult

__all__ = ["Animation", "animate"]

#: |e4| below this is drawn at this value on the log axis, mm (0.01 um).
_E4_FLOOR_MM = 1e-5


@dataclass
class Animation:
    """What :func:`animate` wrote: the file, the frame count, the frame size (width, height in
    pixels), the record's sample index of every frame, the drawn slider's centre in every
    frame (x in m, and in pixels from the frame's left edge), and the mechanism panel's
    horizontal extent in pixels."""

    path: Path
    frames: int
    size: tuple[int, int]
    samples: NDArray[np.int64]
    slider_x: list[float] = field(default_factory=list)
    slider_px: list[float] = field(default_factory=list)
    panel_px: tuple[float, float] = (0.0, 0.0)


def _positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return float(value)


def animate(
    res: SimulationResult,
    path: str | Path,
    *,
    mech: SliderCrank | None = None,
    fps: float = 20.0,
    speed: float = 1.0,
    t_range: tuple[float, float] | None = None,
    dpi: int = figures.SCREEN_DPI,
    poster: str | Path | None = None,
) -> Animation:
    """Writes the animation of ``res`` to ``path`` (see the module's docstring).

    ``mech``: the mechanism whose geometry is drawn (default: the paper's,
    ``SliderCrank()``); it must be the run's true plant's, which is checked (its slider
    position at the recorded crank angle must be the recorded one). ``fps``: frames per
    second of the file; ``speed``: simulated seconds per second of the file; ``t_range``:
    the part of the run to show (default: all of it). A frame shows the last sample at or
    before its time. ``.mp4`` needs ffmpeg; any other suffix writes a GIF. ``poster``: also
    writes the last frame there as a PNG (a still for a README or a paper).
    """
    from matplotlib.animation import FFMpegWriter, PillowWriter

    from slidercrank._native import SliderCrank

    fps = _positive("fps", fps)
    speed = _positive("speed", speed)
    dpi = int(_positive("dpi", dpi))
    mech = SliderCrank() if mech is None else mech
    if not isinstance(mech, SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    out = Path(path)
    mp4 = out.suffix.lower() == ".mp4"
    if mp4 and shutil.which("ffmpeg") is None:
        raise ValueError(f"path {str(out)!r}: an MP4 needs ffmpeg, which is not installed")
    t = res.t
    if len(t) < 2:
        raise ValueError("res has fewer than two samples: nothing to animate")
    t0, t1 = (float(t[0]), float(t[-1])) if t_range is None else map(float, t_range)
    if not (math.isfinite(t0) and math.isfinite(t1) and t[0] <= t0 < t1 <= t[-1] + 1e-12):
        raise ValueError(
            f"t_range must lie within the run [{t[0]:g}, {t[-1]:g}] s and be increasing, "
            f"got {t_range!r}"
        )
    theta, a = res.q[:, 0], res.q[:, 3]
    k = np.flatnonzero(np.isfinite(theta))
    probe = k[:: max(1, len(k) // 5)]
    mismatch = max(
        (abs(mech.slider_position(float(theta[i])) - float(a[i])) for i in probe), default=0.0
    )
    if mismatch > 1e-6:
        raise ValueError(
            f"mech is not the run's plant: its slider position differs from the record by "
            f"{mismatch:.3g} m (pass the plant the run simulated)"
        )
    n_frames = max(1, round((t1 - t0) / speed * fps))
    times = t0 + np.arange(n_frames) * (speed / fps)
    samples = np.clip(np.searchsorted(t, times + 1e-12, side="right") - 1, 0, len(t) - 1)

    import matplotlib

    # A movie writer needs every frame at the figure's own size (no tight bounding box).
    with figures.style(), matplotlib.rc_context({"savefig.bbox": "standard"}):
        fig, axes = figures.new_figure(2, 2, width=8.0, height=4.0, width_ratios=[1.35, 1.0])
        gs = axes[0, 0].get_gridspec()
        for ax in axes[:, 0]:
            ax.remove()
        ax_m = fig.add_subplot(gs[:, 0])
        ax_e, ax_f = axes[0, 1], axes[1, 1]
        i0 = int(samples[0])
        art = figures.draw_mechanism(ax_m, mech, float(theta[i0]))
        ref = _reference_outline(ax_m, art, float(res.a_d[i0]) + mech.l2 - mech.l1)
        clock = ax_m.text(0.02, 0.97, "", transform=ax_m.transAxes, va="top")
        name = figures.LABELS.get(res.controller, res.controller)
        ax_m.set_title(f"{name} (dashed: the slider's reference)", loc="left")
        n_force = len(res.force)
        # |e4| on a log scale: the start-up transient (millimetres) and the tracking after it
        # (micrometres) are both readable.
        err = np.maximum(np.abs(1e3 * res.e4), _E4_FLOOR_MM)
        ax_e.semilogy(t, err, color="0.85", lw=0.8)
        (e_line,) = ax_e.semilogy([], [], color=figures.color(res.controller))
        ax_e.set_ylabel("|e4| = |a_d - a| [mm]")
        ax_e.set_xlim(t0, t1)
        ax_f.plot(t[:n_force], res.force, color="0.85", lw=0.8)
        (f_line,) = ax_f.plot([], [], color=figures.color(res.controller))
        ax_f.set_ylabel("F1 [N]")
        ax_f.set_xlabel("t [s]")
        ax_f.set_xlim(t0, t1)
        window = (t >= t0) & (t <= t1)
        e_win = err[window][np.isfinite(err[window])]
        if e_win.size:
            ax_e.set_ylim(0.5 * float(np.min(e_win)), 2.0 * float(np.max(e_win)))
        f_win = res.force[window[:n_force]]
        f_win = f_win[np.isfinite(f_win)]
        if f_win.size:
            lo, hi = float(np.min(f_win)), float(np.max(f_win))
            pad = 0.1 * (hi - lo) or 1.0
            ax_f.set_ylim(lo - pad, hi + pad)
        cursors = [ax_.axvline(t0, color="0.3", lw=0.6) for ax_ in (ax_e, ax_f)]
        rate: Any = fps  # (the writers take any positive frame rate; their stubs say int)
        writer: Any = FFMpegWriter(fps=rate) if mp4 else PillowWriter(fps=rate)
        anim = Animation(out, n_frames, (0, 0), samples.astype(np.int64))
        with writer.saving(fig, str(out), dpi):
            for i in samples:
                i = int(i)
                art.update(float(theta[i]))
                ref.set_x(float(res.a_d[i]) + mech.l2 - mech.l1 - 0.5 * art.width)
                clock.set_text(f"t = {t[i]:5.2f} s")
                e_line.set_data(t[: i + 1], err[: i + 1])
                f_line.set_data(t[: min(i + 1, n_force)], res.force[: min(i + 1, n_force)])
                for c in cursors:
                    c.set_xdata([t[i], t[i]])
                writer.grab_frame()
                anim.slider_x.append(art.slider_x())
                anim.slider_px.append(float(ax_m.transData.transform((art.slider_x(), 0.0))[0]))
        if poster is not None:
            fig.savefig(Path(poster), dpi=dpi)
        box = ax_m.get_window_extent()
        anim.panel_px = (float(box.x0), float(box.x1))
        w_in, h_in = fig.get_size_inches()
        anim.size = (round(w_in * dpi), round(h_in * dpi))
    return anim


def _reference_outline(ax: Any, art: figures.MechanismArtists, x: float) -> Any:
    """The slider's reference position as a dashed outline (same size as the slider)."""
    from matplotlib.patches import Rectangle

    s = art.slider
    r = Rectangle(
        (x - 0.5 * art.width, s.get_y()),
        art.width,
        s.get_height(),
        fill=False,
        **{k: v for k, v in figures.REFERENCE.items() if k != "color"},
        edgecolor=figures.REFERENCE["color"],
    )
    ax.add_patch(r)
    return r
