"""Batches of closed loops: order, equality with single runs, threads, executors, failures
reported by index without losing the others, progress, Ctrl-C; and sweeps."""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import _native
from slidercrank.batch import BatchError, simulate_many, sweep

FIELDS = ("t", "q", "qd", "q_meas", "q_hat", "qd_hat", "reference", "force", "e4", "u_nn")


def assert_same_run(a: sc.SimulationResult, b: sc.SimulationResult) -> None:
    """Bit for bit: every array and every metric (NaN equal to NaN)."""
    assert (a.controller, a.preset, a.label, a.status) == (
        b.controller,
        b.preset,
        b.label,
        b.status,
    )
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        x, y = a.metrics[k], b.metrics[k]
        assert x == y or (math.isnan(x) and math.isnan(y)), k


def scenarios(n: int, t_final: float = 0.5) -> list[dict[str, Any]]:
    """Different runs (controllers, noise seeds, plants), so that a mix-up shows."""
    kinds = ("hybrid", "smc", "pid")
    return [
        {
            "controller": kinds[i % 3],
            "t_final": t_final,
            "window": (0.0, t_final),
            "noise_std": 1e-5,
            "seed": i,
            "plant": sc.SliderCrank().scaled_inertia(1.0 + 0.05 * (i % 4)),
            "label": f"run {i}",
        }
        for i in range(n)
    ]


def test_results_come_in_order_and_equal_single_runs() -> None:
    scen = scenarios(7)
    many = simulate_many(scen)
    assert [r.label for r in many] == [s["label"] for s in scen]
    for s, r in zip(scen, many, strict=True):
        assert_same_run(r, sc.simulate(**s))
    # Different seeds and plants give different records (the comparison can fail).
    assert not np.array_equal(many[0].q_meas, many[3].q_meas)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_thread_count_and_chunks_do_not_change_results(threads: int) -> None:
    scen = scenarios(5)
    ref = simulate_many(scen)
    for r, x in zip(ref, simulate_many(scen, threads=threads, chunk_size=2), strict=True):
        assert_same_run(r, x)


def test_empty_batch() -> None:
    assert simulate_many([]) == []


def test_a_bad_scenario_is_named_by_index_before_anything_runs() -> None:
    scen = scenarios(4)
    scen[2] = {**scen[2], "dt": -1.0}
    with pytest.raises(ValueError, match=r"^scenarios\[2\]: dt must be > 0"):
        simulate_many(scen)
    with pytest.raises(TypeError, match=r"^scenarios\[1\]: .*t_fnal"):
        simulate_many([{}, {"t_fnal": 1.0}])
    with pytest.raises(TypeError, match=r"^scenarios\[0\] must be a dict"):
        simulate_many(["hybrid"])  # type: ignore[list-item]
    with pytest.raises(TypeError, match=r"^scenarios must be a list"):
        simulate_many({"controller": "pid"})  # type: ignore[arg-type]
    # The native check names the index too (a key only the native parser refuses).
    ok = sc.Scenario(t_final=0.1)
    with pytest.raises(ValueError, match=r"^scenarios\[5\]: bogus is not a known argument"):
        _native.closed_loop_batch_check([ok, {**ok._spec(), "bogus": 1.0}], first_index=4)


@pytest.mark.parametrize(
    ("name", "value", "exc"),
    [("threads", 0, ValueError), ("chunk_size", 0, ValueError), ("threads", 1.5, TypeError),
     ("chunk_size", True, TypeError), ("progress", "yes", TypeError), ("executor", 3, TypeError)],
)  # fmt: skip
def test_bad_batch_arguments(name: str, value: Any, exc: type[Exception]) -> None:
    with pytest.raises(exc, match=f"^{name}"):
        simulate_many(scenarios(1), **{name: value})


def test_a_gain_out_of_range_is_refused_before_any_run() -> None:
    # The Rust schema checks every setting's range when the scenarios are parsed, so a gain
    # the controller would refuse is named with its index before any run starts (a failure
    # once running, e.g. a lost worker, is the BatchError of the executor tests below).
    scen = scenarios(5)
    scen[3] = {**scen[3], "controller": {"kind": "smc", "ka": -5.0}}
    with pytest.raises(ValueError, match=r"^scenarios\[3\]: .*ka must be >= 0"):
        simulate_many(scen)


class FlakyExecutor(cf.ThreadPoolExecutor):
    """A thread pool whose chunk starting at ``fail_at`` fails as a lost worker would."""

    def __init__(self, fail_at: int) -> None:
        super().__init__(max_workers=2)
        self.fail_at = fail_at
        self.ran: list[int] = []
        self.lock = threading.Lock()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        start = args[2]

        def run() -> Any:
            with self.lock:
                self.ran.append(start)
            if start == self.fail_at:
                raise ConnectionError("worker lost")
            return fn(*args, **kwargs)

        return super().submit(run)


def test_executor_runs_chunks_in_order_and_reports_a_lost_chunk() -> None:
    scen = scenarios(9)
    ref = simulate_many(scen)
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        got = simulate_many(scen, executor=ex, chunk_size=2)
    for r, x in zip(ref, got, strict=True):
        assert_same_run(r, x)
    with FlakyExecutor(fail_at=4) as ex, pytest.raises(BatchError) as info:
        simulate_many(scen, executor=ex, chunk_size=2)
    err = info.value
    assert list(err.errors) == [4, 5] and err.index == 4
    assert all(isinstance(e, ConnectionError) for e in err.errors.values())
    for i, r in enumerate(err.results):
        if i in (4, 5):
            assert r is None
        else:
            assert r is not None
            assert_same_run(r, ref[i])


def test_executor_validates_before_submitting() -> None:
    scen = scenarios(4)
    scen[3] = {**scen[3], "window": (1.0, 0.5)}
    with FlakyExecutor(fail_at=-1) as ex:
        with pytest.raises(ValueError, match=r"^scenarios\[3\]: window"):
            simulate_many(scen, executor=ex, chunk_size=1)
        assert ex.ran == []


def test_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    simulate_many(scenarios(3), progress=True)
    err = capsys.readouterr().err
    assert "simulate_many" in err and "3/3" in err
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        simulate_many(scenarios(3), executor=ex, chunk_size=2, progress=True)
    assert "3/3" in capsys.readouterr().err
    simulate_many(scenarios(2))
    assert capsys.readouterr().err == ""


def test_native_progress_counts_every_run() -> None:
    specs = [sc.Scenario(**s) for s in scenarios(6)]
    seen: list[int] = []
    out = _native.closed_loop_batch_run(specs, threads=2, progress=seen.append)
    assert len(out) == 6 and sum(seen) == 6


def ctrl_c() -> None:
    """What Ctrl-C does: SIGINT to this process (Python's handler raises KeyboardInterrupt in
    the main thread when the running code next checks for signals)."""
    os.kill(os.getpid(), signal.SIGINT)


def test_ctrl_c_stops_a_local_batch_promptly() -> None:
    # Ctrl-C once the first runs are done, of 400: the batch stops, no further run starts.
    specs = [sc.Scenario(**s) for s in scenarios(400, t_final=2.0)]
    done: list[int] = []
    pressed: list[float] = []

    def progress(k: int) -> None:
        done.append(k)
        if not pressed:
            pressed.append(time.perf_counter())
            ctrl_c()

    with pytest.raises(KeyboardInterrupt):
        _native.closed_loop_batch_run(specs, threads=2, progress=progress)
    latency = time.perf_counter() - pressed[0]
    assert 0 < sum(done) < 400, sum(done)
    # Prompt: the runs in flight (milliseconds each) finish, no new one starts; the whole
    # batch takes well over this bound even on a quiet machine.
    assert latency < 2.0, latency
    # Nothing is left half done: the next batch runs normally.
    assert len(simulate_many(scenarios(2))) == 2


class InterruptingExecutor(FlakyExecutor):
    """A thread pool that presses Ctrl-C when the chunk starting at ``press_at`` starts."""

    def __init__(self, press_at: int) -> None:
        super().__init__(fail_at=-1)
        self.press_at = press_at

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        def run(*a: Any) -> Any:
            if a[2] == self.press_at:
                ctrl_c()
            return fn(*a)

        return super().submit(run, *args, **kwargs)


def test_ctrl_c_cancels_the_chunks_not_started() -> None:
    scen = scenarios(60, t_final=2.0)
    with InterruptingExecutor(press_at=3) as ex:
        with pytest.raises(KeyboardInterrupt):
            simulate_many(scen, executor=ex, chunk_size=1)
        ex.shutdown(wait=True)
        # Chunks 0-3 started, perhaps a few more in flight: the rest were cancelled.
        assert 4 <= len(ex.ran) < 20, len(ex.ran)


# ---------------------------------------------------------------------------------------------
# Sweeps
# ---------------------------------------------------------------------------------------------

BASE = {"controller": "smc", "t_final": 1.0, "window": (0.5, 1.0)}


def test_sweep_grid_is_the_product_in_order() -> None:
    table, runs, scen = sweep(
        BASE, grid={"controller.kb": [200.0, 400.0], "noise_std": [0.0, 1e-5, 1e-4]}
    )
    assert len(table) == len(runs) == len(scen) == 6
    assert list(table.columns[:3]) == ["controller.kb", "noise_std", "status"]
    assert list(table["controller.kb"]) == [200.0] * 3 + [400.0] * 3
    assert list(table["noise_std"]) == [0.0, 1e-5, 1e-4] * 2
    assert {"rms_e4", "max_force"} <= set(table.columns)
    # Each row is the run of its settings.
    one = sc.simulate(**{**BASE, "controller": {"kind": "smc", "kb": 400.0}, "noise_std": 1e-5})
    assert_same_run(runs[4], one)
    assert table["rms_e4"][4] == one.metrics["rms_e4"]
    assert table["rms_e4"][0] != table["rms_e4"][3]
    # NumPy arrays are lists of values too.
    t2, _, _ = sweep(
        BASE, grid={"controller.kb": np.array([200.0, 400.0]), "noise_std": [0.0, 1e-5, 1e-4]}
    )
    assert t2.equals(table)


def test_sweep_draws_are_reproducible_and_shared_across_the_grid() -> None:
    kw: dict[str, Any] = {
        "grid": {"controller": ["smc", "pid"]},
        "samples": {"plant.m3": (0.8, 1.2), "seed": (0, 1000), "noise_std": [0.0, 1e-5]},
        "n_samples": 4,
    }
    t1, _, scen = sweep({"t_final": 0.5}, seed=7, keep_results=False, **kw)
    t2, runs2, _ = sweep({"t_final": 0.5}, seed=7, **kw)
    t3, _, _ = sweep({"t_final": 0.5}, seed=8, keep_results=False, **kw)
    assert len(t1) == 8
    assert t1.equals(t2) and len(runs2) == 8
    assert not t1["plant.m3"].equals(t3["plant.m3"])
    m3 = t1["plant.m3"].to_numpy()
    assert np.all((m3 >= 0.8) & (m3 <= 1.2)) and len(set(m3[:4])) == 4
    # Common random numbers: both controllers see the same four plants and seeds.
    np.testing.assert_array_equal(m3[:4], m3[4:])
    assert list(t1["seed"][:4]) == list(t1["seed"][4:])
    assert all(isinstance(s, int) for s in t1["seed"])
    assert set(t1["noise_std"]) <= {0.0, 1e-5}
    # The drawn value is the one the run used.
    assert scen[5]["plant"].m3 == m3[5] and scen[5]["controller"] == "pid"


def test_sweep_bad_arguments() -> None:
    with pytest.raises(ValueError, match="grid=, samples="):
        sweep(BASE)
    with pytest.raises(ValueError, match="n_samples"):
        sweep(BASE, samples={"seed": (0, 9)})
    with pytest.raises(ValueError, match="dotted setting"):
        sweep(BASE, grid={"plnt.m3": [1.0]})
    with pytest.raises(ValueError, match=r"grid\['seed'\] is empty"):
        sweep(BASE, grid={"seed": []})
    with pytest.raises(TypeError, match=r"samples\['kb'\]"):
        sweep(BASE, samples={"kb": "wide"}, n_samples=2)
    with pytest.raises(ValueError, match=r"^scenarios\[1\]: dt"):
        sweep(BASE, grid={"dt": [1e-3, -1.0]})


def test_references_pickle_and_run_on_a_process_pool() -> None:
    # Every reference type survives pickle exactly (equal, and the same run), so a process
    # pool (or a Dask cluster, tests/test_cluster.py) runs scenarios that carry one.
    import pickle

    t = np.linspace(0.0, 1.0, 201)
    refs = [
        sc.Sine(amplitude=0.2, omega=2.0),
        sc.PointToPoint(start=0.2, end=0.4, t_start=0.1, duration=0.6),
        sc.MultiSine(offset=0.3, amplitudes=[0.1, 0.05], omegas=[2.0, 5.0], phases=[0.0, 0.3]),
        # A grid whose spacing is not exactly representable: the round trip must keep it.
        sc.SampledReference(t * 0.7, 0.3 + 0.1 * np.sin(3.0 * t)),
    ]
    for r in refs:
        back = pickle.loads(pickle.dumps(r))
        assert type(back) is type(r) and back == r, r
    scen = [
        {"controller": "smc", "t_final": 0.5, "reference": r, "label": type(r).__name__}
        for r in refs
    ]
    local = simulate_many(scen)
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        remote = simulate_many(scen, executor=ex, chunk_size=1)
    for a, b in zip(local, remote, strict=True):
        assert_same_run(a, b)
    assert not np.array_equal(local[0].a_d, local[1].a_d)
