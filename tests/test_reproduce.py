"""The reproduction command with a short horizon: files exist, the table has the right rows,
numbers are finite (for the runs that complete)."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest

from slidercrank.cli import main
from slidercrank.reproduce import (
    CONTROLLERS,
    PLANT_TEXT,
    PLANTS,
    POOR_TRACKING_RMS_E4,
    reproduce,
)

LABELS = dict(CONTROLLERS)


def _poor_tracking(head: str, rms_mm: float) -> str:
    """The statement of reproduce.py on a completed run with RMS e4 above the bound."""
    return (
        f"{head} completed but tracks with RMS e4 = {rms_mm:.1f} mm (poor tracking: above 10 mm)."
    )


def _check_outputs(out: Path, presets: list[str]) -> list[dict[str, str]]:
    for p in presets:
        for plant, _ in PLANTS:
            for fig in ("fig4_tracking_error", "fig5_slider", "fig6_force", "fig7_crank_angle"):
                f = out / f"{fig}_{p}_{plant}.png"
                assert f.is_file() and f.stat().st_size > 10_000, f
        f = out / f"summary_{p}.png"
        assert f.is_file() and f.stat().st_size > 50_000, f
    # The animation of the hybrid on the nominal plant, and a still of it.
    shown = "tuned" if "tuned" in presets else presets[0]
    for name in (f"hybrid_{shown}_nominal.gif", f"hybrid_{shown}_nominal_frame.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 10_000, name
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
    status = main(["reproduce", "--preset", "both", "--t-final", "4", "--out", str(tmp_path)])
    assert status == 0
    rows = _check_outputs(tmp_path, ["paper", "tuned"])
    out = capsys.readouterr().out
    assert "(paper)" in out and "(tuned)" in out
    # The statement lines (not the table's status column): a run that did not complete says
    # so with its time, a completed run that tracks poorly says so with its RMS e4.
    md = (tmp_path / "metrics.md").read_text()
    md_lines = set(md.splitlines())
    out_lines = set(out.splitlines())
    kinds = []
    for r in rows:
        head = f"preset '{r['preset']}', {r['plant']} plant: {LABELS[r['controller']]}"
        said = [x for x in md_lines if x.startswith(f"- {head} ")]
        rms_mm = float(r["rms_e4_mm"])
        if r["status"] != "completed":
            assert r["status"] in ("diverged", "plant_failed"), r
            verb = "diverged" if r["status"] == "diverged" else "plant integration failed"
            pattern = rf"- {re.escape(head)} {verb} at t = (\d+\.\d{{3}}) s(: .*)?\."
            found = [m for x in said if (m := re.fullmatch(pattern, x))]
            assert len(found) == 1, (r, said)
            assert 0 < float(found[0].group(1)) < 4.0, found[0].group(0)
            assert found[0].group(0)[2:] in out_lines
            kinds.append("stopped")
        elif rms_mm > 1e3 * POOR_TRACKING_RMS_E4:
            line = _poor_tracking(head, rms_mm)
            assert f"- {line}" in md_lines, (r, said)
            assert line in out_lines
            kinds.append("poor")
        else:
            assert not any("tracks with RMS e4" in x or "diverged" in x for x in said), said
    # With the paper preset, 4 s are enough for both (docs/results.md: divergence from 2.8 s on, and
    # errors of tens of mm before it), so neither branch above is vacuous.
    assert "stopped" in kinds and "poor" in kinds, kinds


def test_reproduce_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="preset"):
        reproduce(tmp_path, "best")
    with pytest.raises(ValueError, match="t_final"):
        reproduce(tmp_path, "tuned", t_final=-1.0)
    assert main(["reproduce", "--t-final", "-1", "--out", str(tmp_path)]) == 2


def test_reproduce_paper_reports_the_run_that_completes_but_tracks_badly(tmp_path: Path) -> None:
    # docs/results.md: with the paper preset the WNN on the heavier plant is the one run that
    # does not diverge, and it tracks with about 0.23 m RMS error.
    rep = reproduce(tmp_path, "paper", dpi=20, quiet=True)
    wnn = rep.results[("paper", "heavy", "wnn")]
    assert wnn.completed, wnn.message
    rms_mm = 1e3 * wnn.metrics["rms_e4"]
    assert rms_mm > 100.0
    head = f"preset 'paper', heavy plant: {LABELS['wnn']}"
    assert _poor_tracking(head, rms_mm) in rep.statements, rep.statements
    # Every other paper run on the nominal and heavy plants stopped, and says so; on the
    # disturbed plant every run that stopped says so too.
    for (_, plant, c), r in rep.results.items():
        if plant == "disturbed":
            if not r.completed:
                assert f"preset 'paper', {plant} plant: {LABELS[c]} {r.message}." in rep.statements
            continue
        if (plant, c) != ("heavy", "wnn"):
            assert r.status == "diverged", (plant, c)
            assert f"preset 'paper', {plant} plant: {LABELS[c]} {r.message}." in rep.statements
    assert not any("every run completed" in x for x in rep.statements)


def test_reproduce_tuned_poor_tracking_bound(tmp_path: Path) -> None:
    # The tuned runs all stay below the bound (the paper-form computed torque, the worst, at
    # about 7 mm): no poor-tracking statement, and the bound is 10 mm.
    assert POOR_TRACKING_RMS_E4 == 10e-3
    # (On the nominal and heavy plants; on the disturbed plant the paper-form computed torque
    # needs longer than 3 s to come below it: 7.9 mm over [2.5, 10] s.)
    rep = reproduce(tmp_path, "tuned", t_final=3.0, dpi=20, quiet=True)
    undisturbed = {k: r for k, r in rep.results.items() if k[1] != "disturbed"}
    assert all(r.metrics["rms_e4"] <= POOR_TRACKING_RMS_E4 for r in undisturbed.values())
    assert not any(
        "tracks with RMS e4" in x and "disturbed plant" not in x for x in rep.statements
    ), rep.statements
    # Every tuned controller is held to the common 40 N limit.
    assert all(np.max(np.abs(r.force)) <= 40.0 + 1e-9 for r in rep.results.values())


@pytest.mark.parametrize("argv", [["reproduce", "--help"], ["--help"]])
def test_help_shows_percent_signs_once(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "%%" not in out
    if argv[0] == "reproduce":
        # Every plant of the reproduction, the disturbed one included, as the figures name it.
        for plant, _ in PLANTS:
            assert f"{plant} ({PLANT_TEXT[plant]})" in out
        assert "one row per preset, plant and controller" in out
