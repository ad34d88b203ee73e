"""
Your own mechanism: training a hybrid's network
================================================

Train a hybrid controller's network for a mechanism of your own, from Python, end to end.

    .venv/bin/python examples/train_your_own.py [--out results/train_your_own.png] [--quick]

A smaller slider-crank than the paper's (15 cm crank, 40 cm rod, lighter links, stroke 0.3 m)
runs a point-to-point duty cycle (0.06 -> 0.24 -> 0.06 m, 0.8 s moves, 0.3 s dwells):

1. teacher data: closed-loop runs of this mechanism under the model-based teacher along a few
   duty cycles, plants drawn over 0.8-1.3x the nominal masses and inertias, 10 um noise on the
   measured slider position, observer velocities (``sc.teacher_data``);
2. training: the tuned input spec's (5, 8) network from its untrained initial weights, Adam,
   with a progress bar (``sc.train``);
3. the hybrid controller with that network (``sc.HybridConfig(network=net, adapt=False)``,
   and with the tuned online adaptation, which on this mechanism chatters against the limit),
   against the tuned WNN and PID baselines and the hybrid with the shipped network, on a 1.2x
   plant the training did not draw, 40 N for every controller, the observer in the loop;
4. a figure (slider position, tracking error, force, training loss) saved to ``--out``.

``--quick`` is a shortened run (fewer and shorter runs, fewer epochs) for the tests. The full
run takes well under a minute.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import slidercrank as sc
from slidercrank import training

#: The mechanism: a smaller crank and rod than the paper's, lighter links (SI units). The
#: link inertias are those of uniform rods, m l^2 / 12.
MECH = sc.SliderCrank(
    l1=0.15,
    l2=0.40,
    lc1=0.075,
    lc2=0.20,
    m1=0.6,
    m2=0.6,
    m3=0.8,
    izz1=0.6 * 0.15**2 / 12,
    izz2=0.6 * 0.40**2 / 12,
)
#: The duty cycle the controllers are measured on.
CYCLE = ([0.06, 0.24, 0.06], 0.8, 0.3)
#: Duty cycles of the training runs (the measured one among them, and neighbours).
TRAIN_CYCLES = [
    ([0.06, 0.24, 0.06], 0.8, 0.3),
    ([0.05, 0.20, 0.10, 0.05], 0.7, 0.2),
    ([0.10, 0.25, 0.10], 1.0, 0.4),
    ([0.04, 0.15, 0.26, 0.04], 0.9, 0.1),
]
#: Mass and inertia factor of the test plant (not drawn in training).
TEST_PLANT = 1.2


def run(out: Path, quick: bool = False, progress: bool = True) -> dict[str, Any]:
    """Runs the example; returns the numbers it prints (see the module docstring)."""
    t_start = time.perf_counter()
    t_final = 4.0 if quick else 8.0
    reps = 1 if quick else 2
    cycles = TRAIN_CYCLES * reps
    refs = [training.duty_cycle(p, m, d, t_final=t_final) for p, m, d in cycles]
    x, y = sc.teacher_data(
        mech=MECH,
        reference=refs,
        runs=len(refs),
        t_final=t_final,
        inertia_range=(0.8, 1.3),
        noise_std=[0.0, 0.0, 0.0, 1e-5],
        seed=11,
    )
    # Validation: the measured cycle on other plants (another seed).
    xv, yv = sc.teacher_data(
        mech=MECH,
        reference=refs[0],
        runs=2,
        t_final=t_final,
        inertia_range=(0.8, 1.3),
        noise_std=[0.0, 0.0, 0.0, 1e-5],
        seed=12,
    )
    net = training.initial_network(seed=3)
    untrained = math.sqrt(2 * net.evaluate(xv, yv)) * 10.0
    # The tuned recipe's fit (Adam, decaying rate, every 5th sample): see training.fit.
    loss = training.fit(net, x, y, epochs=10 if quick else 40, lr=(1e-3, 1e-5), progress=progress)
    trained = math.sqrt(2 * net.evaluate(xv, yv)) * 10.0

    t_run = 2.0 * (CYCLE[1] + CYCLE[2]) * (1 if quick else 2)
    reference = training.duty_cycle(*CYCLE, t_final=t_run)
    plant = MECH.scaled_inertia(TEST_PLANT)
    common: dict[str, Any] = {
        "reference": reference,
        "plant": plant,
        "nominal": MECH,
        "t_final": t_run,
        "noise_std": [0.0, 0.0, 0.0, 1e-5],
        "window": (0.5, t_run),
    }
    # The network as trained, without online adaptation, and with the tuned adaptation law
    # (which was tuned with the shipped network on the paper's mechanism: on this one it
    # makes the loop chatter against the 40 N limit, see the table).
    own = "hybrid, own network, adaptation off"
    results = {
        own: sc.simulate(sc.HybridConfig(network=net, adapt=False), **common),
        "hybrid, own network, adaptation on": sc.simulate(sc.HybridConfig(network=net), **common),
        "hybrid, shipped network": sc.simulate("hybrid", **common),
        "WNN": sc.simulate("wnn", **common),
        "PID": sc.simulate("pid", **common),
    }
    table = {
        k: {
            "rms_e4_mm": 1e3 * float(r.metrics["rms_e4"]),
            "max_e4_mm": 1e3 * float(np.max(np.abs(r.e4[r.t >= 0.5]))),
            "max_force_N": float(np.max(np.abs(r.force))),
        }
        for k, r in results.items()
    }
    plotted = {k: r for k, r in results.items() if k != "hybrid, own network, adaptation on"}
    _figure(out, plotted, loss)
    return {
        "untrained_rms_N": untrained,
        "trained_rms_N": trained,
        "loss": loss,
        "table": table,
        "own": own,
        "seconds": time.perf_counter() - t_start,
        "figure": out,
    }


def _figure(out: Path, results: dict[str, sc.SimulationResult], loss: np.ndarray) -> None:
    from slidercrank import figures

    with figures.style():
        _draw(out, results, loss)


def _draw(out: Path, results: dict[str, sc.SimulationResult], loss: np.ndarray) -> None:
    from slidercrank import figures

    fig, ax = figures.new_figure(4, 1, height=8.0)
    first = next(iter(results.values()))
    ax[0].plot(first.t, first.reference[:, 0] * 1e3, label="reference a_d", **figures.REFERENCE)
    for name, r in results.items():
        ax[0].plot(r.t, r.q[:, 3] * 1e3, lw=1, label=name)
        ax[1].plot(r.t, r.e4 * 1e3, lw=1, label=name)
        ax[2].plot(r.t, r.force, lw=0.8, label=name)
    ax[0].set_ylabel("slider position a [mm]")
    ax[1].set_ylabel("tracking error e4 [mm]")
    ax[2].set_ylabel("force F1 [N]")
    for a in ax[:3]:
        a.set_xlabel("time t [s]")
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    ax[3].semilogy(np.arange(1, len(loss) + 1), np.sqrt(2 * loss) * 10.0)
    ax[3].set_xlabel("epoch")
    ax[3].set_ylabel("RMS fit error [N]")
    ax[3].grid(True, alpha=0.3)
    fig.suptitle(
        f"Own mechanism (l1 = {MECH.l1:g} m, l2 = {MECH.l2:g} m), duty cycle on a "
        f"{TEST_PLANT:g}x plant, 40 N"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    figures.save(fig, out)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """The command line; returns what :func:`run` returns."""
    p = argparse.ArgumentParser(description="Train a hybrid's network for your own mechanism.")
    p.add_argument("--out", default="results/train_your_own.png", help="the figure (PNG)")
    p.add_argument("--quick", action="store_true", help="a shortened run (for the tests)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    r = run(Path(args.out), quick=args.quick, progress=not args.no_progress)
    print(
        f"network fit on validation runs: RMS force error {r['untrained_rms_N']:.3f} N "
        f"untrained -> {r['trained_rms_N']:.3f} N trained"
    )
    print(f"{'controller':<40} {'RMS e4 [mm]':>12} {'max e4 [mm]':>12} {'max |F1| [N]':>13}")
    for k, v in r["table"].items():
        print(f"{k:<40} {v['rms_e4_mm']:12.4f} {v['max_e4_mm']:12.4f} {v['max_force_N']:13.2f}")
    print(f"wrote {r['figure']} ({r['seconds']:.1f} s)")
    return r


if __name__ == "__main__":
    main()
