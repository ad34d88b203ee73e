"""Scaling of a sweep: runs per second of 200 tuned-hybrid closed loops (10 s at 1 kHz) on one
and two local Rust threads and on a Dask LocalCluster of two worker processes, in one run.

Run:  python benches/scaling.py [--runs 200] [--repeats 2] [--no-dask]
Needs ``pip install 'slidercrank[cluster]'`` for the Dask row.

Every configuration runs the same scenarios (noise seeds 0..runs-1); they are measured
alternately ``--repeats`` times and each one's best rate is kept, so the ratios hold while the
shared machine drifts. The load average before and after is printed: on a machine whose cores
are busy with other work, two threads cannot run twice as fast, whatever the code does.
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


def rate(fn: Callable[[], object], n: int) -> float:
    t0 = time.perf_counter()
    fn()
    return n / (time.perf_counter() - t0)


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
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
        executor = client.get_executor()
        sc.simulate_many(scen[:4], executor=executor)  # the workers import slidercrank once
        configs["Dask LocalCluster, 2 worker processes"] = lambda: sc.simulate_many(
            scen, executor=executor
        )
    best: dict[str, float] = dict.fromkeys(configs, 0.0)
    try:
        for _ in range(args.repeats):
            for name, fn in configs.items():
                best[name] = max(best[name], rate(fn, args.runs))
                print(f"  {name}: {best[name]:.1f} runs/s (best so far)", flush=True)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    base = best["simulate_many, 1 thread"]
    print(f"load average after: {os.getloadavg()}")
    print()
    print(f"`python benches/scaling.py --runs {args.runs}`, {start}")
    print()
    print("| configuration | runs/s | vs 1 thread |")
    print("| --- | --- | --- |")
    for name, r in best.items():
        print(f"| {name} | {r:.1f} | {r / base:.2f}x |")


if __name__ == "__main__":
    main()
