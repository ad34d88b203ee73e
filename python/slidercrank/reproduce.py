"""The paper's numerical example (section 5), reproduced end to end.

``slidercrank reproduce --preset tuned --out results/`` (or ``python -m slidercrank reproduce``)
runs the paper's three controllers -- the hybrid SRWNN + SMC, computed torque in the paper's
form (Sawada and Itamiya 2012) and Wai's (2003) WNN -- plus the full model-based computed torque
as the ideal reference, on the nominal plant, on a plant whose masses and inertias are 30%
above nominal, and on the nominal plant with friction, Coulomb friction and a load torque
(:data:`DISTURBANCES`), every tuned controller held to the same 40 N actuator limit, and writes

* the paper's figures 4-7 (tracking error e4, slider displacement with its reference, input
  force F1, crank angle theta1 with its reference), one PNG per figure, plant and preset;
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
from slidercrank.simulate import SimulationResult

__all__ = [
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = dict(CONTROLLERS)
    styles: dict[str, dict[str, Any]] = {
        "hybrid": {"color": "tab:red", "lw": 1.4},
        "computed_torque": {"color": "tab:blue", "lw": 1.0},
        "wnn": {"color": "tab:green", "lw": 1.0},
        "computed_torque_full": {"color": "0.35", "lw": 1.0, "ls": ":"},
    }
    for preset in presets:
        for plant, _ in PLANTS:
            runs = [(c, rep.results[(preset, plant, c)]) for c, _ in CONTROLLERS]
            plant_txt = PLANT_TEXT[plant]
            suffix = f"{preset}_{plant}"

            def title(what: str, plant_txt: str = plant_txt, preset: str = preset) -> str:
                return f"{what} - preset '{preset}', {plant_txt}"

            def tag(c: str, r: SimulationResult) -> str:
                return labels[c] + ("" if r.completed else f" [{r.status}]")

            # Fig. 4: tracking error, full scale and zoomed on the proposed controller.
            fig, (ax, az) = plt.subplots(2, 1, sharex=True, figsize=(9, 6.5))
            for c, r in runs:
                ax.plot(r.t, 1e3 * r.e4, label=tag(c, r), **styles[c])
                az.plot(r.t, 1e3 * r.e4, label=tag(c, r), **styles[c])
            ax.set_ylabel("tracking error e4 = a_d - a [mm]")
            ax.set_title(title("Fig. 4: slider tracking error"))
            az.set_xlabel("time t [s]")
            az.set_ylabel("e4 [mm] (zoom)")
            for a in (ax, az):
                a.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            finite = [np.abs(1e3 * r.e4[r.t >= rep.window[0]]) for _, r in runs if r.completed]
            peak = max((float(np.max(f)) for f in finite if f.size), default=0.0)
            if 0 < peak < math.inf:
                ax.set_ylim(-1.2 * peak, 1.2 * peak)
            hyb = runs[0][1]
            zoom = np.abs(1e3 * hyb.e4[hyb.t >= rep.window[0]])
            zpeak = float(np.max(zoom)) if zoom.size and hyb.completed else 0.0
            if 0 < zpeak < math.inf:
                az.set_ylim(-3 * zpeak, 3 * zpeak)
            rep.figures.append(_save(fig, rep.out_dir / f"fig4_tracking_error_{suffix}.png", dpi))

            # Fig. 5: slider displacement and reference.
            fig, ax = plt.subplots(figsize=(9, 4.5))
            # The reference from the longest run (a diverged run stops early).
            r0 = max((r for _, r in runs), key=lambda r: len(r.t))
            ax.plot(r0.t, r0.a_d, "k--", lw=1.2, label="reference a_d")
            for c, r in runs:
                ax.plot(r.t, r.q[:, 3], label=tag(c, r), **styles[c])
            ax.set_xlabel("time t [s]")
            ax.set_ylabel("slider displacement a = q4 [m]")
            ax.set_title(title("Fig. 5: slider displacement"))
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            rep.figures.append(_save(fig, rep.out_dir / f"fig5_slider_{suffix}.png", dpi))

            # Fig. 6: input force.
            fig, ax = plt.subplots(figsize=(9, 4.5))
            for c, r in runs:
                ax.plot(r.t, r.force, label=tag(c, r), **styles[c])
            ax.set_xlabel("time t [s]")
            ax.set_ylabel("input force F1 [N]")
            ax.set_title(title("Fig. 6: input force"))
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            forces = [np.abs(r.force[r.t >= rep.window[0]]) for _, r in runs if r.completed]
            fpeak = max((float(np.max(f)) for f in forces if f.size), default=0.0)
            if 0 < fpeak < math.inf:
                ax.set_ylim(-1.3 * fpeak, 1.3 * fpeak)
            rep.figures.append(_save(fig, rep.out_dir / f"fig6_force_{suffix}.png", dpi))

            # Fig. 7: crank angle (wrapped to (-pi, pi]) and its error.
            fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
            a1.plot(r0.t, _wrap(r0.theta1_d), "k--", lw=1.2, label="reference theta1_d(a_d)")
            for c, r in runs:
                a1.plot(r.t, _wrap(r.q[:, 0]), label=tag(c, r), **styles[c])
                a2.plot(r.t, 1e3 * _wrap(r.theta1_d - r.q[:, 0]), label=tag(c, r), **styles[c])
            a1.set_ylabel("crank angle theta1 [rad]\n(wrapped to (-pi, pi])")
            a1.set_title(title("Fig. 7: crank angle"))
            a2.set_ylabel("theta1_d - theta1 [mrad]")
            a2.set_xlabel("time t [s]")
            for a in (a1, a2):
                a.grid(True, alpha=0.3)
            a1.legend(fontsize=8, loc="upper right")
            errs = [
                np.abs(1e3 * _wrap(r.theta1_d - r.q[:, 0]))[r.t >= rep.window[0]]
                for _, r in runs
                if r.completed
            ]
            tpeak = max((float(np.max(e)) for e in errs if e.size), default=0.0)
            if 0 < tpeak < math.inf:
                a2.set_ylim(-1.2 * tpeak, 1.2 * tpeak)
            rep.figures.append(_save(fig, rep.out_dir / f"fig7_crank_angle_{suffix}.png", dpi))
            plt.close("all")


def _save(fig: object, path: Path, dpi: int) -> Path:
    fig.tight_layout()  # type: ignore[attr-defined]
    fig.savefig(path, dpi=dpi)  # type: ignore[attr-defined]
    return path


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
    dpi: int = 110,
    quiet: bool = False,
) -> Reproduction:
    """Runs the reproduction and writes its figures and tables into ``out_dir``.

    ``preset`` is ``"paper"``, ``"tuned"`` or ``"both"``. The metrics window is
    ``[2.5 s, t_final]`` (``[t_final / 2, t_final]`` for runs shorter than 5 s).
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
