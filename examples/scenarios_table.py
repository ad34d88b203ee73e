"""The user scenarios of docs/closed-loop.md, every tuned controller on each: RMS and max e4
and max |F1|, as a Markdown table.

    .venv/bin/python examples/scenarios_table.py

Runs the same scenarios as tests/test_scenarios.py, 10 s each at 1 kHz, metrics over the
default window [2.5, 10] s (the point-to-point move: [0.5, 3] s), on the nominal plant with
the tuned presets (40 N limit).
"""

from __future__ import annotations

import numpy as np

import slidercrank as sc
from slidercrank.simulate import CONTROLLERS

T = 10.0
GRID = np.arange(0.0, T + 1e-9, 0.05)
SCENARIOS: dict[str, dict[str, object]] = {
    "paper sine 0.3 + 0.3 sin(2.5133 t)": {"reference": sc.Sine()},
    "sine 0.3 + 0.1 sin(1.5 t)": {"reference": sc.Sine(offset=0.3, amplitude=0.1, omega=1.5)},
    # The move is over at 2 s: measured over [0.5, 3] s, the move and its settling.
    "point-to-point 0.1 -> 0.5 m in 1.5 s (at 0.5 s), window [0.5, 3] s": {
        "reference": sc.PointToPoint(start=0.1, end=0.5, t_start=0.5, duration=1.5),
        "window": (0.5, 3.0),
    },
    "multi-sine 0.3 + 0.08/0.04/0.02 m at 1.0/2.3/4.1 rad/s": {
        "reference": sc.MultiSine(
            offset=0.3, amplitudes=[0.08, 0.04, 0.02], omegas=[1.0, 2.3, 4.1], phases=[0, 1, 2]
        )
    },
    "sampled table 0.3 + 0.1 sin^3(0.9 t), 50 ms grid": {
        "reference": sc.SampledReference(GRID, 0.3 + 0.1 * np.sin(0.9 * GRID) ** 3)
    },
    "paper sine, friction 0.02 + Coulomb 0.05 + load 0.1 N m + +-2 N square force": {
        "reference": sc.Sine(),
        "friction": 0.02,
        "coulomb": 0.05,
        "load_torque": 0.1,
        "disturbance_force": 2.0 * np.sign(np.sin(2.0 * np.arange(int(T * 1000)) * 1e-3)),
    },
}


def main() -> None:
    controllers = CONTROLLERS
    runs = [{"controller": c, "t_final": T, **kw} for kw in SCENARIOS.values() for c in controllers]
    results = iter(sc.simulate_many(runs))
    print("| scenario | controller | status | RMS e4 [mm] | max e4 [mm] | max F1 [N] |")
    print("|---|---|---|---|---|---|")
    for name in SCENARIOS:
        for c in controllers:
            r = next(results)
            m = r.metrics
            print(
                f"| {name} | {c} | {r.status} | {1e3 * m['rms_e4']:.4f} | "
                f"{1e3 * m['max_e4']:.4f} | {m['max_force']:.2f} |"
            )


if __name__ == "__main__":
    main()
