"""
Generalization and Monte Carlo
==============================

Generalization study of the tuned controllers: held-out references, off-nominal plants and a
Monte Carlo of plants, for the tuned hybrid, the WNN and the PID.

    .venv/bin/python examples/generalization.py [--out table.md] [--mc 100]

Every case runs the tuned preset of each controller with the same 40 N actuator limit, the
tuned observer in the loop (never the true velocities), 10 s at 1 kHz, metrics over
[2.5, 10] s, the controllers built on the nominal model (the paper's Table 1) while the true
plant varies. The cases were fixed before the shipped weights were (re)trained and are not
to be tuned to:

- H1-H7, held-out references on the nominal plant: a full-stroke sine, two inner sines, two
  point-to-point duty cycles and two multi-sines (``slidercrank.training.held_out``);
- P1-P4, the paper's reference on plants with 0.7x, 1.3x and 1.5x the nominal masses and
  inertias and on a connecting rod 5% longer (``PLANTS``);
- MC, the paper's reference on 100 plants, each of the six masses and inertias drawn
  independently from U[0.7, 1.3] x nominal (``numpy.random.default_rng(424242)``): median and
  worst RMS e4 and the number of runs that diverged.

Per case: RMS e4 (mm) and max ``|F1|`` (N) noise-free, and the chattering (total variation of F1
per second over the window) of the same case with 10 um Gaussian noise on the measured slider
position (seed 0): the fairness criterion of docs/tuning.md asks chattering <= 1000 N/s and
peak force <= 40 N on the nominal plant (row N0, the paper's reference).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import slidercrank as sc
from slidercrank import training

#: The controllers compared (tuned presets).
CONTROLLERS: tuple[str, ...] = ("hybrid", "wnn", "pid")
T_FINAL = 10.0
DT = 1e-3
WINDOW = (2.5, 10.0)
#: 10 um on the measured slider position only (rad, rad, rad, m).
NOISE = (0.0, 0.0, 0.0, 1e-5)
#: The Monte Carlo: seed, number of plants, range of each factor on the nominal value.
MC_SEED = 424242
MC_PLANTS = 100
MC_RANGE = (0.7, 1.3)
#: The parameters drawn per Monte Carlo plant, in the order of the draws.
MC_PARAMS = ("m1", "m2", "m3", "izz1", "izz2", "izz3")
#: Targets of the hybrid: RMS e4 on every held-out reference, m; force limit, N; chattering on
#: the nominal plant with 10 um slider noise, N/s.
TARGET_RMS_E4 = 0.2e-3
TARGET_MAX_FORCE = 40.0
TARGET_CHATTERING = 1000.0


@dataclass(frozen=True)
class Case:
    """One case of the study: a reference on a true plant (controllers on the nominal one)."""

    key: str
    description: str
    reference: Any
    plant: sc.SliderCrank


def held_out() -> list[Case]:
    """H1-H7 of ``slidercrank.training.held_out`` (the one definition, which the training's
    reference family avoids), on the nominal plant."""
    nom = sc.SliderCrank()
    return [Case(m.name, m.describe(), m.reference, nom) for m in training.held_out(T_FINAL)]


def plants() -> list[Case]:
    """N0 (the nominal plant) and P1-P4: the paper's reference on off-nominal plants."""
    nom = sc.SliderCrank()
    ref = sc.Sine()
    return [
        Case("N0", "nominal plant (fairness criterion)", ref, nom),
        Case("P1", "0.7x masses and inertias", ref, nom.scaled_inertia(0.7)),
        Case("P2", "1.3x masses and inertias", ref, nom.scaled_inertia(1.3)),
        Case("P3", "1.5x masses and inertias", ref, nom.scaled_inertia(1.5)),
        Case("P4", "connecting rod 5% longer (l2, lc2 x1.05)", ref,
             nom.replace(l2=1.05 * nom.l2, lc2=1.05 * nom.lc2)),
    ]  # fmt: skip


def monte_carlo_plants(n: int = MC_PLANTS, seed: int = MC_SEED) -> list[sc.SliderCrank]:
    """``n`` plants, each of ``MC_PARAMS`` drawn independently in ``MC_RANGE`` x nominal (one
    row of draws per plant, in that order)."""
    nom = sc.SliderCrank()
    f = np.random.default_rng(seed).uniform(*MC_RANGE, size=(n, len(MC_PARAMS)))
    return [
        nom.replace(**{p: float(k) * getattr(nom, p) for p, k in zip(MC_PARAMS, row, strict=True)})
        for row in f
    ]


def _scenario(controller: Any, case: Case, noisy: bool) -> dict[str, Any]:
    return {
        "controller": controller,
        "t_final": T_FINAL,
        "dt": DT,
        "reference": case.reference,
        "plant": case.plant,
        "nominal": sc.SliderCrank(),
        "window": WINDOW,
        "noise_std": list(NOISE) if noisy else 0.0,
        "seed": 0,
        "label": f"{case.key}/{'noisy' if noisy else 'clean'}",
    }


@dataclass
class Row:
    """The metrics of one case and controller."""

    rms_e4: float
    max_force: float
    chattering: float
    status: str


def _metrics(r: sc.SimulationResult) -> tuple[float, float]:
    if not r.completed:
        return math.inf, r.metrics.get("max_force", math.nan)
    return r.metrics["rms_e4"], r.metrics["max_force"]


@dataclass
class Study:
    """The study's results: ``rows[case key][controller]``, the Monte Carlo per controller."""

    cases: list[Case]
    controllers: tuple[str, ...]
    rows: dict[str, dict[str, Row]] = field(default_factory=dict)
    mc_rms: dict[str, np.ndarray] = field(default_factory=dict)
    mc_diverged: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    def mc_median(self, c: str) -> float:
        return float(np.median(self.mc_rms[c]))

    def mc_worst(self, c: str) -> float:
        return float(np.max(self.mc_rms[c]))


def run(
    controllers: Sequence[Any] = CONTROLLERS,
    cases: Sequence[Case] | None = None,
    mc: int = MC_PLANTS,
    names: Sequence[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Study:
    """Runs the study (``controllers``: names or configs; ``names`` labels them, by default
    their kind; ``mc = 0``: no Monte Carlo). Every run of one call is one native batch."""
    cases = list(held_out() + plants()) if cases is None else list(cases)
    labels = tuple(names) if names is not None else tuple(
        c if isinstance(c, str) else str(getattr(c, "kind", c)) for c in controllers
    )  # fmt: skip
    t0 = time.perf_counter()
    specs = []
    for case in cases:
        for c in controllers:
            specs += [_scenario(c, case, False), _scenario(c, case, True)]
    mc_case = [Case(f"MC{i}", "", sc.Sine(), p) for i, p in enumerate(monte_carlo_plants(mc))]
    for case in mc_case:
        for c in controllers:
            specs.append(_scenario(c, case, False))
    if progress is not None:
        progress(f"{len(specs)} runs of {T_FINAL:g} s")
    results = iter(sc.simulate_many(specs))
    study = Study(cases, labels)
    for case in cases:
        study.rows[case.key] = {}
        for name in labels:
            clean, noisy = next(results), next(results)
            rms, fmax = _metrics(clean)
            chat = noisy.metrics["chattering"] if noisy.completed else math.inf
            study.rows[case.key][name] = Row(rms, fmax, chat, clean.status)
    rms_mc: dict[str, list[float]] = {n: [] for n in labels}
    for _ in mc_case:
        for name in labels:
            rms_mc[name].append(_metrics(next(results))[0])
    for name in labels:
        v = np.asarray(rms_mc[name])
        study.mc_rms[name] = v
        study.mc_diverged[name] = int(np.sum(~np.isfinite(v)))
    study.seconds = time.perf_counter() - t0
    return study


def _mm(x: float) -> str:
    return "diverged" if not math.isfinite(x) else f"{1e3 * x:.4f}"


def table_md(study: Study) -> str:
    """The study as Markdown: one row per case (RMS e4 mm / max |F1| N / chattering N/s with
    10 um slider noise per controller), then the Monte Carlo."""
    cs = study.controllers
    head = "| case | " + " | ".join(f"{c} RMS e4 [mm] / max F1 [N] / chat. [N/s]" for c in cs)
    lines = [head + " |", "|---" * (len(cs) + 1) + "|"]
    for case in study.cases:
        cells = []
        for c in cs:
            r = study.rows[case.key][c]
            cells.append(f"{_mm(r.rms_e4)} / {r.max_force:.1f} / {r.chattering:.0f}")
        lines.append(f"| {case.key} {case.description} | " + " | ".join(cells) + " |")
    if any(len(v) for v in study.mc_rms.values()):
        n = len(study.mc_rms[cs[0]])
        cells = [
            f"median {_mm(study.mc_median(c))}, worst {_mm(study.mc_worst(c))}, "
            f"diverged {study.mc_diverged[c]}"
            for c in cs
        ]
        lines.append(
            f"| MC {n} plants, masses and inertias U[0.7, 1.3] x nominal (seed {MC_SEED}) | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


_NUMBER_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def _count(n: int) -> str:
    return _NUMBER_WORDS[n] if n < len(_NUMBER_WORDS) else str(n)


def comparison(study: Study, first: str = "hybrid", second: str = "wnn") -> str:
    """The sentence that says on which held-out references ``second`` tracks better than
    ``first`` (lower noise-free RMS e4), written from the same rows as the table, so that the
    claim cannot drift from the numbers."""
    keys = [c.key for c in study.cases if c.key.startswith("H")]
    better = [k for k in keys if study.rows[k][second].rms_e4 < study.rows[k][first].rms_e4]
    ahead = [k for k in keys if k not in better]
    names = {"hybrid": "the hybrid", "wnn": "the WNN", "pid": "the PID"}
    a, b = names.get(first, first), names.get(second, second)
    n = len(keys)

    def listed(ks: list[str]) -> str:
        return f" ({', '.join(ks)})" if ks else ""

    return (
        f"On {_count(len(better))} of the {_count(n)} held-out references{listed(better)} "
        f"{b} tracks better than {a} (lower RMS e4); {a} is ahead on "
        f"{_count(len(ahead))}{listed(ahead)}."
    )


def targets(study: Study, hybrid: str = "hybrid") -> list[tuple[str, bool]]:
    """The targets of the hybrid (description, met)."""
    h = study.rows
    out: list[tuple[str, bool]] = []
    for case in study.cases:
        if case.key.startswith("H"):
            r = h[case.key][hybrid]
            out.append((
                f"{case.key}: RMS e4 {_mm(r.rms_e4)} mm <= 0.2 mm, "
                f"max F1 {r.max_force:.1f} N <= 40 N",
                r.rms_e4 <= TARGET_RMS_E4 and r.max_force <= TARGET_MAX_FORCE + 1e-9,
            ))  # fmt: skip
    if "N0" in h:
        r = h["N0"][hybrid]
        out.append((
            f"N0: chattering with 10 um noise {r.chattering:.0f} N/s <= 1000 N/s, "
            f"max F1 {r.max_force:.1f} N <= 40 N",
            r.chattering <= TARGET_CHATTERING and r.max_force <= TARGET_MAX_FORCE + 1e-9,
        ))  # fmt: skip
    others = [c for c in study.controllers if c != hybrid]
    for key in ("P2", "P3"):
        if key in h:
            v = h[key][hybrid].rms_e4
            best = min(h[key][c].rms_e4 for c in others)
            out.append((f"{key}: hybrid {_mm(v)} mm < best other {_mm(best)} mm", v < best))
    if len(study.mc_rms.get(hybrid, ())):
        for what, f in (("median", Study.mc_median), ("worst", Study.mc_worst)):
            v = f(study, hybrid)
            best = min(f(study, c) for c in others)
            out.append((f"MC {what}: hybrid {_mm(v)} mm < best other {_mm(best)} mm", v < best))
        out.append((f"MC: hybrid diverged {study.mc_diverged[hybrid]} = 0",
                    study.mc_diverged[hybrid] == 0))  # fmt: skip
    return out


def figure(study: Study, path: Path) -> Path:
    """The study as one figure: RMS e4 per case and controller (held-out references and
    off-nominal plants), and the Monte Carlo's distribution of RMS e4 per controller (its
    empirical CDF; diverged runs at the top, off scale)."""
    from slidercrank import figures

    cs = study.controllers
    with figures.style():
        fig, (a1, a2) = figures.new_figure(1, 2, height=3.0, width_ratios=[2.2, 1.0])
        keys = [c.key for c in study.cases]
        x = np.arange(len(keys))
        w = 0.8 / len(cs)
        for i, c in enumerate(cs):
            v = [1e3 * study.rows[k][c].rms_e4 for k in keys]
            a1.bar(x + (i - (len(cs) - 1) / 2) * w, v, w, color=figures.color(c),
                   label=figures.LABELS.get(c, c))  # fmt: skip
        a1.set_yscale("log")
        a1.set_xticks(x, keys)
        a1.axhline(1e3 * TARGET_RMS_E4, color="0.3", lw=0.7, ls=":", label="target 0.2 mm")
        a1.set_ylabel("RMS e4 [mm] over [2.5, 10] s")
        a1.set_title("held-out references (H) and off-nominal plants (N0, P)", loc="left")
        a1.legend(ncols=2)
        for c in cs:
            v = np.sort(1e3 * study.mc_rms.get(c, np.array([])))
            if v.size:
                a2.step(v, np.arange(1, v.size + 1) / v.size, where="post",
                        color=figures.color(c), label=figures.LABELS.get(c, c))  # fmt: skip
        a2.set_xscale("log")
        a2.set_xlabel("RMS e4 [mm]")
        a2.set_ylabel("fraction of plants")
        n = len(study.mc_rms.get(cs[0], ()))
        a2.set_title(f"Monte Carlo: {n} plants, U[0.7, 1.3] x nominal", loc="left")
        return figures.save(fig, path)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Generalization study of the tuned controllers.")
    p.add_argument("--out", type=Path, help="write the Markdown table (and targets) here")
    p.add_argument("--mc", type=int, default=MC_PLANTS, help="Monte Carlo plants (0: none)")
    p.add_argument("--fig", type=Path, help="write the study's figure (PNG) here")
    p.add_argument("--check", action=argparse.BooleanOptionalAction, default=True,
                   help="exit with status 1 when a target is missed (default)")  # fmt: skip
    args = p.parse_args(argv)
    if args.mc < 0:
        p.error(f"--mc must be >= 0, got {args.mc}")
    study = run(mc=args.mc, progress=lambda s: print(s, file=sys.stderr))
    md = table_md(study)
    tg = targets(study)
    text = "\n".join(
        [md, "", comparison(study), "", "Targets of the tuned hybrid:", "",
         *[f"- [{'x' if ok else ' '}] {d}" for d, ok in tg],
         "", f"({study.seconds:.1f} s, {time.strftime('%Y-%m-%d', time.gmtime())})", ""]
    )  # fmt: skip
    print(text)
    if args.out is not None:
        args.out.write_text(text)
    if args.fig is not None:
        print(f"wrote {figure(study, args.fig)}")
    return 0 if all(ok for _, ok in tg) or not args.check else 1


if __name__ == "__main__":
    # (No SystemExit on success, so that the documentation's gallery can run the file.)
    if status := main():
        sys.exit(status)
