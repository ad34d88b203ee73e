"""
A sweep: how heavy can the plant get?
=====================================

``sc.sweep`` runs the tuned hybrid and the tuned WNN over a grid of slider masses of the true
plant (the controllers keep the nominal model), each at a few seeded draws of the
measurement noise, in one parallel native batch, and returns a pandas table. The figure is
RMS e4 and peak force against the slider's mass::

    .venv/bin/python examples/sweep.py [--out results/sweep] [--t-final 10] [--draws 3]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import slidercrank as sc
from slidercrank import figures

MASSES = (0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)


def main(argv: Sequence[str] | None = None) -> object:
    p = argparse.ArgumentParser(description="The tuned controllers over the slider's mass.")
    p.add_argument("--out", type=Path, default=Path("results/sweep"))
    p.add_argument("--t-final", type=float, default=10.0)
    p.add_argument("--draws", type=int, default=3)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    window = (min(2.5, args.t_final / 2), args.t_final)
    table, _, _ = sc.sweep(
        {"t_final": args.t_final, "window": window, "noise_std": [0, 0, 0, 1e-5]},
        grid={"controller": ["hybrid", "wnn"], "plant.m3": list(MASSES)},
        samples={"seed": (0, 10_000)},
        n_samples=args.draws,
        seed=7,
        keep_results=False,
    )
    summary = table.groupby(["controller", "plant.m3"])[["rms_e4", "max_force"]].median()
    print(summary.to_string(float_format=lambda x: f"{x:.4g}"))
    with figures.style():
        fig, (a1, a2) = figures.new_figure(1, 2, height=2.6)
        for c in ("hybrid", "wnn"):
            s = summary.loc[c]
            m = np.asarray(s.index, dtype=float)
            a1.semilogy(m, 1e3 * s["rms_e4"], "o-", color=figures.color(c), label=figures.LABELS[c])
            a2.plot(m, s["max_force"], "o-", color=figures.color(c), label=figures.LABELS[c])
        a1.set_xlabel("slider mass m3 of the true plant [kg] (model: 1 kg)")
        a1.set_ylabel("median RMS e4 [mm]")
        a2.set_xlabel("slider mass m3 [kg]")
        a2.set_ylabel("median max |F1| [N]")
        a2.axhline(40.0, color="0.5", lw=0.6, ls=":")
        a1.legend()
        figures.save(fig, args.out / "sweep.png")
    return table


if __name__ == "__main__":
    main()
