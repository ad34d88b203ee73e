"""Re-tunes the tuned baselines under the common 40 N actuator limit by the criterion of
docs/tuning.md: (1) peak force <= 40 N on the nominal plant (the limit itself), (2) chattering
<= 1000 N/s with 10 um Gaussian noise on the measured slider position (seed 0), (3) then the
smallest noise-free RMS e4 on the nominal plant (10 s, window [2.5, 10] s, observer
velocities). Prints, per controller, the preset's gains and the best grid point.

    .venv/bin/python examples/retune_baselines.py
"""

from __future__ import annotations

import itertools
from typing import Any

import slidercrank as sc

GRIDS: dict[str, dict[str, list[float]]] = {
    "pid": {"kp": [12288.0, 24576.0, 49152.0, 98304.0], "ki": [131072.0, 524288.0, 2097152.0],
            "kd": [768.0, 1536.0, 3072.0]},
    "computed_torque": {"kp": [900.0, 1600.0, 2500.0, 3600.0], "kv": [60.0, 80.0, 110.0, 150.0]},
    "computed_torque_full": {"kp": [1600.0, 2500.0, 3600.0], "kv": [80.0, 100.0, 120.0]},
    "wnn": {"lambda": [20.0, 40.0, 60.0], "kd": [10.0, 20.0, 40.0]},
}  # fmt: skip
NOISE = [0.0, 0.0, 0.0, 1e-5]


def score(kind: str, gains: dict[str, float]) -> tuple[float, float, float, str]:
    cfg: dict[str, Any] = {"kind": kind, **gains}
    clean, noisy = sc.simulate_many(
        [{"controller": cfg, "t_final": 10.0}, {"controller": cfg, "noise_std": NOISE}]
    )
    status = clean.status if clean.completed else clean.message
    return (
        clean.metrics["rms_e4"] if clean.completed else float("inf"),
        clean.metrics["max_force"],
        noisy.metrics["chattering"] if noisy.completed else float("inf"),
        status,
    )


def main() -> None:
    for kind, grid in GRIDS.items():
        base = score(kind, {})
        print(f"{kind}: preset gains: RMS e4 {1e3 * base[0]:.4f} mm, max F1 {base[1]:.2f} N, "
              f"chattering {base[2]:.0f} N/s ({base[3]})")  # fmt: skip
        best: tuple[float, dict[str, float], tuple[float, float, float, str]] | None = None
        names = list(grid)
        for values in itertools.product(*grid.values()):
            g = dict(zip(names, values, strict=True))
            s = score(kind, g)
            if s[2] <= 1000.0 and (best is None or s[0] < best[0]):
                best = (s[0], g, s)
        if best is not None:
            _, g, s = best
            print(f"  best under the criterion: {g}: RMS e4 {1e3 * s[0]:.4f} mm, "
                  f"max F1 {s[1]:.2f} N, chattering {s[2]:.0f} N/s")  # fmt: skip
        else:
            print("  no grid point meets the chattering bound")


if __name__ == "__main__":
    main()
