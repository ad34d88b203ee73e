"""The generalization targets of the tuned hybrid on a subset of the study
(``examples/generalization.py``): held-out references and the heavier plants."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import slidercrank as sc

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "generalization.py"


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("generalization", EXAMPLE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["generalization"] = mod
    spec.loader.exec_module(mod)
    return mod


gen = _load()


def test_cases_are_the_fixed_held_out_set() -> None:
    # The held-out set is fixed before training: its kinds and parameters must not drift.
    cases = {c.key: c for c in gen.held_out()}
    assert list(cases) == [f"H{i}" for i in range(1, 8)]
    assert cases["H1"].reference == sc.Sine(offset=0.3, amplitude=0.3, omega=3.1)
    assert cases["H3"].reference == sc.Sine(offset=0.2, amplitude=0.08, omega=4.5)
    assert isinstance(cases["H4"].reference, sc.SampledReference)
    assert isinstance(cases["H7"].reference, sc.MultiSine)
    # H5's duty cycle: from rest at 0.30 m, 0.9 s moves to 0.55, 0.05 and back, 0.3 s dwells.
    t = np.array([0.0, 0.9, 1.2, 2.1, 2.4, 3.3, 3.6])
    a = cases["H5"].reference.sample(t)["a"]
    np.testing.assert_allclose(a, [0.30, 0.55, 0.55, 0.05, 0.05, 0.30, 0.30], atol=1e-9)
    plants = {c.key: c.plant for c in gen.plants()}
    nom = sc.SliderCrank()
    assert plants["P3"] == nom.scaled_inertia(1.5)
    assert math.isclose(plants["P4"].l2, 1.05 * nom.l2)
    assert math.isclose(plants["P4"].lc2, 1.05 * nom.lc2)


def test_monte_carlo_plants_are_seeded_and_in_range() -> None:
    a, b = gen.monte_carlo_plants(5), gen.monte_carlo_plants(5)
    assert a == b
    nom = sc.SliderCrank()
    for p in a:
        for name in gen.MC_PARAMS:
            assert 0.7 <= getattr(p, name) / getattr(nom, name) <= 1.3
        assert p.l1 == nom.l1 and p.l2 == nom.l2
    # Independent draws: the six factors of a plant differ.
    assert len({round(a[0].m1, 12), round(a[0].m2, 12), round(a[0].izz3 / 0.18, 12)}) == 3


@pytest.fixture(scope="module")
def study() -> object:
    keys = {"H1", "H4", "H6", "P2", "P3"}
    cases = [c for c in gen.held_out() + gen.plants() if c.key in keys]
    return gen.run(cases=cases, mc=0)


@pytest.mark.parametrize("key", ["H1", "H4", "H6"])
def test_hybrid_tracks_held_out_references(study: object, key: str) -> None:
    r = study.rows[key]["hybrid"]  # type: ignore[attr-defined]
    assert r.status == "completed"
    assert r.rms_e4 <= gen.TARGET_RMS_E4, f"{key}: {1e3 * r.rms_e4:.4f} mm"
    assert r.max_force <= 40.0 + 1e-9


@pytest.mark.parametrize("key", ["P2", "P3"])
def test_hybrid_ahead_of_wnn_and_pid_on_heavier_plants(study: object, key: str) -> None:
    row = study.rows[key]  # type: ignore[attr-defined]
    h = row["hybrid"].rms_e4
    for other in ("wnn", "pid"):
        o = row[other].rms_e4
        assert h < o, f"{key}: hybrid {h:.3e} m vs {other} {o:.3e} m"
        assert row[other].max_force <= 40.0 + 1e-9


def test_table_and_targets_cover_every_case(study: object) -> None:
    md = gen.table_md(study)
    for key in ("H1", "H4", "H6", "P2", "P3"):
        assert f"| {key} " in md
    descriptions = [d for d, _ in gen.targets(study)]
    assert any(d.startswith("P3:") for d in descriptions)


def test_comparison_sentence_follows_the_rows(study: object) -> None:
    # The sentence is written from the rows: swap who leads on one reference and it follows.
    rows = study.rows  # type: ignore[attr-defined]
    wnn_better = [k for k in ("H1", "H4", "H6") if rows[k]["wnn"].rms_e4 < rows[k]["hybrid"].rms_e4]
    text = gen.comparison(study)
    assert text.startswith(f"On {gen._count(len(wnn_better))} of the three held-out references")
    for k in wnn_better:
        assert k in text.split(";")[0]
    h4 = rows["H4"]
    saved = h4["wnn"]
    h4["wnn"] = gen.Row(0.5 * h4["hybrid"].rms_e4, saved.max_force, saved.chattering, "completed")
    try:
        assert "H4" in gen.comparison(study).split(";")[0]
    finally:
        h4["wnn"] = saved
    assert ("H4" in gen.comparison(study).split(";")[0]) == ("H4" in wnn_better)
