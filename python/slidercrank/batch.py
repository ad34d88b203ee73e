"""Many closed loops at once: on this machine's cores, or on any executor (a Dask cluster).

>>> import slidercrank as sc
>>> runs = sc.simulate_many([{"controller": "pid", "t_final": 1.0, "seed": s} for s in range(3)])
>>> [r.completed for r in runs]
[True, True, True]

A scenario is a mapping of :func:`slidercrank.simulate`'s keyword arguments. Each is checked
first (a bad one raises ``ValueError``/``TypeError`` naming ``scenarios[i]`` and the setting
before anything runs); the runs then happen

* with ``executor=None``: in Rust threads (rayon) with the GIL released, each finished run
  turned into its :class:`~slidercrank.SimulationResult` while the others still run;
* with a :class:`concurrent.futures.Executor` (``ThreadPoolExecutor``, ``ProcessPoolExecutor``,
  ``dask.distributed.Client(...).get_executor()``, ...): in chunks of ``chunk_size`` scenarios,
  each chunk one native batch on the worker, so scheduling, retries and transport are the
  executor's.

Results come back in the order of ``scenarios``, whatever order they finish in. A run that fails
once the batch is under way does not lose the others: :class:`BatchError` carries the index of
every failed scenario, its exception, and the completed results.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import itertools
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from slidercrank import _native
from slidercrank.simulate import ControllerConfig, Scenario, SimulationResult, _result

if TYPE_CHECKING:
    from slidercrank.pil import Target

__all__ = ["BatchError", "SweepResult", "simulate_many", "sweep"]

#: The largest chunk the default rule makes (about 0.2-0.6 s of work for 10 s runs: long
#: against an executor's per-task overhead, short enough for balance and for progress).
MAX_DEFAULT_CHUNK = 16
#: Locally, a sweep that keeps only the metrics runs chunks of this many scenarios (about
#: 160 MB of records at once for 10 s runs at 1 kHz), whatever its size.
METRICS_ONLY_CHUNK = 64


class BatchError(RuntimeError):
    """Some scenarios of a batch failed while it ran; the others completed.

    Attributes
    ----------
    index
        The position (in ``scenarios``) of the first failed scenario.
    errors
        ``{index: exception}`` for every failed scenario, in order.
    results
        One entry per scenario: its :class:`~slidercrank.SimulationResult`, or ``None`` where
        it failed.
    """

    def __init__(
        self,
        errors: Mapping[int, BaseException],
        results: Sequence[SimulationResult | None],
    ) -> None:
        self.errors: dict[int, BaseException] = dict(sorted(errors.items()))
        self.results: list[SimulationResult | None] = list(results)
        self.index: int = next(iter(self.errors))
        first = self.errors[self.index]
        super().__init__(
            f"{len(self.errors)} of {len(self.results)} scenarios failed; the first, "
            f"scenarios[{self.index}]: {type(first).__name__}: {first} (the completed "
            "results are in .results, every failure in .errors)"
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.errors, self.results))


def _specs(scenarios: Sequence[Scenario | Mapping[str, Any]]) -> list[Scenario]:
    """The :class:`~slidercrank.Scenario` of each item (a scenario as it is, a mapping of
    :func:`~slidercrank.simulate`'s keywords made into one); an error names ``scenarios[i]``."""
    if isinstance(scenarios, (str, bytes, Mapping)) or not isinstance(scenarios, Sequence):
        raise TypeError(
            f"scenarios must be a list of Scenario objects or of dicts of simulate()'s keyword "
            f"arguments, got {type(scenarios).__name__}"
        )
    specs = []
    for i, s in enumerate(scenarios):
        if isinstance(s, Scenario):
            specs.append(s)
            continue
        if not isinstance(s, Mapping):
            raise TypeError(f"scenarios[{i}] must be a dict or a Scenario, got {type(s).__name__}")
        try:
            specs.append(Scenario(**s))
        except (TypeError, ValueError) as e:
            raise type(e)(f"scenarios[{i}]: {e}") from e
    return specs


def _check_count(name: str, v: Any) -> int | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int):
        raise TypeError(f"{name} must be a positive integer or None, got {type(v).__name__}")
    if v < 1:
        raise ValueError(f"{name} must be at least 1, got {v}")
    return v


@dataclasses.dataclass(frozen=True)
class _Summary:
    """What a sweep with ``keep_results=False`` keeps of a run."""

    status: str
    message: str
    metrics: dict[str, float]


Outcome = SimulationResult | _Summary | BaseException


def _convert(raw: list[Any], metrics_only: bool) -> list[Outcome]:
    out: list[Outcome] = []
    for x in raw:
        if isinstance(x, BaseException):
            out.append(x)
        elif metrics_only:
            out.append(_Summary(x["status"], x["message"], dict(x["metrics"])))
        else:
            out.append(_result(x))
    return out


def _run_chunk(
    specs: list[Scenario], threads: int | None, first_index: int, metrics_only: bool
) -> list[Outcome]:
    """One native batch (on an executor's worker): results, or the exception of a failed run."""
    raw = _native.closed_loop_batch_run(specs, threads=threads, first_index=first_index)
    return _convert(raw, metrics_only)


class _Progress:
    """A tqdm bar when asked for, else nothing."""

    def __init__(self, total: int, enabled: bool) -> None:
        self._bar: Any = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, unit="run", desc="simulate_many")

    def update(self, k: int) -> None:
        if self._bar is not None:
            self._bar.update(k)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _chunks(n: int, size: int) -> Iterator[tuple[int, int]]:
    for start in range(0, n, size):
        yield start, min(n, start + size)


def _run_local(
    specs: list[Scenario],
    chunk_size: int | None,
    threads: int | None,
    on_progress: Callable[[int], None],
    metrics_only: bool,
) -> list[Outcome]:
    out: list[Outcome] = []
    # Metrics only: chunks, so that the records of one chunk at a time are held.
    default = METRICS_ONLY_CHUNK if metrics_only else max(1, len(specs))
    for start, stop in _chunks(len(specs), chunk_size or default):
        raw = _native.closed_loop_batch_run(
            specs[start:stop], threads=threads, progress=on_progress, first_index=start
        )
        out += _convert(raw, metrics_only)
    return out


def _run_executor(
    specs: list[Scenario],
    executor: cf.Executor,
    chunk_size: int | None,
    threads: int | None,
    on_progress: Callable[[int], None],
    metrics_only: bool,
) -> list[Outcome]:
    n = len(specs)
    size = chunk_size or max(1, min(MAX_DEFAULT_CHUNK, math.ceil(n / 8)))
    # Validate here, not on a worker: a typo must fail before a cluster spends time on it.
    _native.closed_loop_batch_check(specs)
    futures: dict[cf.Future[list[Outcome]], tuple[int, int]] = {}
    out: list[Outcome | None] = [None] * n
    try:
        for start, stop in _chunks(n, size):
            # One Rust thread per chunk unless told otherwise: the executor's workers are the
            # parallelism (several chunks per machine at once must not oversubscribe it).
            fut = executor.submit(_run_chunk, specs[start:stop], threads or 1, start, metrics_only)
            futures[fut] = (start, stop)
        for fut in cf.as_completed(futures):
            start, stop = futures[fut]
            try:
                chunk: list[Outcome] = fut.result()
            except Exception as e:  # the chunk as a whole failed (worker lost, ...)
                chunk = [e] * (stop - start)
            out[start:stop] = chunk
            on_progress(stop - start)
    except BaseException:
        # Ctrl-C (or anything else): cancel what has not started; keep nothing.
        for fut in futures:
            fut.cancel()
        raise
    return [x if x is not None else RuntimeError("no result") for x in out]


def simulate_many(
    scenarios: Sequence[Scenario | Mapping[str, Any]],
    *,
    executor: cf.Executor | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
    threads: int | None = None,
    target: Target | None = None,
) -> list[SimulationResult]:
    """Runs many closed loops and returns their results in the order of ``scenarios``.

    Parameters
    ----------
    scenarios
        A list of :class:`~slidercrank.Scenario` objects or of mappings, each of
        :func:`slidercrank.simulate`'s keyword arguments (plain, picklable data: names,
        numbers, config objects, ``SliderCrank`` objects, arrays), or both.
    executor
        ``None`` (the default): this machine, in Rust threads with the GIL released. Otherwise
        any :class:`concurrent.futures.Executor`, e.g. ``dask.distributed.Client(address)
        .get_executor()`` (``pip install slidercrank[cluster]``): each chunk of scenarios is one
        native batch on a worker (one Rust thread per chunk unless ``threads`` says otherwise).
    chunk_size
        Scenarios per chunk. With an executor the default is ``ceil(len / 8)``, at most 16.
        Locally the default is one batch of everything; a chunk size bounds the memory the
        native records take at once (each chunk is converted before the next one starts).
    progress
        Show a tqdm progress bar (runs finished / total).
    threads
        Rust threads per native batch (default: locally all cores, or ``RAYON_NUM_THREADS``;
        on an executor 1 per chunk).
    target
        Processor in the loop (:mod:`slidercrank.pil`): every scenario's controller runs on
        this target, one run after the other (``executor``, ``chunk_size`` and ``threads``
        must then be left unset); each result is a :class:`~slidercrank.pil.PilResult`.

    Returns
    -------
    list of SimulationResult
        One per scenario, in order.

    Raises
    ------
    TypeError, ValueError
        A scenario is not a mapping, has an unknown setting, a wrong type or a bad value: the
        message starts with ``scenarios[i]`` and names the setting. Raised before any run.
    BatchError
        Some scenarios failed once the batch was under way (a setting rejected when the
        controller is built, a worker lost by the executor): ``err.index`` is the first
        failed scenario, ``err.errors`` maps each failed index to its exception and
        ``err.results`` holds every completed result (``None`` at the failed positions).
    KeyboardInterrupt
        Ctrl-C stops the batch promptly: no further run or chunk starts, the runs in flight
        end (each a few tens of milliseconds for 10 s runs) and nothing is returned.

    Examples
    --------
    >>> import slidercrank as sc
    >>> runs = sc.simulate_many(
    ...     [{"controller": "smc", "t_final": 1.0, "noise_std": 1e-5, "seed": s} for s in range(4)]
    ... )
    >>> len(runs), all(r.completed for r in runs)
    (4, True)
    """
    if target is not None:
        return _on_target(target, scenarios, executor, chunk_size, threads, progress)
    results = _run_specs(
        _specs(scenarios),
        executor=executor,
        chunk_size=_check_count("chunk_size", chunk_size),
        progress=progress,
        threads=_check_count("threads", threads),
        metrics_only=False,
    )
    errors = {i: r for i, r in enumerate(results) if isinstance(r, BaseException)}
    done = [r if isinstance(r, SimulationResult) else None for r in results]
    if errors:
        raise BatchError(errors, done) from next(iter(errors.values()))
    return [r for r in done if r is not None]


def _on_target(
    target: Target,
    scenarios: Sequence[Scenario | Mapping[str, Any]],
    executor: cf.Executor | None,
    chunk_size: int | None,
    threads: int | None,
    progress: bool,
) -> list[SimulationResult]:
    """:func:`simulate_many` on a target: the scenarios in order, one run at a time."""
    from slidercrank import pil

    for name, v in (("executor", executor), ("chunk_size", chunk_size), ("threads", threads)):
        if v is not None:
            raise ValueError(f"{name} cannot be used with target= (one target runs one loop)")
    specs = _specs(scenarios)
    bar = _Progress(len(specs), progress)
    out: list[SimulationResult] = []
    try:
        for s in specs:
            out.append(pil.run(target, s))
            bar.update(1)
    finally:
        bar.close()
    return out


def _check_memory(
    specs: list[Scenario],
    executor: cf.Executor | None,
    chunk_size: int | None,
    metrics_only: bool,
) -> None:
    """``MemoryError`` before any run if the batch's kept records and arrays cannot be held at
    once (every run checks only its own): locally all runs' (metrics only: one chunk's), on an
    executor the arrays that come back (nothing to check for metrics only)."""
    if executor is not None and metrics_only:
        return
    # The scenarios' own errors first, with their index.
    _native.closed_loop_batch_check(specs)
    if executor is None:
        group = (chunk_size or METRICS_ONLY_CHUNK) if metrics_only else None
        _native.closed_loop_batch_memory(specs, group=group)
    else:
        _native.closed_loop_batch_memory(specs, remote=True)


def _run_specs(
    specs: list[Scenario],
    *,
    executor: cf.Executor | None,
    chunk_size: int | None,
    progress: bool,
    threads: int | None,
    metrics_only: bool,
) -> list[Outcome]:
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(
            "executor must be None or a concurrent.futures.Executor (e.g. a Dask client's "
            f"get_executor()), got {type(executor).__name__}"
        )
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be a bool, got {type(progress).__name__}")
    _check_memory(specs, executor, chunk_size, metrics_only)
    bar = _Progress(len(specs), progress)
    try:
        if executor is None:
            return _run_local(specs, chunk_size, threads, bar.update, metrics_only)
        return _run_executor(specs, executor, chunk_size, threads, bar.update, metrics_only)
    finally:
        bar.close()


# ---------------------------------------------------------------------------------------------
# Sweeps: a grid of settings and/or seeded random draws, metrics as a table
# ---------------------------------------------------------------------------------------------


class SweepResult(NamedTuple):
    """What :func:`sweep` returns: ``table, results, scenarios = sc.sweep(...)``."""

    #: One row per run, in the order of ``scenarios``: the varied settings (columns named as
    #: given, e.g. ``plant.m3``, ``seed``), then ``status`` and every metric of the run.
    table: Any
    #: The runs' :class:`~slidercrank.SimulationResult` objects (empty with
    #: ``keep_results=False``).
    results: list[SimulationResult]
    #: The scenario mappings that were run (``base`` with the settings of each row applied).
    scenarios: list[dict[str, Any]]


def _with_settings(base: Mapping[str, Any], settings: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``settings`` applied: plain keys are :func:`simulate` keywords,
    ``plant.X``/``nominal.X`` a mechanism parameter, ``controller.X`` a controller setting
    (``controller.observer.X`` one of its observer)."""
    from slidercrank._native import SliderCrank

    out = dict(base)
    mech: dict[str, dict[str, Any]] = {}
    ctrl: dict[str, Any] = {}
    obs: dict[str, Any] = {}
    for key, value in settings.items():
        head, _, rest = key.partition(".")
        if not rest:
            out[key] = value
        elif head in ("plant", "nominal"):
            mech.setdefault(head, {})[rest] = value
        elif head == "controller" and rest.startswith("observer."):
            obs[rest.removeprefix("observer.")] = value
        elif head == "controller":
            ctrl[rest] = value
        else:
            raise ValueError(
                f"{key!r}: a dotted setting must start with plant., nominal. or controller."
            )
    for head, params in mech.items():
        m = out.get(head) or SliderCrank()
        if not isinstance(m, SliderCrank):
            raise TypeError(f"{head} must be a SliderCrank, got {type(m).__name__}")
        try:
            out[head] = m.replace(**params)
        except TypeError as e:
            raise ValueError(f"{head}.{', '.join(params)}: {e}") from e
    if ctrl or obs:
        c = out.get("controller", "hybrid")
        if isinstance(c, str):
            c = {"kind": c}
        if isinstance(c, ControllerConfig):
            merged_obs = {**dict(c.observer), **obs}
            try:
                c = c._replaced(merged_obs, {**c.settings(), **ctrl})
            except TypeError as e:
                raise ValueError(f"controller setting: {e}") from e
        elif isinstance(c, Mapping):
            c = {**dict(c), **ctrl}
            if obs:
                c["observer"] = {**dict(c.get("observer", {})), **obs}
        out["controller"] = c
    return out


def _draw(samples: Mapping[str, Any], n: int, seed: int) -> tuple[list[str], list[list[Any]]]:
    """``n`` draws of each setting of ``samples`` (columns), from one generator seeded by
    ``seed``, key after key: adding a key leaves the earlier keys' draws unchanged."""
    rng = np.random.default_rng(seed)
    names, columns = [], []
    for key, spec in samples.items():
        if callable(spec):
            col = [spec(rng) for _ in range(n)]
        elif (
            isinstance(spec, tuple)
            and len(spec) == 2
            and all(isinstance(v, (int, float, np.integer, np.floating)) for v in spec)
            and not any(isinstance(v, bool) for v in spec)
        ):
            lo, hi = spec
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"samples[{key!r}] must be (low, high) with low <= high")
            if all(isinstance(v, (int, np.integer)) for v in spec):
                col = [int(v) for v in rng.integers(int(lo), int(hi), size=n, endpoint=True)]
            else:
                col = [float(v) for v in rng.uniform(float(lo), float(hi), size=n)]
        elif isinstance(spec, np.ndarray) and spec.ndim == 1 and len(spec) > 0:
            col = [spec[int(i)].item() for i in rng.integers(0, len(spec), size=n)]
        elif isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) > 0:
            col = [spec[int(i)] for i in rng.integers(0, len(spec), size=n)]
        else:
            raise TypeError(
                f"samples[{key!r}] must be (low, high), a non-empty list of choices or a "
                f"function of a numpy Generator, got {spec!r}"
            )
        names.append(key)
        columns.append(col)
    return names, columns


def _sweep_specs(
    base: Mapping[str, Any],
    names: list[str],
    rows: list[tuple[Any, ...]],
    grid: Mapping[str, Any],
) -> tuple[list[dict[str, Any]], list[Scenario]]:
    """The scenario mapping and :class:`~slidercrank.Scenario` of each row; a bad value names
    the scenario's index and the row's settings (as ``grid[key]=value`` or
    ``samples[key]=value``)."""
    scenarios, specs = [], []
    for i, row in enumerate(rows):
        settings = dict(zip(names, row, strict=True))
        try:
            s = _with_settings(base, settings)
            specs.append(Scenario(**s))
        except (TypeError, ValueError) as e:
            where = ", ".join(
                f"{'grid' if k in grid else 'samples'}[{k!r}]={v!r}" for k, v in settings.items()
            )
            raise type(e)(f"scenarios[{i}]: {e} (the sweep's {where})") from e
        scenarios.append(s)
    return scenarios, specs


def sweep(
    base: Scenario | Mapping[str, Any] | None = None,
    *,
    grid: Mapping[str, Sequence[Any]] | None = None,
    samples: Mapping[str, Any] | None = None,
    n_samples: int | None = None,
    seed: int = 0,
    executor: cf.Executor | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
    threads: int | None = None,
    keep_results: bool = True,
) -> SweepResult:
    """Runs ``base`` over a grid of settings and/or seeded random draws; returns the metrics
    as a pandas DataFrame (one row per run, the varied settings as columns) with the results.

    Parameters
    ----------
    base
        The settings every run shares: a :class:`~slidercrank.Scenario` or a mapping of
        :func:`slidercrank.simulate`'s keyword arguments (default: ``{}``, the tuned hybrid on
        the paper's scenario).
    grid
        ``{setting: values}``: every combination (the product, the first setting varying
        slowest).
    samples, n_samples
        ``{setting: distribution}``, drawn ``n_samples`` times: ``(low, high)`` uniform (two
        ints: integers in [low, high]), a list of choices (uniform), or a function of a
        ``numpy.random.Generator`` returning one value. With a grid too, every grid point
        runs the same ``n_samples`` draws (common random numbers: differences between grid
        points are not sampling noise).
    seed
        Seed of the draws: the same seed gives the same scenarios.
    executor, chunk_size, progress, threads
        As for :func:`simulate_many`.
    keep_results
        ``False``: keep only the table (the records are dropped as soon as their metrics are
        read, on the worker with an executor), for sweeps too large to hold.

    A setting is a :func:`simulate` keyword (``"seed"``, ``"noise_std"``, ``"controller"``,
    ...), a mechanism parameter of the true plant or of the nominal model (``"plant.m3"``,
    ``"nominal.l1"``), or a controller setting (``"controller.kb"``,
    ``"controller.observer.wn"``).

    Returns
    -------
    SweepResult
        ``(table, results, scenarios)``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> table, runs, _ = sc.sweep(
    ...     {"controller": "smc", "t_final": 2.0, "window": (1.0, 2.0)},
    ...     grid={"controller.kb": [200.0, 400.0]},
    ...     samples={"plant.m3": (0.8, 1.2)}, n_samples=3, seed=1,
    ... )
    >>> len(table), list(table.columns[:3])
    (6, ['controller.kb', 'plant.m3', 'status'])
    """
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("sweep needs pandas: pip install 'slidercrank[sweep]'") from e
    if base is None:
        base = {}
    if isinstance(base, Scenario):
        base = base.to_dict()
    if not isinstance(base, Mapping):
        raise TypeError(f"base must be a dict of simulate()'s arguments, got {type(base).__name__}")
    if grid is None and samples is None:
        raise ValueError("sweep needs grid=, samples= (with n_samples=) or both")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"seed must be a non-negative integer, got {seed!r}")
    names: list[str] = []
    points: list[tuple[Any, ...]] = [()]
    if grid is not None:
        if not isinstance(grid, Mapping):
            raise TypeError(f"grid must be a dict of setting: values, got {type(grid).__name__}")
        axes: dict[str, Sequence[Any]] = {}
        for key, given in grid.items():
            values: Any = given
            if isinstance(values, np.ndarray) and values.ndim == 1:
                values = values.tolist()  # np.linspace(...) and the like
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
                raise TypeError(f"grid[{key!r}] must be a list of values, got {values!r}")
            if len(values) == 0:
                raise ValueError(f"grid[{key!r}] is empty")
            axes[key] = values
        names += list(axes)
        points = list(itertools.product(*axes.values()))
    draws: list[tuple[Any, ...]] = [()]
    if samples is not None:
        if not isinstance(samples, Mapping):
            raise TypeError(f"samples must be a dict, got {type(samples).__name__}")
        n = _check_count("n_samples", n_samples)
        if n is None:
            raise ValueError("samples= needs n_samples=, the number of draws")
        overlap = set(samples) & set(names)
        if overlap:
            raise ValueError(f"{sorted(overlap)} are both in grid and in samples")
        sample_names, columns = _draw(samples, n, int(seed))
        names += sample_names
        draws = list(zip(*columns, strict=True))
    elif n_samples is not None:
        raise ValueError("n_samples= is the number of draws of samples=, which is missing")
    rows = [p + d for p in points for d in draws]
    scenarios, specs = _sweep_specs(base, names, rows, grid or {})
    raw = _run_specs(
        specs,
        executor=executor,
        chunk_size=_check_count("chunk_size", chunk_size),
        progress=progress,
        threads=_check_count("threads", threads),
        metrics_only=not keep_results,
    )
    errors = {i: r for i, r in enumerate(raw) if isinstance(r, BaseException)}
    if errors:
        done = [r if isinstance(r, SimulationResult) else None for r in raw]
        raise BatchError(errors, done) from next(iter(errors.values()))
    records = []
    for row, r in zip(rows, raw, strict=True):
        assert isinstance(r, (SimulationResult, _Summary))
        records.append(
            {**dict(zip(names, row, strict=True)), "status": r.status, **dict(r.metrics)}
        )
    table = pd.DataFrame.from_records(records, columns=_columns(names, records))
    results = [r for r in raw if isinstance(r, SimulationResult)]
    return SweepResult(table, results, scenarios)


def _columns(names: list[str], records: list[dict[str, Any]]) -> list[str]:
    cols = [*names, "status"]
    for rec in records:
        cols += [k for k in rec if k not in cols]
    return cols
