"""The examples run: a shortened run of each, with what it must show asserted."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_train_your_own_quick(tmp_path: Path) -> None:
    ex = load("train_your_own")
    out = tmp_path / "fig.png"
    r = ex.main(["--quick", "--out", str(out), "--no-progress"])
    assert out.exists() and out.stat().st_size > 10_000
    assert np.all(np.isfinite(r["loss"])) and r["loss"][-1] < r["loss"][0]
    # The trained network fits the teacher on unseen plants better than the untrained one.
    assert r["trained_rms_N"] < 0.5 * r["untrained_rms_N"]
    for name, row in r["table"].items():
        assert all(math.isfinite(v) for v in row.values()), name
        assert row["max_force_N"] <= 40.0 + 1e-9, name
    # The hybrid with the network trained here tracks the duty cycle on the 1.2x plant:
    # within 0.2 mm RMS (the held-out target of the tuned hybrid) and 1 mm at worst.
    own = r["table"][r["own"]]
    assert own["rms_e4_mm"] < 0.2 and own["max_e4_mm"] < 1.0, own
    # ... and ahead of both tuned baselines there (measured 0.11 against 0.15 and 0.14 mm).
    assert own["rms_e4_mm"] < min(r["table"]["WNN"]["rms_e4_mm"], r["table"]["PID"]["rms_e4_mm"])
