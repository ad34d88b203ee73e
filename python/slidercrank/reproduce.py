"""The paper's numerical example (section 5), reproduced end to end.

``slidercrank reproduce --preset tuned --out results/`` (or ``python -m slidercrank reproduce``)
runs the paper's three controllers -- the hybrid SRWNN + SMC, computed torque in the paper's
form (Sawada and Itamiya 2012) and Wai's (2003) WNN -- plus the full model-based computed torque
as the ideal reference, on the nominal plant, on a plant whose masses and inertias are 30%
above nominal, and on the nominal plant with friction, Coulomb friction and a load torque
(:data:`DISTURBANCES`), every tuned controller held to the same 40 N actuator limit, and writes

* the paper's figures 4-7 (tracking error e4, slider displacement with its reference, one
  panel per controller, input force F1, crank angle theta1 with its reference), one PNG per
  figure, plant and preset, at print resolution, and a one-page summary per preset;
* an animation of the hybrid on the nominal plant (``hybrid_<preset>_nominal.gif``);
* ``metrics.csv`` and ``metrics.md``: one row per (preset, plant, controller);
* plain-text statements on the runs (in ``metrics.md`` and on stdout): runs that diverged or
  whose plant failed (with the time), runs that completed but track with an RMS e4 above
  :data:`POOR_TRACKING_RMS_E4` (10 mm), runs that hit the force limit;
* the verdict on the reproduction's targets (in ``metrics.md`` and on stdout).

All runs go to Rust in one parallel batch (:func:`slidercrank.batch.simulate_many`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slidercrank._native import SliderCrank
from slidercrank.batch import simulate_many
from slidercrank.figures import PRINT_DPI
from slidercrank.simulate import SimulationResult

__all__ = [
    "ANIMATION_SECONDS",
    "CONTROLLERS",
    "DISTURBANCES",
    "PLANTS",
    "PLANT_TEXT",
    "POOR_TRACKING_RMS_E4",
    "Reproduction",
    "Target",
    "reproduce",
]

#: The controllers of the comparison: (name, label in figures and tables).
CONTROLLERS: tuple[tuple[str, str], ...] = (
    ("hybrid", "hybrid SRWNN + SMC"),
    ("computed_torque", "computed torque (paper form)"),
    ("wnn", "WNN (Wai 2003)"),
    ("computed_torque_full", "full computed torque (reference)"),
)
#: The plants: (name, factor on the true masses and inertias).
PLANTS: tuple[tuple[str, float], ...] = (("nominal", 1.0), ("heavy", 1.3), ("disturbed", 1.0))
#: Disturbances of the true plant per plant case (keyword arguments of ``simulate``): the
#: disturbed case is the nominal plant with viscous and Coulomb friction and a load torque on
#: the crank, of which the controllers are not told.
DISTURBANCES: dict[str, dict[str, float]] = {
    "disturbed": {"friction": 0.02, "coulomb": 0.05, "load_torque": 0.1},
}
#: How each plant case is described in figures and tables.
PLANT_TEXT: dict[str, str] = {
    "nominal": "nominal plant",
    "heavy": "plant 1.3x heavier",
    "disturbed": "nominal plant + friction 0.02 N m s/rad, Coulomb 0.05 N m, load 0.1 N m",
}
#: Simulated seconds the reproduction's animation shows (one period of the reference).
ANIMATION_SECONDS = 2.5
#: The peak slider reference speed 0.3 * 2.5133 m/s.
PEAK_SPEED = 0.3 * 2.5133
#: A completed run whose RMS e4 exceeds this, m (10 mm, 1/60 of the 0.6 m stroke; 20 times
#: the 0.5 mm target on the heavier plant), is reported as tracking poorly.
POOR_TRACKING_RMS_E4 = 10e-3

_METRIC_COLUMNS: tuple[tuple[str, str, float, str], ...] = (
    # (metric key, column name, scale, format)
    ("rms_e4", "rms_e4_mm", 1e3, ".4f"),
    ("max_e4", "max_e4_mm", 1e3, ".4f"),
    ("rms_force", "rms_F_N", 1.0, ".3f"),
    ("max_force", "max_F_N", 1.0, ".3f"),
    ("rms_theta1", "rms_theta1_mrad", 1e3, ".4f"),
    ("max_theta1", "max_theta1_mrad", 1e3, ".4f"),
    ("observer_rms_v_pct", "observer_rms_v_pct", 1.0, ".4f"),
    ("chattering", "chattering_N_per_s", 1.0, ".1f"),
    ("saturation_fraction", "saturated_fraction", 1.0, ".4f"),
    ("faults", "faults", 1.0, ".0f"),
)


@dataclass(frozen=True)
class Target:
    """One target of the reproduction and how the run measured against it."""

    preset: str
    description: str
    value: float
    bound: float
    unit: str
    passed: bool
    note: str = ""

    def line(self) -> str:
        """A one-line statement: PASS/FAIL, what, measured value and bound."""
        verdict = "PASS" if self.passed else "FAIL"
        if not math.isfinite(self.value):
            return f"[{verdict}] ({self.preset}) {self.description}: not measured ({self.note})"
        return (
            f"[{verdict}] ({self.preset}) {self.description}: {self.value:.4g} {self.unit} "
            f"(target {self.bound:.4g} {self.unit})"
        )


@dataclass
class Reproduction:
    """What :func:`reproduce` produced."""

    out_dir: Path
    t_final: float
    window: tuple[float, float]
    results: dict[tuple[str, str, str], SimulationResult]
    targets: list[Target] = field(default_factory=list)
    statements: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    table_md: str = ""

    def rows(self) -> list[dict[str, object]]:
        """One dict per (preset, plant, controller), in table order."""
        out: list[dict[str, object]] = []
        for (preset, plant, ctrl), r in self.results.items():
            row: dict[str, object] = {
                "preset": preset,
                "plant": plant,
                "controller": ctrl,
                "status": r.status,
            }
            for key, col, scale, _ in _METRIC_COLUMNS:
                row[col] = float(r.metrics[key]) * scale
            out.append(row)
        return out


def _presets(preset: str) -> list[str]:
    if preset == "both":
        return ["paper", "tuned"]
    if preset in ("paper", "tuned"):
        return [preset]
    raise ValueError(f"preset must be 'paper', 'tuned' or 'both', got {preset!r}")


def _wrap(x: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.arctan2(np.sin(x), np.cos(x))
    return out


def _figures(rep: Reproduction, presets: Sequence[str], dpi: int) -> None:
    from slidercrank import figures

    labels = dict(CONTROLLERS)
    styles: dict[str, dict[str, Any]] = {
        c: {"color": figures.color(c), "lw": 1.3 if c == "hybrid" else 0.9} for c, _ in CONTROLLERS
    }
    styles["computed_torque_full"]["ls"] = ":"
    with figures.style():
        for preset in presets:
            for plant, _ in PLANTS:
                _plant_figures(rep, preset, plant, labels, styles, dpi)
            rep.figures.append(_summary_figure(rep, preset, dpi))


def _plant_figures(
    rep: Reproduction,
    preset: str,
    plant: str,
    labels: dict[str, str],
    styles: dict[str, dict[str, Any]],
    dpi: int,
) -> None:
    """Figures 4-7 of one preset and plant (inside :func:`slidercrank.figures.style`)."""
    from slidercrank import figures

    runs = [(c, rep.results[(preset, plant, c)]) for c, _ in CONTROLLERS]
    plant_txt = PLANT_TEXT[plant]
    suffix = f"{preset}_{plant}"
    ref = figures.REFERENCE

    def title(what: str) -> str:
        return f"{what} - preset '{preset}', {plant_txt}"

    def tag(c: str, r: SimulationResult) -> str:
        return labels[c] + ("" if r.completed else f" [{r.status}]")

    # Fig. 4: tracking error, full scale and zoomed on the proposed controller.
    fig, (ax, az) = figures.new_figure(2, 1, height=4.6, sharex=True)
    for c, r in runs:
        ax.plot(r.t, 1e3 * r.e4, label=tag(c, r), **styles[c])
        az.plot(r.t, 1e3 * r.e4, label=tag(c, r), **styles[c])
    ax.set_ylabel("tracking error e4 = a_d - a [mm]")
    ax.set_title(title("Fig. 4: slider tracking error"))
    az.set_xlabel("time t [s]")
    az.set_ylabel("e4 [mm] (zoom)")
    ax.legend(ncols=2)
    finite = [np.abs(1e3 * r.e4[r.t >= rep.window[0]]) for _, r in runs if r.completed]
    peak = max((float(np.max(f)) for f in finite if f.size), default=0.0)
    if 0 < peak < math.inf:
        ax.set_ylim(-1.2 * peak, 1.2 * peak)
    hyb = runs[0][1]
    zoom = np.abs(1e3 * hyb.e4[hyb.t >= rep.window[0]])
    zpeak = float(np.max(zoom)) if zoom.size and hyb.completed else 0.0
    if 0 < zpeak < math.inf:
        az.set_ylim(-3 * zpeak, 3 * zpeak)
    rep.figures.append(figures.save(fig, rep.out_dir / f"fig4_tracking_error_{suffix}.png", dpi))

    # Fig. 5: slider displacement, one panel per controller, the reference drawn on top.
    # The reference from the longest run (a diverged run stops early).
    r0 = max((r for _, r in runs), key=lambda r: len(r.t))
    fig, axs = figures.new_figure(len(runs), 1, height=1.45 * len(runs), sharex=True)
    for a5, (c, r) in zip(axs, runs, strict=True):
        a5.plot(r.t, r.q[:, 3], label=tag(c, r), **{**styles[c], "lw": 1.6})
        a5.plot(r0.t, r0.a_d, label="reference a_d", **ref)
        rms = 1e3 * float(r.metrics["rms_e4"])
        a5.text(0.99, 0.04, f"RMS e4 = {rms:.3g} mm" if r.completed else r.status,
                transform=a5.transAxes, ha="right", va="bottom")  # fmt: skip
        a5.set_ylabel("a [m]")
        a5.legend(loc="upper right", ncols=2)
    axs[0].set_title(title("Fig. 5: slider displacement a = q4"))
    axs[-1].set_xlabel("time t [s]")
    rep.figures.append(figures.save(fig, rep.out_dir / f"fig5_slider_{suffix}.png", dpi))

    # Fig. 6: input force.
    fig, ax = figures.new_figure(1, 1, height=2.8)
    for c, r in runs:
        ax.plot(r.t, r.force, label=tag(c, r), **styles[c])
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("input force F1 [N]")
    ax.set_title(title("Fig. 6: input force"))
    ax.legend(ncols=2)
    forces = [np.abs(r.force[r.t >= rep.window[0]]) for _, r in runs if r.completed]
    fpeak = max((float(np.max(f)) for f in forces if f.size), default=0.0)
    if 0 < fpeak < math.inf:
        ax.set_ylim(-1.3 * fpeak, 1.3 * fpeak)
    rep.figures.append(figures.save(fig, rep.out_dir / f"fig6_force_{suffix}.png", dpi))

    # Fig. 7: crank angle (wrapped to (-pi, pi]) and its error.
    fig, (a1, a2) = figures.new_figure(2, 1, height=4.2, sharex=True)
    for c, r in runs:
        a1.plot(r.t, _wrap(r.q[:, 0]), label=tag(c, r), **styles[c])
        a2.plot(r.t, 1e3 * _wrap(r.theta1_d - r.q[:, 0]), label=tag(c, r), **styles[c])
    a1.plot(r0.t, _wrap(r0.theta1_d), label="reference theta1_d(a_d)", **ref)
    a1.set_ylabel("crank angle theta1 [rad]\n(wrapped to (-pi, pi])")
    a1.set_title(title("Fig. 7: crank angle"))
    a2.set_ylabel("theta1_d - theta1 [mrad]")
    a2.set_xlabel("time t [s]")
    a1.legend(loc="upper right", ncols=2)
    errs = [
        np.abs(1e3 * _wrap(r.theta1_d - r.q[:, 0]))[r.t >= rep.window[0]]
        for _, r in runs
        if r.completed
    ]
    tpeak = max((float(np.max(e)) for e in errs if e.size), default=0.0)
    if 0 < tpeak < math.inf:
        a2.set_ylim(-1.2 * tpeak, 1.2 * tpeak)
    rep.figures.append(figures.save(fig, rep.out_dir / f"fig7_crank_angle_{suffix}.png", dpi))


def _summary_figure(rep: Reproduction, preset: str, dpi: int) -> Path:
    """One page: the mechanism, the hybrid's tracking on the nominal plant, every
    controller's RMS e4 and peak force on every plant, the hybrid's force and its parts."""
    from slidercrank import figures

    fig = figures.new_figure(1, 1, height=9.0)[0]
    fig.clear()
    grid = fig.add_gridspec(4, 2, height_ratios=[1.15, 1, 1, 1.1])
    nominal = SliderCrank()
    hyb = rep.results[(preset, "nominal", "hybrid")]
    ax = fig.add_subplot(grid[0, 0])
    figures.draw_mechanism(ax, nominal, 1.0, labels=True)
    ax.set_title("(a) the mechanism (paper's Table 1)", loc="left")
    ax = fig.add_subplot(grid[0, 1])
    ax.plot(hyb.t, hyb.q[:, 3], color=figures.color("hybrid"), lw=1.6, label="hybrid a")
    ax.plot(hyb.t, hyb.a_d, label="reference a_d", **figures.REFERENCE)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("a [m]")
    ax.legend(loc="upper right")
    ax.set_title("(b) slider on the nominal plant", loc="left")
    for col, plant in enumerate(("nominal", "heavy")):
        ax = fig.add_subplot(grid[1, col])
        for c, _ in CONTROLLERS:
            r = rep.results[(preset, plant, c)]
            e = np.abs(1e3 * r.e4)
            ax.semilogy(r.t, np.maximum(e, 1e-6), color=figures.color(c), lw=0.8,
                        label=figures.LABELS[c])  # fmt: skip
        ax.set_ylim(1e-5, 1e2)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("|e4| [mm]")
        ax.set_title(f"({'cd'[col]}) tracking error, {PLANT_TEXT[plant]}", loc="left")
        if col == 0:
            ax.legend(loc="upper right", ncols=2, fontsize=6)
    ax = fig.add_subplot(grid[2, :])
    width = 0.8 / len(CONTROLLERS)
    xs = np.arange(len(PLANTS))
    for i, (c, _) in enumerate(CONTROLLERS):
        vals = [1e3 * float(rep.results[(preset, p, c)].metrics["rms_e4"]) for p, _ in PLANTS]
        ok = [rep.results[(preset, p, c)].completed for p, _ in PLANTS]
        vals = [v if k and math.isfinite(v) else math.nan for v, k in zip(vals, ok, strict=True)]
        ax.bar(xs + (i - 1.5) * width, vals, width, color=figures.color(c),
               label=figures.LABELS[c])  # fmt: skip
    ax.set_yscale("log")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 100)  # room for the legend above the bars
    ax.set_xticks(xs, [PLANT_TEXT[p].split(",")[0] for p, _ in PLANTS])
    ax.set_ylabel(f"RMS e4 [mm], t in [{rep.window[0]:g}, {rep.window[1]:g}] s")
    ax.set_title("(e) RMS tracking error of every controller on every plant", loc="left")
    ax.legend(ncols=4, fontsize=6, loc="upper left")
    ax = fig.add_subplot(grid[3, :])
    n = len(hyb.force)
    ax.plot(hyb.t[:n], hyb.force, color=figures.color("hybrid"), lw=1.0, label="F1 (applied)")
    ax.plot(hyb.t[:n], hyb.u_smc[:n], color="0.45", lw=0.7, label="U_smc")
    ax.plot(hyb.t[:n], hyb.u_nn[:n], color="#0072B2", lw=0.7, label="U_nn")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    f_max = float(np.nanmax(np.abs(hyb.force))) if n else 0.0
    if 0 < f_max < math.inf:
        ax.set_ylim(-1.5 * f_max, 1.5 * f_max)  # the parts before the limit may be far larger
    ax.legend(loc="upper right", ncols=3)
    ax.set_title(
        "(f) the hybrid's force on the nominal plant and its two parts (before the limit)",
        loc="left",
    )
    fig.suptitle(
        f"slidercrank: reproduction of the paper's numerical example (preset '{preset}')",
        fontsize=10,
    )
    return figures.save(fig, rep.out_dir / f"summary_{preset}.png", dpi)


def _targets(rep: Reproduction, preset: str) -> list[Target]:
    """The reproduction's targets, measured on this run (all presets are judged the same way)."""
    m = {(p, c): rep.results[(preset, p, c)] for p, _ in PLANTS for c, _ in CONTROLLERS}

    def v(plant: str, ctrl: str, key: str) -> float:
        r = m[(plant, ctrl)]
        x = float(r.metrics[key])
        return x if r.completed else math.nan

    def le(desc: str, value: float, bound: float, unit: str, *runs: tuple[str, str]) -> Target:
        note = "; ".join(
            f"{c} on the {p} plant {m[(p, c)].message}" for p, c in runs if not m[(p, c)].completed
        )
        return Target(preset, desc, value, bound, unit, bool(value <= bound), note)

    HN = ("nominal", "hybrid")
    HH = ("heavy", "hybrid")
    h_nom = v("nominal", "hybrid", "rms_e4")
    h_heavy = v("heavy", "hybrid", "rms_e4")
    ct_nom = v("nominal", "computed_torque", "rms_e4")
    ct_heavy = v("heavy", "computed_torque", "rms_e4")
    wnn_nom = v("nominal", "wnn", "rms_e4")
    return [
        le("hybrid, nominal plant: RMS e4", 1e3 * h_nom, 0.2, "mm", HN),
        le(
            "hybrid, nominal plant: max |e4|", 1e3 * v("nominal", "hybrid", "max_e4"), 1.0, "mm", HN
        ),
        le("hybrid, nominal plant: max |F1|", v("nominal", "hybrid", "max_force"), 40.0, "N", HN),
        le(
            "hybrid, nominal plant: RMS e4 below paper-form computed torque's",
            1e3 * h_nom,
            1e3 * ct_nom,
            "mm",
            HN,
            ("nominal", "computed_torque"),
        ),
        le(
            "hybrid, nominal plant: RMS e4 below the WNN's",
            1e3 * h_nom,
            1e3 * wnn_nom,
            "mm",
            HN,
            ("nominal", "wnn"),
        ),
        le("hybrid, 30% heavier plant: RMS e4", 1e3 * h_heavy, 0.5, "mm", HH),
        le(
            "hybrid, 30% heavier plant: RMS e4 below paper-form computed torque's",
            1e3 * h_heavy,
            1e3 * ct_heavy,
            "mm",
            HH,
            ("heavy", "computed_torque"),
        ),
        le(
            "observer (hybrid run, nominal plant): RMS slider-velocity error after 0.5 s, "
            "% of the peak slider speed",
            v("nominal", "hybrid", "observer_rms_v_pct"),
            1.0,
            "%",
            HN,
        ),
    ]


def _statements(rep: Reproduction, preset: str) -> list[str]:
    """Plain-text lines on the runs of ``preset``: each run that did not complete (with its
    status message), each completed run whose RMS e4 exceeds :data:`POOR_TRACKING_RMS_E4`,
    each run that saturated its force limit; then the hybrid's gap to full computed torque on
    the heavier plant."""
    out = []
    bound_mm = 1e3 * POOR_TRACKING_RMS_E4
    for plant, _ in PLANTS:
        for c, label in CONTROLLERS:
            r = rep.results[(preset, plant, c)]
            head = f"preset '{preset}', {plant} plant: {label}"
            if not r.completed:
                out.append(f"{head} {r.message}.")
                continue
            rms = float(r.metrics["rms_e4"])
            if rms > POOR_TRACKING_RMS_E4:
                out.append(
                    f"{head} completed but tracks with RMS e4 = {1e3 * rms:.1f} mm "
                    f"(poor tracking: above {bound_mm:g} mm)."
                )
            sat = float(r.metrics["saturation_fraction"])
            if sat > 0:
                out.append(
                    f"{head} saturates the force limit in {100 * sat:.1f}% of the evaluated "
                    "samples."
                )
    if not out:
        out.append(
            f"preset '{preset}': every run completed, with RMS e4 <= {bound_mm:g} mm and "
            "without saturation."
        )
    full_h = rep.results[(preset, "heavy", "computed_torque_full")]
    hyb_h = rep.results[(preset, "heavy", "hybrid")]
    if full_h.completed and hyb_h.completed:
        out.append(
            f"preset '{preset}', heavy plant: gap of the hybrid to full model-based computed "
            f"torque: RMS e4 {1e3 * hyb_h.metrics['rms_e4']:.4f} mm vs "
            f"{1e3 * full_h.metrics['rms_e4']:.4f} mm."
        )
    return out


def _table_md(rep: Reproduction) -> str:
    cols = ["preset", "plant", "controller", "status"] + [c for _, c, _, _ in _METRIC_COLUMNS]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in rep.rows():
        cells = [str(row["preset"]), str(row["plant"]), str(row["controller"]), str(row["status"])]
        for _, col, _, fmt in _METRIC_COLUMNS:
            x = float(row[col])  # type: ignore[arg-type]
            cells.append(format(x, fmt) if math.isfinite(x) else "nan")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reproduce(
    out_dir: str | Path = "results",
    preset: str = "tuned",
    *,
    t_final: float = 10.0,
    dt: float = 1e-3,
    dpi: int = PRINT_DPI,
    quiet: bool = False,
    animation: bool = True,
) -> Reproduction:
    """Runs the reproduction and writes its figures and tables into ``out_dir``.

    ``preset`` is ``"paper"``, ``"tuned"`` or ``"both"``. The metrics window is
    ``[2.5 s, t_final]`` (``[t_final / 2, t_final]`` for runs shorter than 5 s). Figures are
    written at ``dpi`` (print resolution by default), with a one-page summary per preset
    (``summary_<preset>.png``); ``animation``: also writes ``hybrid_<preset>_nominal.gif``,
    the hybrid on the nominal plant over the first :data:`ANIMATION_SECONDS` (the tuned
    preset's when it ran, else the paper's), and its last frame as
    ``hybrid_<preset>_nominal_frame.png``.
    """
    presets = _presets(preset)
    if not (isinstance(t_final, (int, float)) and math.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be positive, got {t_final!r}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= t_final):
        raise ValueError(f"dt must be in (0, t_final], got {dt!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    window = (min(2.5, 0.5 * t_final), float(t_final))
    nominal = SliderCrank()
    keys: list[tuple[str, str, str]] = []
    scenarios = []
    for p in presets:
        for plant, scale in PLANTS:
            mech = nominal if scale == 1.0 else nominal.scaled_inertia(scale)
            for c, _ in CONTROLLERS:
                keys.append((p, plant, c))
                scenarios.append(
                    {
                        "controller": c,
                        "preset": p,
                        "t_final": t_final,
                        "dt": dt,
                        "plant": mech,
                        "nominal": nominal,
                        "window": window,
                        "label": f"{p}/{plant}/{c}",
                        **DISTURBANCES.get(plant, {}),
                    }
                )
    results = simulate_many(scenarios)
    rep = Reproduction(out, float(t_final), window, dict(zip(keys, results, strict=True)))
    _figures(rep, presets, dpi)
    if animation:
        p = "tuned" if "tuned" in presets else presets[0]
        run = rep.results[(p, "nominal", "hybrid")]
        gif = out / f"hybrid_{p}_nominal.gif"
        still = out / f"hybrid_{p}_nominal_frame.png"
        run.animate(
            gif,
            mech=nominal,
            t_range=(0.0, min(ANIMATION_SECONDS, float(run.t[-1]))),
            poster=still,
        )
        rep.figures += [gif, still]
    for p in presets:
        rep.targets += _targets(rep, p)
        rep.statements += _statements(rep, p)
    rep.table_md = _table_md(rep)

    rows = rep.rows()
    with (out / "metrics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    md = [
        "# Reproduction of the paper's numerical example",
        "",
        f"Presets: {', '.join(presets)}. Horizon {t_final:g} s at dt = {dt:g} s; metrics over "
        f"t in [{window[0]:g}, {window[1]:g}] s (observer: after 0.5 s). Plants: nominal "
        "(paper's Table 1, masses 1 kg), 30% heavier (true masses and inertias x1.3, "
        "controllers on the nominal model) and disturbed ("
        + PLANT_TEXT["disturbed"]
        + "; the controllers are not told). Every tuned controller is held to 40 N.",
        "",
        rep.table_md,
        "",
        "## Runs",
        "",
        *[f"- {s}" for s in rep.statements],
        "",
        "## Targets of the reproduction",
        "",
        *[f"- {t.line()}" for t in rep.targets],
        "",
        "## Figures",
        "",
        *[f"- `{p.name}`" for p in rep.figures],
        "",
    ]
    (out / "metrics.md").write_text("\n".join(md))
    if not quiet:
        print(rep.table_md)
        print()
        for s in rep.statements:
            print(s)
        print()
        for t in rep.targets:
            print(t.line())
        print(f"\nwrote {len(rep.figures)} figures, metrics.csv and metrics.md to {out}")
    return rep
