"""The reproduction command with a short horizon: files exist, the table has the right rows,
numbers are finite (for the runs that complete)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from slidercrank.cli import main
from slidercrank.reproduce import CONTROLLERS, PLANTS, reproduce


def _check_outputs(out: Path, presets: list[str]) -> list[dict[str, str]]:
    for p in presets:
        for plant, _ in PLANTS:
            for fig in ("fig4_tracking_error", "fig5_slider", "fig6_force", "fig7_crank_angle"):
                f = out / f"{fig}_{p}_{plant}.png"
                assert f.is_file() and f.stat().st_size > 10_000, f
    with (out / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    expected = [(p, plant, c) for p in presets for plant, _ in PLANTS for c, _ in CONTROLLERS]
    assert [(r["preset"], r["plant"], r["controller"]) for r in rows] == expected
    md = (out / "metrics.md").read_text()
    assert md.count("\n| ") == len(expected) + 1  # header + one row each
    assert "## Targets" in md
    return rows


def test_reproduce_tuned_short(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rep = reproduce(tmp_path, "tuned", t_final=3.0)
    rows = _check_outputs(tmp_path, ["tuned"])
    for r in rows:
        assert r["status"] == "completed", r
        for k, v in r.items():
            if k not in ("preset", "plant", "controller", "status"):
                assert math.isfinite(float(v)), (k, v)
    assert len(rep.targets) == 8
    out = capsys.readouterr().out
    assert "rms_e4_mm" in out and "target" in out


def test_reproduce_cli_both(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["reproduce", "--preset", "both", "--t-final", "3", "--out", str(tmp_path)])
    assert status == 0
    rows = _check_outputs(tmp_path, ["paper", "tuned"])
    # A paper-preset run that did not complete says so in the table and in the text.
    md = (tmp_path / "metrics.md").read_text()
    for r in rows:
        if r["status"] != "completed":
            assert r["status"] in ("diverged", "plant_failed")
            assert "diverged" in md or "failed" in md
    out = capsys.readouterr().out
    assert "(paper)" in out and "(tuned)" in out


def test_reproduce_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="preset"):
        reproduce(tmp_path, "best")
    with pytest.raises(ValueError, match="t_final"):
        reproduce(tmp_path, "tuned", t_final=-1.0)
    assert main(["reproduce", "--t-final", "-1", "--out", str(tmp_path)]) == 2
