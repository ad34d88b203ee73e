"""Scaling of a sweep: runs per second of 200 tuned-hybrid closed loops (10 s at 1 kHz) on one
and two local Rust threads and on a Dask LocalCluster of two worker processes, in one run.

Run:  python benches/scaling.py [--runs 200] [--repeats 2] [--no-dask]
Needs ``pip install 'slidercrank[cluster]'`` for the Dask row.

Every configuration runs the same scenarios (noise seeds 0..runs-1); they are measured
alternately ``--repeats`` times and each one's best rate is kept, so the ratios hold while the
shared machine drifts. The load average before and after is printed, and the cores this
process used (CPU time over wall time): with the kernel's autogroup scheduling
(``/proc/sys/kernel/sched_autogroup_enabled``), CPU time is shared between sessions, not
threads, so while other sessions keep the cores busy two threads get no more CPU than one
and cannot run faster, whatever the code does.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from collections.abc import Callable
from typing import Any

import slidercrank as sc


def scenarios(n: int) -> list[dict[str, Any]]:
    return [{"controller": "hybrid", "noise_std": 1e-6, "seed": i} for i in range(n)]


def rate(fn: Callable[[], object], n: int) -> tuple[float, float]:
    """Runs per second (wall clock) and the cores this process used meanwhile (its CPU time
    over the wall time: the Dask workers are other processes, not counted)."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    wall = time.perf_counter() - w0
    return n / wall, (time.process_time() - c0) / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    scen = scenarios(args.runs)
    start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"{start}, nproc {os.cpu_count()}, load average {os.getloadavg()}", flush=True)
    configs: dict[str, Callable[[], object]] = {
        "sequential (sc.simulate in a loop)": lambda: [sc.simulate(**s) for s in scen],
        "simulate_many, 1 thread": lambda: sc.simulate_many(scen, threads=1),
        "simulate_many, 2 threads": lambda: sc.simulate_many(scen, threads=2),
    }
    client = cluster = None
    if not args.no_dask:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        )
        client = Client(cluster)
        executor = client.get_executor()
        sc.simulate_many(scen[:4], executor=executor)  # the workers import slidercrank once
        configs["Dask LocalCluster, 2 worker processes"] = lambda: sc.simulate_many(
            scen, executor=executor
        )
    best: dict[str, tuple[float, float]] = dict.fromkeys(configs, (0.0, 0.0))
    try:
        for _ in range(args.repeats):
            for name, fn in configs.items():
                r, cores = rate(fn, args.runs)
                print(f"  {name}: {r:.1f} runs/s, {cores:.2f} cores used", flush=True)
                best[name] = max(best[name], (r, cores))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    base = best["simulate_many, 1 thread"][0]
    print(f"load average after: {os.getloadavg()}")
    print()
    print(f"`python benches/scaling.py --runs {args.runs}`, {start}")
    print()
    print("| configuration | runs/s | vs 1 thread | cores this process used |")
    print("| --- | --- | --- | --- |")
    for name, (r, cores) in best.items():
        used = "(workers: other processes)" if name.startswith("Dask") else f"{cores:.2f}"
        print(f"| {name} | {r:.1f} | {r / base:.2f}x | {used} |")


if __name__ == "__main__":
    main()
