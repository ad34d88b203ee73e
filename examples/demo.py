"""
The plant in open loop
======================

Open-loop demo of the slider-crank plant, using the Python API directly.

Runs the plant from the spec's initial state (slider at mid-stroke, moving as the paper's
reference does) under a sinusoidal slider force, prints a short summary and writes
``open_loop.png`` to the output folder (default ``results/``).

    python examples/demo.py [--out results] [--t-final 10]

``make demo`` runs the same scenario through the command line (``slidercrank demo``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import slidercrank as sc
from slidercrank import figures


def main() -> None:
    parser = argparse.ArgumentParser(description="The plant in open loop.")
    parser.add_argument("--out", default="results")
    parser.add_argument("--t-final", type=float, default=10.0)
    args = parser.parse_args()

    mech = sc.SliderCrank()  # Table 1 of the paper, masses 1 kg, horizontal plane
    dt = 1e-3  # the controller's sample time: the force is held for 1 ms
    t = np.arange(round(args.t_final / dt)) * dt
    force = 5.0 * np.sin(2.5133 * t)  # N

    res = sc.open_loop(force, dt, mech)  # adaptive Dormand-Prince between samples

    # The force is constant on each interval, so its work there is F_k (a[k+1] - a[k]).
    work = float(np.sum(res.force * np.diff(res.a)))
    print(f"{mech!r}")
    print(f"start: theta1 = {res.theta[0]:.4f} rad, a = {res.a[0]:.4f} m")
    print(f"end:   theta1 = {res.theta[-1]:.4f} rad, a = {res.a[-1]:.4f} m, t = {res.t[-1]:g} s")
    print(f"crank turns: {(res.theta[-1] - res.theta[0]) / (2 * np.pi):+.3f}")
    print(f"energy change {res.energy[-1] - res.energy[0]:.9f} J, work of F1 {work:.9f} J")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with figures.style():
        fig, axes = figures.new_figure(3, 1, height=6.0, sharex=True)
        res.plot(list(axes))
        figures.save(fig, out / "open_loop.png")
    print(f"wrote {out / 'open_loop.png'}")


if __name__ == "__main__":
    main()
