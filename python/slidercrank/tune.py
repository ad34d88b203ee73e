"""One tuner for every controller: Optuna over the Rust schema's search ranges.

>>> import slidercrank as sc
>>> r = sc.tune("pid", references=[sc.Sine(amplitude=0.1, omega=1.5)], budget=4, batch_size=2,
...             t_final=0.5, seed=1, progress=False)
>>> len(r.trials), sorted(r.settings)
(4, ['kd', 'ki', 'kp'])
>>> res = sc.simulate(r.config, t_final=0.5, reference=sc.Sine(amplitude=0.1, omega=1.5))

:func:`tune` searches the settings of a controller kind that the Rust schema gives a search
range (``slidercrank._native.closed_loop_schema()``, the ``search`` of each setting:
``(low, high, log)``), with Optuna's seeded TPE sampler in ask-and-tell form: each batch of
``batch_size`` trials is asked at once, every trial's closed loops (plants x references) run as
one batch of :func:`slidercrank.simulate_many`'s machinery (on this machine's cores, or on an
``executor``, a Dask cluster included), and the trials are told their values in order. The
value of a trial is its :class:`Criterion`: by default the project's (peak force within the
limit and chattering at most 1000 N/s on every case, under the measurement noise; then the
worst case of RMS e4).

Optuna is an optional dependency: ``pip install slidercrank[tune]``.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from slidercrank import _native
from slidercrank.batch import _run_specs, _specs, _Summary
from slidercrank.simulate import (
    ComputedTorqueConfig,
    ComputedTorqueFullConfig,
    ControllerConfig,
    HybridConfig,
    PidConfig,
    SmcConfig,
    WnnConfig,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["Criterion", "TuneResult", "search_space", "tune"]

_CONFIGS: dict[str, type[ControllerConfig]] = {
    c.kind: c
    for c in (
        HybridConfig,
        SmcConfig,
        ComputedTorqueConfig,
        ComputedTorqueFullConfig,
        WnnConfig,
        PidConfig,
    )
}

#: Value of a trial whose runs do not all complete (diverged, plant failure), m.
FAILED_VALUE = 10.0
#: Value of a trial that completes but breaks a constraint: this plus the sum of the relative
#: violations, m (above any RMS error a completed run can have on a stroke below 1 m).
INFEASIBLE_VALUE = 1.0


@dataclass(frozen=True)
class Criterion:
    """What a trial is worth: constraints on every case, then an aggregate of one metric.

    Parameters
    ----------
    max_force : float, optional
        Peak force allowed on every case, N (``None``: the tuner's ``force_limit``).
    max_chattering : float, optional
        Chattering (total variation rate of the force) allowed on every case, N/s (``None``:
        no limit). Measured under the tuner's ``noise_std``.
    metric : str
        The metric aggregated over the cases (a key of ``SimulationResult.metrics``).
    aggregate : {"max", "median", "mean"} or float
        How the cases' metric becomes one number: the worst case, the median, the mean, or a
        quantile in (0, 1].
    objective : callable, optional
        ``objective(metrics, settings) -> float`` replaces the whole rule above (``metrics``:
        one dict per case; ``settings``: the trial's values): a toy criterion for tests, or a
        criterion of the user's own.

    The value of a feasible trial is the aggregate; of an infeasible one
    :data:`INFEASIBLE_VALUE` plus the sum of its relative violations; of one whose runs do not
    all complete :data:`FAILED_VALUE`. So every feasible trial ranks before every infeasible
    one, and the tuner minimizes the value.
    """

    max_force: float | None = None
    max_chattering: float | None = 1000.0
    metric: str = "rms_e4"
    aggregate: str | float = "max"
    objective: Callable[[list[dict[str, float]], dict[str, float]], float] | None = None

    def __post_init__(self) -> None:
        a = self.aggregate
        if isinstance(a, str):
            if a not in ("max", "median", "mean"):
                raise ValueError(
                    f"aggregate must be 'max', 'median', 'mean' or a quantile, got {a!r}"
                )
        elif isinstance(a, bool) or not isinstance(a, (int, float)) or not 0 < a <= 1:
            raise ValueError(f"aggregate must be a quantile in (0, 1], got {a!r}")
        for name in ("max_force", "max_chattering"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and v > 0):
                raise ValueError(f"{name} must be > 0 or None, got {v!r}")
        if self.objective is not None and not callable(self.objective):
            raise TypeError("objective must be callable or None")

    def combine(self, values: Sequence[float]) -> float:
        """The aggregate of the cases' metric."""
        v = [float(x) for x in values]
        if self.aggregate == "max":
            return max(v)
        if self.aggregate == "median":
            return float(statistics.median(v))
        if self.aggregate == "mean":
            return float(statistics.fmean(v))
        return float(np.quantile(v, float(self.aggregate)))

    def value(
        self,
        metrics: list[dict[str, float]],
        settings: Mapping[str, float],
        force_limit: float,
    ) -> tuple[float, bool]:
        """The trial's value and whether it met the constraints (``metrics``: one per case)."""
        if self.objective is not None:
            return float(self.objective(metrics, dict(settings))), True
        limit = self.max_force if self.max_force is not None else force_limit
        violation = 0.0
        for m in metrics:
            if math.isfinite(limit):
                violation += max(0.0, m["max_force"] / limit - 1.0)
            if self.max_chattering is not None:
                violation += max(0.0, m["chattering"] / self.max_chattering - 1.0)
        if violation > 0 or any(not math.isfinite(m[self.metric]) for m in metrics):
            return INFEASIBLE_VALUE + violation, False
        return self.combine([m[self.metric] for m in metrics]), True


@dataclass(frozen=True)
class _Range:
    name: str
    low: float
    high: float
    log: bool


def search_space(
    controller: str, space: Sequence[str] | Mapping[str, Sequence[Any]] | None = None
) -> dict[str, tuple[float, float, bool]]:
    """The settings :func:`tune` searches for a controller kind, with their ranges.

    Parameters
    ----------
    controller : str
        The controller kind.
    space : list of str or dict, optional
        ``None``: every setting of the kind with a search range in the Rust schema. A list of
        names (observer settings as ``"observer.wn"``): those, with their schema ranges. A
        dict ``name: (low, high, log)``: those ranges instead.

    Returns
    -------
    dict
        ``name: (low, high, log)``.

    Examples
    --------
    >>> from slidercrank.tune import search_space
    >>> search_space("pid")["kp"]
    (1000.0, 1000000.0, True)
    """
    schema = _native.closed_loop_schema()
    if controller not in schema["controllers"]:
        names = ", ".join(schema["controllers"])
        raise ValueError(f"controller must be one of {names}, got {controller!r}")
    own = {s["name"]: s for s in schema["controllers"][controller]}
    obs = {f"observer.{s['name']}": s for s in schema["observer"]}
    known = {**own, **obs}
    out: dict[str, tuple[float, float, bool]] = {}
    if space is None:
        for name, s in own.items():
            if s["search"] is not None:
                lo, hi, log = s["search"]
                out[name] = (float(lo), float(hi), bool(log))
        return out
    items = space.items() if isinstance(space, Mapping) else ((n, None) for n in space)
    for name, rng in items:
        if name not in known:
            raise ValueError(
                f"space: {name!r} is not a setting of {controller} (valid: {', '.join(known)})"
            )
        if known[name]["type"] != "float":
            raise ValueError(f"space: {name!r} is not a real setting")
        if rng is None:
            if known[name]["search"] is None:
                raise ValueError(
                    f"space: {name!r} has no search range in the schema; give (low, high, log)"
                )
            rng = known[name]["search"]
        lo, hi, log = float(rng[0]), float(rng[1]), bool(rng[2])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or (log and lo <= 0):
            raise ValueError(f"space: {name!r} needs low < high (and low > 0 on a log scale)")
        out[str(name)] = (lo, hi, log)
    return out


def _config_of(base: ControllerConfig, values: Mapping[str, float]) -> ControllerConfig:
    """``base`` with the trial's values (observer ones under ``observer.``)."""
    own = dict(base.settings())
    obs = dict(base.observer)
    for k, v in values.items():
        if k.startswith("observer."):
            obs[k.removeprefix("observer.")] = float(v)
        else:
            own[k] = float(v)
    return base._replaced(obs, own)


@dataclass
class TuneResult:
    """What :func:`tune` returns.

    Attributes
    ----------
    controller : str
        The controller kind.
    config : ControllerConfig
        The best trial's configuration, ready for ``sc.simulate(result.config, ...)``.
    settings : dict
        The best trial's values of the searched settings.
    value : float
        Its criterion value (m for the default criterion).
    feasible : bool
        Whether it met the criterion's constraints.
    study : optuna.Study
        The study (every trial, its parameters, values and per-case metrics as user
        attributes ``metrics``).
    space : dict
        The searched ranges, ``name: (low, high, log)``.
    """

    controller: str
    config: ControllerConfig
    settings: dict[str, float]
    value: float
    feasible: bool
    study: Any
    space: dict[str, tuple[float, float, bool]] = field(default_factory=dict)

    @property
    def trials(self) -> Any:
        """The trials as a pandas DataFrame (``study.trials_dataframe()``: number, value,
        ``params_*``, ``user_attrs_*``)."""
        return self.study.trials_dataframe()

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Each trial's value and the best value so far, in trial order."""
        v = np.array([t.value for t in self.study.trials if t.value is not None], dtype=float)
        return v, np.minimum.accumulate(v) if v.size else v

    def plot(self, ax: Axes | None = None) -> Axes:
        """The optimization history: every trial's value and the best so far (log scale)."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.5))
        v, best = self.history()
        n = np.arange(v.size)
        ax.semilogy(n, v, ".", color="0.6", label="trial")
        ax.semilogy(n, best, "-", label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel("criterion value")
        ax.set_title(f"tuning {self.controller}")
        ax.legend()
        return ax


def _cases(
    mech: _native.SliderCrank | None,
    references: Sequence[Any] | None,
    plants: Sequence[_native.SliderCrank] | None,
    noise: list[float],
    force_limit: float,
    t_final: float,
    extra: Mapping[str, Any],
) -> list[dict[str, Any]]:
    nominal = mech if mech is not None else _native.SliderCrank()
    refs = list(references) if references is not None else [None]
    pls = list(plants) if plants is not None else [nominal]
    if not refs or not pls:
        raise ValueError("references and plants must not be empty")
    out = []
    for p in pls:
        for r in refs:
            case: dict[str, Any] = {
                "plant": p,
                "nominal": nominal,
                "noise_std": noise,
                "force_limit": force_limit,
                "t_final": t_final,
                **extra,
            }
            if r is not None:
                case["reference"] = r
            out.append(case)
    return out


def tune(
    controller: str | ControllerConfig,
    *,
    mech: _native.SliderCrank | None = None,
    references: Sequence[Any] | None = None,
    plants: Sequence[_native.SliderCrank] | None = None,
    noise_std: float | Sequence[float] = 1e-5,
    force_limit: float = 40.0,
    criterion: Criterion | None = None,
    budget: int = 100,
    seed: int = 0,
    executor: cf.Executor | None = None,
    progress: bool = True,
    space: Sequence[str] | Mapping[str, Sequence[Any]] | None = None,
    batch_size: int = 8,
    t_final: float = 10.0,
    preset: str = "tuned",
    storage: str | None = None,
    study_name: str | None = None,
    scenario: Mapping[str, Any] | None = None,
    extra_cases: Sequence[Mapping[str, Any]] | None = None,
) -> TuneResult:
    """Tunes a controller's settings for a set of cases with a declared criterion.

    Parameters
    ----------
    controller : str or ControllerConfig
        A controller kind, or a config whose settings (and network) are kept where they are
        not searched.
    mech : SliderCrank, optional
        The nominal mechanism the controller and observer are built on (default the paper's).
    references : list, optional
        Slider references (default: the paper's sine).
    plants : list of SliderCrank, optional
        True plants (default: ``mech``). Every plant runs every reference: one case each.
    noise_std : float or sequence of 4 floats
        Measurement noise of every case: one value is the slider's (m, the angles noiseless),
        four are ``simulate``'s (rad, rad, rad, m). Default 10 um on the slider.
    force_limit : float
        Actuator limit of every case, N.
    criterion : Criterion, optional
        The value of a trial (default ``Criterion()``: the project's).
    budget : int
        Number of trials in the study (>= 1). With ``storage``, trials already in the study
        count: a resumed study runs only the rest.
    seed : int
        Seed of the TPE sampler (and of the measurement noise of every run).
    executor : concurrent.futures.Executor, optional
        Where the runs go (default: this machine's cores); e.g. a Dask client's executor.
    progress : bool
        Show a progress bar of the trials with the best value.
    space : list or dict, optional
        The searched settings (:func:`search_space`).
    batch_size : int
        Trials asked at once and run as one batch (>= 1). Part of the recipe: the same seed
        and batch size give the same trials.
    t_final : float
        Length of every run, s.
    preset : {"tuned", "paper"}
        The preset of a controller given by name.
    storage : str, optional
        An Optuna storage URL (e.g. ``"sqlite:///tune.db"``) to keep the study in, so that an
        interrupted tuning resumes (``study_name`` names it; default the controller kind). A
        resumed study's sampler starts afresh, so it does not retrace an uninterrupted run.
    study_name : str, optional
        The study's name in ``storage``.
    scenario : dict, optional
        Further :func:`slidercrank.simulate` arguments of every case (e.g. ``friction``).
    extra_cases : list of dict, optional
        Further cases besides ``plants`` x ``references``: each a dict of
        :func:`slidercrank.simulate` arguments (e.g. a plant with friction) over the common
        ones (``mech``, ``noise_std``, ``force_limit``, ``t_final``, ``scenario``; the plant
        ``mech`` and the default reference unless given).

    Returns
    -------
    TuneResult
        The best config, the study, the trials and the history.

    Raises
    ------
    ValueError, TypeError
        For a bad argument (named), before any run.
    ImportError
        Without Optuna (``pip install slidercrank[tune]``).
    """
    try:
        import optuna
    except ImportError as e:  # pragma: no cover - the extra is installed in the tests
        raise ImportError("sc.tune needs Optuna: pip install slidercrank[tune]") from e

    if isinstance(controller, str):
        if controller not in _CONFIGS:
            raise ValueError(
                f"controller must be one of {', '.join(_CONFIGS)} or a config, got {controller!r}"
            )
        base: ControllerConfig = _CONFIGS[controller](preset=preset)
    elif isinstance(controller, ControllerConfig):
        base = controller
    else:
        raise TypeError(
            f"controller must be a controller name or config, got {type(controller).__name__}"
        )
    kind = base.kind
    for name, v, low in (("budget", budget, 1), ("batch_size", batch_size, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name} must be an integer, got {type(v).__name__}")
        if v < low:
            raise ValueError(f"{name} must be >= {low}, got {v}")
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be a bool, got {type(progress).__name__}")
    crit = criterion if criterion is not None else Criterion()
    if not isinstance(crit, Criterion):
        raise TypeError(f"criterion must be a Criterion, got {type(crit).__name__}")
    if isinstance(noise_std, bool):
        raise TypeError("noise_std must be a number or 4 numbers, got bool")
    if isinstance(noise_std, (int, float)):
        noise = [0.0, 0.0, 0.0, float(noise_std)]
    else:
        noise = [float(v) for v in noise_std]
    if not (isinstance(force_limit, (int, float)) and force_limit > 0):
        raise ValueError(f"force_limit must be > 0, got {force_limit!r}")
    ranges = search_space(kind, space)
    if not ranges:
        raise ValueError(f"space: nothing to search for {kind}")
    cases = _cases(
        mech, references, plants, noise, float(force_limit), float(t_final), scenario or {}
    )
    if extra_cases is not None:
        if isinstance(extra_cases, Mapping) or not isinstance(extra_cases, Sequence):
            raise TypeError("extra_cases must be a list of dicts")
        common = cases[0]
        for i, extra in enumerate(extra_cases):
            if not isinstance(extra, Mapping):
                raise TypeError(f"extra_cases[{i}] must be a dict, got {type(extra).__name__}")
            case = {k: v for k, v in common.items() if k != "reference"}
            case["plant"] = common["nominal"]
            case.update(extra)
            cases.append(case)
    # Every case checked once before the study starts (errors name the argument).
    _specs([{"controller": base, "seed": int(seed), **c} for c in cases])

    dists: dict[str, optuna.distributions.BaseDistribution] = {
        n: optuna.distributions.FloatDistribution(lo, hi, log=log)
        for n, (lo, hi, log) in ranges.items()
    }
    sampler = optuna.samplers.TPESampler(seed=int(seed), constant_liar=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        direction="minimize",
        sampler=sampler,
        storage=storage,
        study_name=study_name if study_name is not None else (kind if storage else None),
        load_if_exists=storage is not None,
    )
    done = sum(1 for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE)
    remaining = max(int(budget) - done, 0)
    bar: Any = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(budget), initial=done, desc=f"tuning {kind}", unit="trial")
    try:
        while remaining > 0:
            k = min(int(batch_size), remaining)
            trials = [study.ask(dists) for _ in range(k)]
            configs = [_config_of(base, t.params) for t in trials]
            specs = _specs(
                [{"controller": cfg, "seed": int(seed), **c} for cfg in configs for c in cases]
            )
            outcomes = _run_specs(
                specs,
                executor=executor,
                chunk_size=None,
                progress=False,
                threads=None,
                metrics_only=True,
            )
            n = len(cases)
            for i, t in enumerate(trials):
                runs = outcomes[i * n : (i + 1) * n]
                ok = all(isinstance(r, _Summary) and r.status == "completed" for r in runs)
                metrics = [r.metrics for r in runs if isinstance(r, _Summary)]
                if ok:
                    value, feasible = crit.value(metrics, t.params, float(force_limit))
                else:
                    value, feasible = FAILED_VALUE, False
                t.set_user_attr("feasible", bool(feasible))
                t.set_user_attr(
                    "metrics",
                    [
                        {
                            k2: float(m[k2])
                            for k2 in ("rms_e4", "max_force", "chattering")
                            if k2 in m
                        }
                        for m in metrics
                    ],
                )
                study.tell(t, float(value))
            remaining -= k
            if bar is not None:
                bar.update(k)
                bar.set_postfix(best=f"{study.best_value:.4g}")
    finally:
        if bar is not None:
            bar.close()
    best = study.best_trial
    return TuneResult(
        controller=kind,
        config=_config_of(base, best.params),
        settings={k: float(v) for k, v in best.params.items()},
        value=float(best.values[0]),
        feasible=bool(best.user_attrs.get("feasible", False)),
        study=study,
        space=ranges,
    )
