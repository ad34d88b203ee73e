"""``sc.tune``: Optuna's seeded TPE over the Rust schema's search ranges, batches of trials
through the batch runner, a declared criterion (small budgets: seconds)."""

from __future__ import annotations

import concurrent.futures as cf
import math

import numpy as np
import pytest

import slidercrank as sc
from slidercrank.tune import INFEASIBLE_VALUE, search_space

pytest.importorskip("optuna")

REF = sc.Sine(amplitude=0.1, omega=1.5)


def test_the_search_space_comes_from_the_rust_schema() -> None:
    schema = sc._native.closed_loop_schema()
    pid = {s["name"]: s["search"] for s in schema["controllers"]["pid"]}
    assert pid["kp"] == (1e3, 1e6, True)
    assert search_space("pid") == {k: tuple(v) for k, v in pid.items()}
    for kind in ("hybrid", "smc", "computed_torque", "computed_torque_full", "wnn", "pid"):
        space = search_space(kind)
        assert space, kind
        assert all(lo < hi for lo, hi, _ in space.values())
    assert search_space("pid", ["kp", "observer.wn"])["observer.wn"] == (10.0, 300.0, True)
    assert search_space("pid", {"kp": (1.0, 2.0, False)}) == {"kp": (1.0, 2.0, False)}
    with pytest.raises(ValueError, match="lambda"):
        search_space("pid", ["lambda"])
    with pytest.raises(ValueError, match="search range"):
        search_space("hybrid", ["radius"])
    with pytest.raises(ValueError, match="low < high"):
        search_space("pid", {"kp": (2.0, 1.0, False)})


def test_the_tuner_finds_a_known_optimum_of_a_toy_criterion() -> None:
    # The optimum is known in the settings: kp = 1e4, kd = 1e3 (on the log scale of both).
    def toy(metrics: list[dict[str, float]], s: dict[str, float]) -> float:
        assert len(metrics) == 1 and metrics[0]["samples"] > 0
        return (math.log10(s["kp"]) - 4.0) ** 2 + (math.log10(s["kd"]) - 3.0) ** 2

    r = sc.tune("pid", references=[REF], criterion=sc.Criterion(objective=toy), space=["kp", "kd"],
                budget=60, batch_size=6, t_final=0.02, seed=3, progress=False)  # fmt: skip
    assert abs(math.log10(r.settings["kp"]) - 4.0) < 0.25
    assert abs(math.log10(r.settings["kd"]) - 3.0) < 0.25
    assert r.value < 0.1
    # TPE beats its own random start-up trials (the first 10).
    _, best = r.history()
    assert best[-1] < best[9]
    # The best config runs in sc.simulate with the found gains.
    assert r.config.kp == r.settings["kp"] and r.config.kind == "pid"
    assert sc.simulate(r.config, t_final=0.05, reference=REF).completed


def test_the_same_seed_gives_the_same_result_with_and_without_an_executor() -> None:
    kw = {"references": [REF], "plants": [sc.SliderCrank(), sc.SliderCrank().scaled_inertia(1.3)],
          "budget": 6, "batch_size": 3, "t_final": 0.4, "seed": 5, "progress": False}  # fmt: skip
    a = sc.tune("pid", **kw)
    b = sc.tune("pid", **kw)
    with cf.ThreadPoolExecutor(2) as ex:
        c = sc.tune("pid", executor=ex, **kw)
    for other in (b, c):
        assert other.settings == a.settings and other.value == a.value
        assert [t.params for t in other.study.trials] == [t.params for t in a.study.trials]
        assert [t.value for t in other.study.trials] == [t.value for t in a.study.trials]
    d = sc.tune("pid", **{**kw, "seed": 6})
    assert [t.params for t in d.study.trials] != [t.params for t in a.study.trials]
    # Two cases per trial, their metrics kept on the trial.
    assert len(a.study.trials[0].user_attrs["metrics"]) == 2
    df = a.trials
    assert len(df) == 6 and "params_kp" in df.columns


def test_the_default_criterion_is_the_projects() -> None:
    c = sc.Criterion()
    ok = {"rms_e4": 1e-5, "max_force": 39.0, "chattering": 900.0}
    worse = {"rms_e4": 3e-5, "max_force": 20.0, "chattering": 100.0}
    assert c.value([ok, worse], {}, 40.0) == (3e-5, True)  # the worst case
    assert sc.Criterion(aggregate="median").value([ok, worse, worse], {}, 40.0)[0] == 3e-5
    assert sc.Criterion(aggregate=0.5).combine([1.0, 2.0, 3.0]) == 2.0
    chatter = {**ok, "chattering": 1500.0}
    v, feasible = c.value([ok, chatter], {}, 40.0)
    assert not feasible and v == pytest.approx(INFEASIBLE_VALUE + 0.5)
    assert c.value([{**ok, "max_force": 44.0}], {}, 40.0)[1] is False
    assert sc.Criterion(max_chattering=None).value([chatter], {}, 40.0) == (1e-5, True)
    with pytest.raises(ValueError, match="aggregate"):
        sc.Criterion(aggregate="worst")
    with pytest.raises(ValueError, match="max_chattering"):
        sc.Criterion(max_chattering=-1.0)


def test_a_real_tuning_improves_on_its_first_trials_and_plots(tmp_path) -> None:  # type: ignore[no-untyped-def]
    r = sc.tune("smc", references=[REF], budget=12, batch_size=4, t_final=1.0, seed=2,
                storage=f"sqlite:///{tmp_path / 't.db'}", progress=False)  # fmt: skip
    v, best = r.history()
    assert len(v) == 12 and np.all(np.diff(best) <= 0)
    assert best[-1] <= v[0]
    ax = r.plot()
    assert ax.get_xlabel() == "trial"
    # Resumed from the storage: the trials already there count against the budget.
    again = sc.tune("smc", references=[REF], budget=14, batch_size=4, t_final=1.0, seed=2,
                    storage=f"sqlite:///{tmp_path / 't.db'}", progress=False)  # fmt: skip
    assert len(again.study.trials) == 14
    assert again.value <= r.value


def test_bad_arguments_are_named_before_any_run() -> None:
    with pytest.raises(ValueError, match="controller"):
        sc.tune("lqr", budget=1, progress=False)
    with pytest.raises(ValueError, match="budget"):
        sc.tune("pid", budget=0, progress=False)
    with pytest.raises(TypeError, match="criterion"):
        sc.tune("pid", budget=1, criterion="rms", progress=False)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scenarios"):
        sc.tune("pid", budget=1, t_final=-1.0, progress=False)
