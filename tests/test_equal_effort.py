"""The equal-effort study's command: its variants are settings of the schema, a small run writes
the table, the histories and the tuned configs, and the generator writes the tuned constants
(small budgets: seconds)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from slidercrank import equal_effort as ee
from slidercrank.tune import search_space

pytest.importorskip("optuna")


def test_every_variant_is_a_setting_of_the_schema() -> None:
    for v in ee.VARIANTS.values():
        cfg = v.base()  # the fixed settings pass the schema's checks
        assert cfg.kind == v.kind
        space = v.space()
        assert {"observer.wn", "observer.zeta"} <= set(space), v.name
        assert not set(v.fixed) & set(space), v.name
        assert not set(v.drop) & set(space), v.name
    # The main controllers search their whole schema space.
    for v in ee.MAIN:
        assert set(search_space(v.kind)) <= set(v.space())
    assert ee.VARIANTS["hybrid_integral"].space()["lambda_i"] == ee.LAMBDA_I_RANGE
    assert "rate_a" not in ee.VARIANTS["hybrid_frozen"].space()


def test_a_small_run_writes_the_table_histories_and_configs(tmp_path: Path) -> None:
    ev = ee.run(tmp_path, budget=2, only=["pid"], mc=2, log=lambda _s: None)
    assert set(ev) == {"pid"}
    row = ev["pid"]
    for key in ("N0", "P1", "P2", "P3", "P4", "D", "MS", "Q", "MCmed", "MCworst", "H1", "H7"):
        assert 0 < row[key] < 1.0, key
    assert row["MCworst"] >= row["MCmed"]
    hist = (tmp_path / "history_pid.csv").read_text().splitlines()
    assert hist[0].startswith("trial,value,best,feasible,")
    assert len(hist) == 3
    d = json.loads((tmp_path / "tuned" / "pid.json").read_text())
    assert d["budget"] == 2 and d["seed"] == ee.SEED
    assert set(d["settings"]) == {"kp", "ki", "kd"} and set(d["observer"]) == {"wn", "zeta"}
    table = (tmp_path / "table.md").read_text()
    assert "| N0: nominal plant |" in table and "hybrid" in table  # the verdict says it is missing
    assert (tmp_path / "history.png").stat().st_size > 0
    # A second run reuses the tuning (same config, no new history).
    before = (tmp_path / "tuned" / "pid.json").read_text()
    ee.run(tmp_path, budget=2, only=["pid"], mc=2, log=lambda _s: None)
    assert (tmp_path / "tuned" / "pid.json").read_text() == before


def _fake_tunings(out: Path, budget: int = 200) -> None:
    (out / "tuned").mkdir(parents=True)
    for v in ee.MAIN:
        first = sorted(search_space(v.kind))[0]
        d = {"settings": {first: 1.5}, "observer": {"wn": 60.0, "zeta": 0.9}, "value": 1e-4,
             "budget": budget, "seed": 1, "date": "2026-12-21"}  # fmt: skip
        (out / "tuned" / f"{v.name}.json").write_text(json.dumps(d))


def test_the_generator_writes_every_tuned_constant(tmp_path: Path) -> None:
    _fake_tunings(tmp_path)
    src = ee.rust_source(tmp_path, "the command")
    assert "`the command`" in src and "200 trials per controller, seed 1" in src
    assert "pub const PID_KD: f64 = 1.5;" in src
    assert "pub const HYBRID_OBSERVER_WN: f64 = 60.0;" in src
    assert src.count("pub const") == 3 * len(ee.MAIN)
    # Every constant documented.
    lines = src.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("pub const"):
            assert lines[i - 1].startswith("/// "), line
    # Tunings of another budget are not mixed in.
    other = tmp_path / "other"
    _fake_tunings(other)
    d = json.loads((other / "tuned" / "pid.json").read_text())
    d["budget"] = 100
    (other / "tuned" / "pid.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="differ"):
        ee.rust_source(other, "x")
    (other / "tuned" / "wnn.json").unlink()
    with pytest.raises(ValueError, match="wnn"):
        ee.rust_source(other, "x")
