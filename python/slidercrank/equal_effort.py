"""Equal effort: every controller tuned by one tuner with one budget, compared on the same cases.

``python -m slidercrank.equal_effort --out results/equal_effort`` (``make equal-effort``) tunes
the PID, the WNN, both computed torques, the SMC and the hybrid, each over its whole setting
space with a search range in the Rust schema plus the observer's ``wn`` and ``zeta``, with
:func:`slidercrank.tune` (Optuna TPE), the same budget of trials, seed and criterion, on the
same family of cases (:data:`TUNING_PLANTS` x :data:`TUNING_REFERENCES` and
:data:`TUNING_DISTURBED`, 10 um slider noise, 40 N); then the ablation of the hybrid
(:data:`ABLATION`: each variant a setting of the schema, tuned with the same budget); then
evaluates every tuned variant on the cases of :func:`evaluation_cases` (which no tuning sees)
and writes to the folder:

* ``table.md``: the comparison (RMS e4 per case and controller), the ablation, the verdict on
  the issue's targets, the budget and the run time;
* ``history_<variant>.csv``: each tuning's trials (number, value, best so far, feasible, the
  settings); ``history.png``: the best value so far of every tuning;
* ``tuned/<variant>.json``: each tuned configuration (settings, observer settings, value).
  A variant whose file exists is not tuned again (``--force`` retunes), so an interrupted run
  resumes.

``--write-rust PATH`` writes the tuned constants of the main controllers to the generated Rust
file that the control crate's ``tuned()`` constructors read (:func:`rust_source`).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slidercrank import _native
from slidercrank.batch import _run_specs, _specs, _Summary
from slidercrank.simulate import ControllerConfig
from slidercrank.tune import _CONFIGS, Criterion, TuneResult, search_space, tune

__all__ = [
    "ABLATION",
    "MAIN",
    "Variant",
    "evaluation_cases",
    "main",
    "run",
    "rust_source",
]

#: Trials per tuning, the sampler's seed and the trials asked at once (the recipe).
BUDGET = 200
SEED = 1
BATCH_SIZE = 8
T_FINAL = 10.0
WINDOW = (2.5, 10.0)
FORCE_LIMIT = 40.0
#: 10 um Gaussian noise on the measured slider position (rad, rad, rad, m).
NOISE = (0.0, 0.0, 0.0, 1e-5)
#: The Monte Carlo of the evaluation: seed, plants, range of each factor, the drawn parameters.
MC_SEED = 424242
MC_PLANTS = 100
MC_RANGE = (0.7, 1.3)
MC_PARAMS = ("m1", "m2", "m3", "izz1", "izz2", "izz3")
#: Inertia factors of the tuning plants (every mass and inertia scaled alike).
TUNING_FACTORS = (0.7, 1.0, 1.3)
#: The disturbed tuning case: the nominal plant with crank friction and load (not the
#: evaluation's disturbed case, which is 1.3x with other values).
TUNING_DISTURBED = {"friction": 0.02, "coulomb": 0.05, "load_torque": 0.1}
#: Search range of the surface's integral gain in the variants that tune it, 1/s^2.
LAMBDA_I_RANGE = (1.0, 1e4, True)
#: The observer's settings every tuning searches besides the controller's own.
OBSERVER_SPACE = ("observer.wn", "observer.zeta")


def tuning_references() -> list[Any]:
    """The two references of every tuning: the paper's sine and a two-tone multi-sine."""
    return [
        _native.Sine(),
        _native.MultiSine(offset=0.3, amplitudes=[0.2, 0.05], omegas=[1.5, 4.0], phases=[0.0, 0.5]),
    ]


@dataclass(frozen=True)
class Variant:
    """One tuned configuration: a controller kind, settings held fixed, the searched space."""

    name: str
    kind: str
    description: str
    #: Settings held at these values (not searched).
    fixed: Mapping[str, float | bool] = field(default_factory=dict)
    #: Searched settings of the schema that are not searched (dropped from the default space).
    drop: tuple[str, ...] = ()
    #: Searched settings with an explicit range, ``name: (low, high, log)``.
    extra: Mapping[str, tuple[float, float, bool]] = field(default_factory=dict)
    #: Further simulate arguments of every run, tuning and evaluation alike.
    scenario: Mapping[str, Any] = field(default_factory=dict)

    def space(self) -> dict[str, tuple[float, float, bool]]:
        """The searched ranges: the kind's schema ranges and the observer's, minus ``drop``,
        plus ``extra``."""
        names = [n for n in search_space(self.kind) if n not in self.drop]
        out = search_space(self.kind, [*names, *OBSERVER_SPACE])
        out.update(self.extra)
        return out

    def base(self) -> ControllerConfig:
        """The tuned preset with the fixed settings."""
        cls = _CONFIGS[self.kind]
        return cls(preset="tuned", observer=None, **dict(self.fixed))


_ADAPTATION = ("rate_a", "rate_m", "rate_d", "rate_theta", "rate_w", "sigma", "e_modification")

#: The compared controllers (the hybrid in its shipped form: e-modification, observer).
MAIN: tuple[Variant, ...] = (
    Variant("pid", "pid", "PID"),
    Variant("wnn", "wnn", "Wai's WNN"),
    Variant("computed_torque", "computed_torque", "computed torque (paper form)"),
    Variant("computed_torque_full", "computed_torque_full", "full computed torque"),
    Variant("smc", "smc", "SMC alone (the hybrid with its network off)"),
    Variant("hybrid", "hybrid", "hybrid SRWNN + SMC, e-modification (shipped law)"),
)

#: The ablation of the hybrid: each a setting of the schema, tuned with the same budget.
ABLATION: tuple[Variant, ...] = (
    Variant(
        "hybrid_frozen", "hybrid", "network on, frozen (no adaptation)",
        fixed={"adapt": False}, drop=_ADAPTATION,
    ),
    Variant(
        "hybrid_paper_law", "hybrid",
        "the paper's law (eq. 52: plain truncated gradient; no leak, projection or clip)",
        fixed={"sigma": 0.0, "e_modification": 0.0, "radius": 0.0, "dead_zone": 0.0,
               "s4_limit": 0.0, "normalize": False, "exact_gradient": False},
        drop=("sigma", "e_modification"),
    ),
    Variant(
        "hybrid_projection", "hybrid",
        "projection (radius 30) and dead zone (1e-4 m/s), no leak",
        fixed={"sigma": 0.0, "e_modification": 0.0}, drop=("sigma", "e_modification"),
    ),
    Variant(
        "hybrid_sigma", "hybrid", "sigma-modification only (no e-modification)",
        fixed={"e_modification": 0.0}, drop=("e_modification",),
    ),
    Variant(
        "hybrid_true_velocity", "hybrid", "true velocities instead of the observer's (bound)",
        scenario={"true_velocity": True},
    ),
    Variant(
        "smc_integral", "smc", "SMC with an integral term in the surface (lambda_i)",
        extra={"lambda_i": LAMBDA_I_RANGE},
    ),
    Variant(
        "hybrid_integral", "hybrid", "hybrid with an integral term in the surface (lambda_i)",
        extra={"lambda_i": LAMBDA_I_RANGE},
    ),
)  # fmt: skip

VARIANTS: dict[str, Variant] = {v.name: v for v in (*MAIN, *ABLATION)}


@dataclass(frozen=True)
class Case:
    """One evaluation case: a reference on a true plant, with its own run arguments."""

    key: str
    description: str
    args: Mapping[str, Any]


def monte_carlo_plants(n: int = MC_PLANTS, seed: int = MC_SEED) -> list[Any]:
    """``n`` plants, each of :data:`MC_PARAMS` drawn independently in :data:`MC_RANGE` x
    nominal (one row of draws per plant, in that order)."""
    nom = _native.SliderCrank()
    f = np.random.default_rng(seed).uniform(*MC_RANGE, size=(n, len(MC_PARAMS)))
    return [
        nom.replace(**{p: float(k) * getattr(nom, p) for p, k in zip(MC_PARAMS, row, strict=True)})
        for row in f
    ]


def evaluation_cases(mc: int = MC_PLANTS) -> tuple[list[Case], list[Case], list[Case]]:
    """The issue's cases, the held-out references H1-H7 and the Monte Carlo (none tuned on)."""
    from slidercrank import training

    nom = _native.SliderCrank()
    paper = _native.Sine()
    cases = [
        Case("N0", "nominal plant", {"plant": nom}),
        Case("P1", "0.7x masses and inertias", {"plant": nom.scaled_inertia(0.7)}),
        Case("P2", "1.3x", {"plant": nom.scaled_inertia(1.3)}),
        Case("P3", "1.5x", {"plant": nom.scaled_inertia(1.5)}),
        Case("P4", "connecting rod 5% longer",
             {"plant": nom.replace(l2=1.05 * nom.l2, lc2=1.05 * nom.lc2)}),
        Case("D", "1.3x, friction 0.03, Coulomb 0.08, load 0.15",
             {"plant": nom.scaled_inertia(1.3), "friction": 0.03, "coulomb": 0.08,
              "load_torque": 0.15}),
        Case("MS", "0.8x, 0.3 + 0.07 sin(1.7t) + 0.05 sin(3.1t + 1)",
             {"plant": nom.scaled_inertia(0.8),
              "reference": _native.MultiSine(offset=0.3, amplitudes=[0.07, 0.05],
                                             omegas=[1.7, 3.1], phases=[0.0, 1.0])}),
        Case("Q", "4096-count crank encoder, 10 um slider grid, 20 um noise",
             {"plant": nom, "quant_rad": 2 * math.pi / 4096, "quant_m": 1e-5,
              "noise_std": [0.0, 0.0, 0.0, 2e-5]}),
    ]  # fmt: skip
    for c in cases:
        c.args.setdefault("reference", paper)  # type: ignore[attr-defined]
    held = [
        Case(m.name, m.describe(), {"plant": nom, "reference": m.reference})
        for m in training.held_out(T_FINAL)
    ]
    mcs = [
        Case(f"MC{i}", "Monte Carlo plant", {"plant": p, "reference": paper})
        for i, p in enumerate(monte_carlo_plants(mc))
    ]
    return cases, held, mcs


def _common() -> dict[str, Any]:
    return {
        "nominal": _native.SliderCrank(),
        "t_final": T_FINAL,
        "window": WINDOW,
        "force_limit": FORCE_LIMIT,
        "noise_std": list(NOISE),
        "seed": 0,
    }


def _metrics(config: ControllerConfig, v: Variant, cases: Sequence[Case]) -> list[dict[str, float]]:
    specs = [{**_common(), **dict(v.scenario), **dict(c.args), "controller": config} for c in cases]
    outs = _run_specs(
        _specs(specs), executor=None, chunk_size=None, progress=False, threads=None,
        metrics_only=True,
    )  # fmt: skip
    res = []
    for o in outs:
        if isinstance(o, _Summary) and o.status == "completed":
            res.append({k: float(o.metrics[k]) for k in ("rms_e4", "max_force", "chattering")})
        else:
            res.append({"rms_e4": math.inf, "max_force": math.inf, "chattering": math.inf})
    return res


def _tune(v: Variant, budget: int, seed: int) -> TuneResult:
    nom = _native.SliderCrank()
    return tune(
        v.base(), mech=nom, references=tuning_references(),
        plants=[nom.scaled_inertia(f) for f in TUNING_FACTORS], noise_std=list(NOISE),
        force_limit=FORCE_LIMIT, criterion=Criterion(), budget=budget, seed=seed,
        space=v.space(), batch_size=BATCH_SIZE, t_final=T_FINAL,
        scenario={"window": WINDOW, **dict(v.scenario)},
        extra_cases=[{"plant": nom, **TUNING_DISTURBED}], progress=True,
    )  # fmt: skip


def _write_history(path: Path, r: TuneResult) -> None:
    names = sorted(r.space)
    lines = [",".join(["trial", "value", "best", "feasible", *names])]
    best = math.inf
    for t in r.study.trials:
        if t.value is None:
            continue
        best = min(best, float(t.value))
        row = [str(t.number), repr(float(t.value)), repr(best),
               str(int(bool(t.user_attrs.get("feasible", False))))]  # fmt: skip
        row += [repr(float(t.params[n])) for n in names]
        lines.append(",".join(row))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _load(path: Path, v: Variant) -> tuple[ControllerConfig, dict[str, Any]]:
    d = json.loads(path.read_text(encoding="utf-8"))
    cfg = _CONFIGS[v.kind](preset="tuned", observer=d["observer"], **d["settings"])
    return cfg, d


def _fmt(x: float) -> str:
    return f"{x * 1e3:.4f}" if math.isfinite(x) else "diverged"


def _num(v: Any) -> str:
    return str(v) if isinstance(v, bool) else f"{float(v):.4g}"


def _table(
    names: Sequence[str], rows: Mapping[str, Mapping[str, float]], keys: Sequence[tuple[str, str]]
) -> list[str]:
    out = ["| case | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
    for key, desc in keys:
        vals = [rows[n][key] for n in names]
        best = min(vals)
        cells = [f"**{_fmt(x)}**" if x == best else _fmt(x) for x in vals]
        out.append(f"| {key}: {desc} | " + " | ".join(cells) + " |")
    return out


def run(
    out: Path,
    *,
    budget: int = BUDGET,
    seed: int = SEED,
    only: Sequence[str] | None = None,
    mc: int = MC_PLANTS,
    force: bool = False,
    log: Any = print,
) -> dict[str, dict[str, float]]:
    """Tunes every variant not yet tuned in ``out``, evaluates all and writes the files.

    Returns the evaluation, ``variant: case key: RMS e4 (m)``.
    """
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuned").mkdir(exist_ok=True)
    wanted = list(only) if only else list(VARIANTS)
    for n in wanted:
        if n not in VARIANTS:
            raise ValueError(f"unknown variant {n!r} (valid: {', '.join(VARIANTS)})")
    times: dict[str, float] = {}
    for n in wanted:
        v = VARIANTS[n]
        path = out / "tuned" / f"{n}.json"
        if path.exists() and not force:
            continue
        log(f"tuning {n}: {budget} trials over {', '.join(sorted(v.space()))}")
        t1 = time.perf_counter()
        r = _tune(v, budget, seed)
        times[n] = time.perf_counter() - t1
        own = {k: val for k, val in r.config.settings().items()}
        d = {
            "variant": n, "kind": v.kind, "settings": own, "observer": r.config.observer,
            "value": r.value, "feasible": r.feasible, "budget": budget, "seed": seed,
            "seconds": times[n], "date": datetime.date.today().isoformat(),
        }  # fmt: skip
        path.write_text(json.dumps(d, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        _write_history(out / f"history_{n}.csv", r)
        log(f"  {n}: value {r.value * 1e3:.4f} mm (feasible {r.feasible}) in {times[n]:.0f} s")

    cases, held, mcs = evaluation_cases(mc)
    evaluated: dict[str, dict[str, float]] = {}
    extras: dict[str, dict[str, Any]] = {}
    for n in VARIANTS:
        path = out / "tuned" / f"{n}.json"
        if not path.exists():
            continue
        v = VARIANTS[n]
        cfg, d = _load(path, v)
        log(f"evaluating {n}")
        m = _metrics(cfg, v, [*cases, *held, *mcs])
        row = {c.key: x["rms_e4"] for c, x in zip([*cases, *held], m, strict=False)}
        mce = [x["rms_e4"] for x in m[len(cases) + len(held) :]]
        row["MCmed"] = float(np.median(mce)) if mce else math.nan
        row["MCworst"] = float(np.max(mce)) if mce else math.nan
        row["Hworst"] = max(row[c.key] for c in held)
        evaluated[n] = row
        extras[n] = {
            "peak": max(x["max_force"] for x in m),
            "chatter_n0": m[0]["chattering"],
            "chatter_max": max(x["chattering"] for x in m[: len(cases) + len(held)]),
            "diverged": sum(1 for x in m if not math.isfinite(x["rms_e4"])),
            "value": d["value"], "feasible": d["feasible"], "seconds": d.get("seconds"),
            "budget": d["budget"], "seed": d["seed"],
            "settings": d["settings"], "observer": d["observer"],
        }  # fmt: skip
    text = _report(evaluated, extras, cases, held, mc, time.perf_counter() - t0)
    (out / "table.md").write_text(text, encoding="utf-8")
    _figure(out)
    (out / "evaluation.json").write_text(
        json.dumps({"rms_e4": evaluated, "extras": extras}, indent=2, sort_keys=True) + "\n",
        encoding="utf-8",
    )
    log(text)
    return evaluated


def _verdict(ev: Mapping[str, Mapping[str, float]], held: Sequence[Case]) -> list[str]:
    if not all(n in ev for n in ("hybrid", "pid", "wnn")):
        return ["(the verdict needs the hybrid, the PID and the WNN)"]
    h, base = ev["hybrid"], {n: ev[n] for n in ("pid", "wnn")}
    out = []
    for key in ("MCmed", "MCworst", "P2", "P3", "D"):
        best = min(base.values(), key=lambda r: r[key])
        who = min(base, key=lambda n: base[n][key])
        ok = h[key] < best[key]
        out.append(
            f"- hybrid leads PID and WNN on {key}: {'yes' if ok else 'no'} "
            f"(hybrid {_fmt(h[key])} mm, best of them {who} {_fmt(best[key])} mm)"
        )
    main = [v.name for v in MAIN if v.name in ev]
    for key in ["N0", *(c.key for c in held)]:
        best_n = min(main, key=lambda n: ev[n][key])
        ok = h[key] <= 2 * ev[best_n][key]
        out.append(
            f"- hybrid within 2x of the best on {key}: {'yes' if ok else 'no'} "
            f"(hybrid {_fmt(h[key])} mm, best {best_n} {_fmt(ev[best_n][key])} mm)"
        )
    return out


def _report(
    ev: Mapping[str, Mapping[str, float]],
    extras: Mapping[str, Mapping[str, Any]],
    cases: Sequence[Case],
    held: Sequence[Case],
    mc: int,
    seconds: float,
) -> str:
    main_names = [v.name for v in MAIN if v.name in ev]
    abl_names = [n for n in ("hybrid", "smc", *(v.name for v in ABLATION)) if n in ev]
    keys = [(c.key, c.description) for c in cases]
    keys += [("MCmed", f"Monte Carlo median ({mc} plants)"), ("MCworst", "Monte Carlo worst")]
    keys += [(c.key, c.description) for c in held]
    lines = [
        "# Equal effort: every controller tuned alike",
        "",
        "Generated by `python -m slidercrank.equal_effort` (`make equal-effort`); do not edit.",
        "",
        "RMS e4 over [2.5, 10] s, mm (best of each row in bold), 10 um slider noise (seed 0), "
        "40 N, the observer in the loop, controllers built on the nominal model.",
        "",
    ]
    lines += _table(main_names, ev, keys)
    lines += ["", "Peak force (N, every case), chattering (N/s: nominal case / worst of the "
              "cases and references), tuning:", "",
              "| controller | peak force | chattering | diverged | tuned value (mm) | "
              "feasible | trials | seed | tuning time (s) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for n in [*main_names, *(a for a in abl_names if a not in main_names)]:
        e = extras[n]
        secs = f"{e['seconds']:.0f}" if e.get("seconds") is not None else "?"
        lines.append(
            f"| {n} | {e['peak']:.1f} | {e['chatter_n0']:.0f} / {e['chatter_max']:.0f} | "
            f"{e['diverged']} | {e['value'] * 1e3:.4f} | {e['feasible']} | {e['budget']} | "
            f"{e['seed']} | {secs} |"
        )
    lines += ["", "## Verdict on issue 21's targets", "", *_verdict(ev, held), ""]
    if len(abl_names) > 1:
        akeys = [("N0", "nominal"), ("P2", "1.3x"), ("P3", "1.5x"), ("D", "disturbed"),
                 ("MCmed", "MC median"), ("MCworst", "MC worst"),
                 ("Hworst", "worst H1-H7")]  # fmt: skip
        lines += ["## Ablation of the hybrid (same budget each)", ""]
        lines += ["| variant | " + " | ".join(d for _, d in akeys) + " |",
                  "| --- |" + " --- |" * len(akeys)]  # fmt: skip
        for n in abl_names:
            lines.append(
                f"| {n}: {VARIANTS[n].description} | "
                + " | ".join(_fmt(ev[n][k]) for k, _ in akeys)
                + " |"
            )
        lines.append("")
    lines += ["## Tuned settings", ""]
    for n, e in extras.items():
        own = ", ".join(f"{k} = {_num(v)}" for k, v in sorted(e["settings"].items()))
        obs = ", ".join(f"{k} = {_num(v)}" for k, v in sorted(e["observer"].items()))
        lines.append(f"- {n}: {own}; observer {obs}")
    lines.append("")
    lines.append(f"Total time of this command: {seconds:.0f} s.")
    return "\n".join(lines) + "\n"


def _figure(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for n in VARIANTS:
        p = out / f"history_{n}.csv"
        if not p.exists():
            continue
        rows = [r.split(",") for r in p.read_text(encoding="utf-8").splitlines()[1:]]
        best = np.array([float(r[2]) for r in rows])
        ax.semilogy(np.arange(best.size), best * 1e3, label=n)
    ax.set_xlabel("trial")
    ax.set_ylabel("best criterion value so far (mm; > 1000: infeasible)")
    ax.set_title("equal-effort tuning histories")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "history.png", dpi=120)
    plt.close(fig)


def rust_source(out: Path, command: str) -> str:
    """The generated Rust file of the main controllers' tuned constants (``out/tuned/*.json``).

    One ``pub const`` per tuned setting, ``<VARIANT>_<SETTING>`` (observer settings as
    ``<VARIANT>_OBSERVER_<SETTING>``), documented with the schema's meaning and unit; the header
    names the command, the budget, the seed and the date of the tunings.
    """
    schema = _native.closed_loop_schema()
    obs_info = {s["name"]: s for s in schema["observer"]}
    body: list[str] = []
    meta: set[tuple[int, int, str]] = set()
    for v in MAIN:
        path = out / "tuned" / f"{v.name}.json"
        if not path.exists():
            raise ValueError(f"{path} is missing: run the tuning of {v.name} first")
        d = json.loads(path.read_text(encoding="utf-8"))
        meta.add((int(d["budget"]), int(d["seed"]), str(d["date"])))
        info = {s["name"]: s for s in schema["controllers"][v.kind]}
        body.append(f"// {v.description}: criterion value {float(d['value']) * 1e3:.4f} mm.")
        items = [(k, val, info[k], "") for k, val in sorted(d["settings"].items())]
        items += [(k, val, obs_info[k], "OBSERVER_") for k, val in sorted(d["observer"].items())]
        for k, val, si, prefix in items:
            unit = f" ({si['unit']})" if si["unit"] else ""
            what = "observer: " if prefix else ""
            body.append(f"/// {v.description}, {what}{si['doc']}{unit}.")
            name = f"{v.name}_{prefix}{k}".upper()
            if isinstance(val, bool):
                body.append(f"pub const {name}: bool = {'true' if val else 'false'};")
            else:
                body.append(f"pub const {name}: f64 = {float(val)!r};")
        body.append("")
    (budget, seed, date) = sorted(meta)[-1] if meta else (0, 0, "?")
    if len(meta) > 1:
        raise ValueError(f"the tunings differ in budget, seed or date: {sorted(meta)}")
    head = [
        "//! The tuned constants of every controller, from the equal-effort tuning (generated,",
        "//! do not edit).",
        "//!",
        f"//! Written by `{command}` from the tunings of",
        "//! `python -m slidercrank.equal_effort` (Optuna TPE, "
        f"{budget} trials per controller, seed {seed},",
        f"//! {date}; the cases and the criterion: `docs/equal-effort.md`). Observer settings are",
        "//! each controller's own tuned observer (`wn`, `zeta` of `ObserverConfig::tuned`).",
        "",
    ]
    return "\n".join(head + body).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (``python -m slidercrank.equal_effort --help``)."""
    ap = argparse.ArgumentParser(prog="python -m slidercrank.equal_effort", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("results/equal_effort"))
    ap.add_argument("--budget", type=int, default=BUDGET, help="trials per tuning")
    ap.add_argument("--seed", type=int, default=SEED, help="seed of the sampler")
    ap.add_argument("--only", default=None, help="comma-separated variants (default: all)")
    ap.add_argument("--mc", type=int, default=MC_PLANTS, help="Monte Carlo plants")
    ap.add_argument("--force", action="store_true", help="retune variants already tuned")
    ap.add_argument(
        "--write-rust", type=Path, default=None, metavar="PATH",
        help="write the main controllers' tuned constants (from --out) to PATH and stop",
    )  # fmt: skip
    a = ap.parse_args(argv)
    if a.write_rust is not None:
        cmd = f"python -m slidercrank.equal_effort --out {a.out} --write-rust {a.write_rust}"
        a.write_rust.write_text(rust_source(a.out, cmd), encoding="utf-8")
        print(f"wrote {a.write_rust}")
        return 0
    only = a.only.split(",") if a.only else None
    run(a.out, budget=a.budget, seed=a.seed, only=only, mc=a.mc, force=a.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
