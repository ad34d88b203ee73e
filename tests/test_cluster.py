"""Sweeps on a real Dask cluster: a LocalCluster of two worker processes on the loopback
interface runs 40 scenarios, bit for bit equal to the local run."""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterator
from typing import Any

import cloudpickle
import numpy as np
import pytest
from distributed import Client, LocalCluster, get_task_stream

import slidercrank as sc
from test_batch import assert_same_run, scenarios


@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_dask_cluster_runs_equal_the_local_run(client: Client) -> None:
    scen = scenarios(40, t_final=1.0)
    local = sc.simulate_many(scen)
    with get_task_stream(client) as stream:
        remote = sc.simulate_many(scen, executor=client.get_executor(), chunk_size=3)
    assert len(remote) == 40
    for a, b in zip(local, remote, strict=True):
        assert_same_run(a, b)
    # The 14 chunks ran in both workers, processes other than this one.
    assert len({task["worker"] for task in stream.data}) == 2
    pids = client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()


def test_dask_sweep_metrics_only(client: Client) -> None:
    kw = {"grid": {"controller": ["smc", "pid"]}, "samples": {"seed": (0, 99)}, "n_samples": 3}
    base = {"t_final": 0.5, "noise_std": 1e-5}
    local, _, _ = sc.sweep(base, seed=3, **kw)
    remote, runs, _ = sc.sweep(
        base, seed=3, executor=client.get_executor(), keep_results=False, **kw
    )
    assert runs == []
    assert local.equals(remote)


class _FailOne:
    """Stands in for the extension on a worker: the run of scenario ``index`` comes back as
    the exception a run that fails on the worker would give (every setting is checked before
    anything runs, so no real scenario fails there once parsed)."""

    def __init__(self, real: Any, index: int) -> None:
        self.real, self.index = real, index

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)

    def closed_loop_batch_run(self, specs: Any, **kw: Any) -> list[Any]:
        out: list[Any] = self.real.closed_loop_batch_run(specs, **kw)
        k = self.index - kw.get("first_index", 0)
        if 0 <= k < len(out):
            out[k] = ValueError(f"scenarios[{self.index}]: the run failed on its worker")
        return out


def _set_failing(index: int | None) -> None:
    import slidercrank.batch as batch

    real = getattr(batch._native, "real", batch._native)
    batch._native = real if index is None else _FailOne(real, index)  # type: ignore[assignment]


def test_dask_failure_keeps_the_others(client: Client) -> None:
    # A run that fails on a worker: the exception travels back with its index, the other runs
    # are kept.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    scen = scenarios(6, t_final=0.5)
    client.run(_set_failing, 4)
    try:
        with pytest.raises(sc.BatchError) as info:
            sc.simulate_many(scen, executor=client.get_executor(), chunk_size=2)
    finally:
        client.run(_set_failing, None)
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    err = info.value
    assert list(err.errors) == [4] and isinstance(err.errors[4], ValueError)
    assert "scenarios[4]" in str(err)
    assert err.results[4] is None
    for i in (0, 1, 2, 3, 5):
        r = err.results[i]
        assert r is not None
        assert_same_run(r, sc.simulate(**scen[i]))


def reference_scenarios() -> list[dict[str, Any]]:
    """One scenario per reference type (the references travel to the workers by pickle)."""
    t = np.linspace(0.0, 1.0, 201)
    refs = [
        sc.Sine(amplitude=0.2, omega=2.0),
        sc.PointToPoint(start=0.2, end=0.4, t_start=0.1, duration=0.6),
        sc.MultiSine(offset=0.3, amplitudes=[0.1, 0.05], omegas=[2.0, 5.0], phases=[0.0, 0.3]),
        sc.SampledReference(t, 0.3 + 0.1 * np.sin(3.0 * t)),
    ]
    return [
        {"controller": "smc", "t_final": 0.5, "reference": r, "label": type(r).__name__}
        for r in refs
    ]


def test_dask_cluster_runs_every_reference_type(client: Client) -> None:
    scen = reference_scenarios()
    local = sc.simulate_many(scen)
    remote = sc.simulate_many(scen, executor=client.get_executor(), chunk_size=1)
    for a, b in zip(local, remote, strict=True):
        assert_same_run(a, b)
    # The references differ, so the runs do (the comparison can fail).
    assert not np.array_equal(local[0].a_d, local[3].a_d)
