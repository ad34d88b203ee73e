"""
The paper's numerical example
=============================

The reproduction of the paper's section 5: the hybrid SRWNN + sliding-mode controller, the
paper-form computed torque, Wai's WNN and the full model-based computed torque track
``a_d(t) = 0.3 sin(2.5133 t) + 0.3`` m on the nominal plant, on a plant 30% heavier than the
controllers' model and on a plant with friction and a load torque. Writes figures 4-7 (Fig. 5
with one panel per controller and the reference on top), a one-page summary, ``metrics.md``
and an animation of the hybrid::

    .venv/bin/python examples/reproduction.py [--out results/reproduction] [--t-final 10]

``make demo`` runs the full-length reproduction of both presets
(``slidercrank reproduce --preset both --out results``); the documentation's gallery runs
this example with ``--t-final 3 --dpi 100`` to stay quick (metrics then over [1.5, 3] s).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import slidercrank as sc


def main(argv: Sequence[str] | None = None) -> sc.Reproduction:
    p = argparse.ArgumentParser(description="The paper's numerical example, reproduced.")
    p.add_argument("--out", type=Path, default=Path("results/reproduction"))
    p.add_argument("--t-final", type=float, default=10.0)
    p.add_argument("--dpi", type=int, default=300, help="resolution of the figures")
    args = p.parse_args(argv)
    rep = sc.reproduce(args.out, "tuned", t_final=args.t_final, dpi=args.dpi)
    print(f"\n{sum(t.passed for t in rep.targets)} of {len(rep.targets)} targets met")
    return rep


if __name__ == "__main__":
    main()
