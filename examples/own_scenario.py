"""
Your own scenario
=================

The tuned hybrid controller on a scenario of your own: a point-to-point duty cycle made of
two moves, sampled on a grid (``sc.SampledReference``), on a true plant 20% heavier than the
controller's model, with viscous friction, a load torque on the crank and a force pulse on
the slider, none of which the controller is told. Compared with the tuned PID. Writes the
record's figure (``res.plot()``) and an animation of the run (``res.animate()``)::

    .venv/bin/python examples/own_scenario.py [--out results/own_scenario] [--t-final 6]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import slidercrank as sc
from slidercrank import figures


def reference(t_final: float) -> sc.SampledReference:
    """0.1 m -> 0.45 m -> 0.2 m, smooth (cosine) moves of 1.2 s with dwells between."""
    t = np.arange(0.0, t_final + 1e-9, 0.01)
    a = np.full_like(t, 0.1)
    for start, a0, a1 in ((0.5, 0.1, 0.45), (3.0, 0.45, 0.2)):
        s = np.clip((t - start) / 1.2, 0.0, 1.0)
        a = np.where(t >= start, a0 + (a1 - a0) * 0.5 * (1 - np.cos(np.pi * s)), a)
    return sc.SampledReference(t, a)


def main(argv: Sequence[str] | None = None) -> dict[str, sc.SimulationResult]:
    p = argparse.ArgumentParser(description="The hybrid on a scenario of your own.")
    p.add_argument("--out", type=Path, default=Path("results/own_scenario"))
    p.add_argument("--t-final", type=float, default=6.0)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    plant = sc.SliderCrank().scaled_inertia(1.2)
    n = round(args.t_final / 1e-3)
    pulse = np.where((np.arange(n) >= 2000) & (np.arange(n) < 2300), 5.0, 0.0)  # 5 N, 0.3 s
    common = {
        "reference": reference(args.t_final),
        "t_final": args.t_final,
        "plant": plant,
        "friction": 0.02,
        "load_torque": 0.1,
        "disturbance_force": pulse,
        "window": (0.5, args.t_final),
    }
    runs = {c: sc.simulate(c, **common) for c in ("hybrid", "pid")}
    for name, r in runs.items():
        m = r.metrics
        print(f"{name:7s} RMS e4 {1e3 * m['rms_e4']:.3f} mm, max |e4| {1e3 * m['max_e4']:.3f} mm, "
              f"max |F1| {m['max_force']:.1f} N")  # fmt: skip
    with figures.style():
        fig, axes = figures.new_figure(3, 1, height=5.5, sharex=True)
        for r in runs.values():
            r.plot(list(axes))
        axes[0].set_title("hybrid and PID on the duty cycle, 1.2x plant, friction, load, pulse")
        figures.save(fig, args.out / "own_scenario.png")
    anim = runs["hybrid"].animate(args.out / "own_scenario.gif", mech=plant, fps=12, speed=2.0)
    print(f"animation: {anim.frames} frames of {anim.size[0]} x {anim.size[1]} px")
    return runs


if __name__ == "__main__":
    main()
