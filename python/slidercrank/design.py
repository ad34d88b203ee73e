"""Design every controller for a mechanism of one's own, with equal effort, in one command.

``slidercrank design mech.toml --out DIR`` (or :func:`design`) reads a mechanism file,
derives the hybrid's normalization (:func:`slidercrank.hybrid_normalization`), builds teacher
data on that mechanism, trains the hybrid's network, tunes every controller with the same
budget of trials and criterion (:func:`slidercrank.tune`), evaluates all of them on held-out
references of the family and on a Monte Carlo of plant mismatch, and writes to ``DIR``:

* ``network_f64.srwnn``, ``network_f32.srwnn``: the trained network's weight blobs (version 2,
  with the normalization);
* ``design.rs``: the network (``to_rust``) and the tuned hybrid's and observer's settings as
  Rust ``const``s, and ``design_config()``: the complete f32 hybrid and observer configuration;
* ``design.h``: the same complete configuration as ``SC_DESIGN``, an initializer of the C ABI's
  ``ScDesign`` (``slidercrank.h``), for ``sc_design_init``;
* ``report.md`` with figures (``*.png``): the comparison table, tracking error and force on a
  held-out reference, the Monte Carlo distribution per controller, the tuning histories;
* ``mech.toml``: the mechanism file it was made from; ``tuned.json``: every tuned config.

The same file and seed give the same files. The mechanism file (every section optional but
``[mechanism]``; keys and defaults in :data:`SCHEMA`)::

    [mechanism]            # sc.SliderCrank's keywords: l1, l2, lc1, lc2, m1, m2, m3,
    l1 = 0.15              # izz1, izz2, izz3, gravity (defaults: the paper's)
    l2 = 0.45
    lc1 = 0.075
    lc2 = 0.225
    [actuator]
    force_limit = 40.0     # N
    dt = 0.001             # controller sample time, s
    [references]
    omega = 2.0            # the family's characteristic frequency, rad/s
    train = 16             # family references the network is trained on
    tune = 2               # of them, the ones every trial runs
    held_out = 4           # family references kept out of training and tuning
    t_final = 10.0         # s
    [plants]
    inertia_range = [0.7, 1.3]   # mismatch factor range of every mass and inertia
    monte_carlo = 30             # plants drawn for the evaluation
    [noise]
    slider = 1e-5          # m, Gaussian, on the measured slider position
    [design]
    seed = 1
    budget = 40            # trials per controller
    epochs = 20            # training epochs of the network
    controllers = ["hybrid", "wnn", "pid", "smc", "computed_torque", "computed_torque_full"]
"""

from __future__ import annotations

import json
import math
import shutil
import time
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slidercrank import _native
from slidercrank.batch import _run_specs, _specs, _Summary
from slidercrank.network import SRWNN, teacher_data
from slidercrank.normalization import hybrid_normalization
from slidercrank.simulate import ControllerConfig, HybridConfig, simulate
from slidercrank.tune import _CONFIGS, Criterion, TuneResult, tune

__all__ = ["SCHEMA", "DesignResult", "design", "load_mechanism_file"]

_MECH_KEYS = ("l1", "l2", "lc1", "lc2", "m1", "m2", "m3", "izz1", "izz2", "izz3", "gravity")
#: The input features in the order of their codes (``Feature::code`` of the control crate).
_FEATURES = (
    "e4", "de4", "s4", "ref_pos", "ref_vel", "ref_acc", "sin_ref_theta", "cos_ref_theta",
    "ref_omega", "ref_alpha", "sin_theta", "cos_theta", "omega", "slider_vel",
)  # fmt: skip
ALL_CONTROLLERS = ("hybrid", "wnn", "pid", "smc", "computed_torque", "computed_torque_full")

#: Every key of a mechanism file: section -> key -> (type, default, check, what it must be).
SCHEMA: dict[str, dict[str, tuple[type, Any, Callable[[Any], bool], str]]] = {
    "mechanism": {k: (float, None, lambda v: math.isfinite(v), "finite") for k in _MECH_KEYS},
    "actuator": {
        "force_limit": (float, 40.0, lambda v: v > 0, "> 0"),
        "dt": (float, 1e-3, lambda v: 0 < v <= 0.01, "in (0, 0.01] s"),
    },
    "references": {
        "omega": (float, 2.5133, lambda v: 0 < v < 100, "in (0, 100) rad/s"),
        "train": (int, 16, lambda v: v >= 1, ">= 1"),
        "tune": (int, 2, lambda v: v >= 1, ">= 1"),
        "held_out": (int, 4, lambda v: v >= 1, ">= 1"),
        "t_final": (float, 10.0, lambda v: 0.1 <= v <= 60, "in [0.1, 60] s"),
    },
    "plants": {
        "inertia_range": (list, [0.7, 1.3], lambda v: _range_ok(v), "[low, high], 0 < low <= high"),
        "monte_carlo": (int, 30, lambda v: v >= 1, ">= 1"),
    },
    "noise": {"slider": (float, 1e-5, lambda v: v >= 0, ">= 0 m")},
    "design": {
        "seed": (int, 1, lambda v: v >= 0, ">= 0"),
        "budget": (int, 40, lambda v: v >= 1, ">= 1"),
        "epochs": (int, 20, lambda v: v >= 1, ">= 1"),
        "controllers": (list, list(ALL_CONTROLLERS), lambda v: _controllers_ok(v),
                        f"a list of {', '.join(ALL_CONTROLLERS)}"),
    },
}  # fmt: skip


def _range_ok(v: list[Any]) -> bool:
    return (
        len(v) == 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        and 0 < v[0] <= v[1] < 10
    )


def _controllers_ok(v: list[Any]) -> bool:
    return bool(v) and all(c in ALL_CONTROLLERS for c in v) and len(set(v)) == len(v)


def load_mechanism_file(path: str | Path) -> tuple[dict[str, dict[str, Any]], _native.SliderCrank]:
    """Reads and validates a mechanism file.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    (dict, SliderCrank)
        Every section with every key (defaults filled in), and the nominal mechanism.

    Raises
    ------
    ValueError
        For a file that is not TOML, an unknown section or key, a value of the wrong type or
        out of range, or a mechanism that does not assemble: the message names the key as
        ``section.key``.
    """
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{p}: not a valid TOML file: {e}") from e
    if "mechanism" not in raw:
        raise ValueError(f"{p}: mechanism: the section is missing")
    out: dict[str, dict[str, Any]] = {}
    for section in raw:
        if section not in SCHEMA:
            raise ValueError(f"{p}: {section}: unknown section (valid: {', '.join(SCHEMA)})")
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise ValueError(f"{p}: {section}: must be a table")
        for k in given:
            if k not in keys:
                raise ValueError(f"{p}: {section}.{k}: unknown key (valid: {', '.join(keys)})")
        vals: dict[str, Any] = {}
        for k, (ty, default, check, what) in keys.items():
            if k not in given:
                if default is not None:
                    vals[k] = default
                continue
            v = given[k]
            if ty is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, ty) or isinstance(v, bool):
                raise ValueError(
                    f"{p}: {section}.{k}: must be {ty.__name__}, got {type(v).__name__} {v!r}"
                )
            if not check(v):
                raise ValueError(f"{p}: {section}.{k}: must be {what}, got {v!r}")
            vals[k] = v
        out[section] = vals
    if out["references"]["tune"] > out["references"]["train"]:
        raise ValueError(f"{p}: references.tune: must be <= references.train")
    try:
        mech = _native.SliderCrank(**out["mechanism"])
    except (ValueError, TypeError) as e:
        raise ValueError(f"{p}: mechanism.{_key_of(str(e))}: {e}") from e
    return out, mech


def _key_of(message: str) -> str:
    """The mechanism key a SliderCrank error names (its message starts with it)."""
    for k in _MECH_KEYS:
        if message.startswith(k) or f" {k} " in message or f"{k}:" in message:
            return k
    return "?"


@dataclass
class DesignResult:
    """What :func:`design` returns (and wrote)."""

    #: The output folder.
    out: Path
    #: The trained network (with its normalization).
    network: SRWNN
    #: The tuning of every controller, by name.
    tuning: dict[str, TuneResult]
    #: One row per controller: held-out and Monte Carlo RMS e4 (m), peak force, chattering.
    table: list[dict[str, Any]]
    #: Wall time of the design, s (printed, not written: the files do not depend on it).
    seconds: float


def _mc_plants(mech: _native.SliderCrank, lo: float, hi: float, n: int, seed: int) -> list[Any]:
    """``n`` plants with every mass and inertia scaled by its own factor in ``[lo, hi]``."""
    rng = np.random.default_rng(seed)
    p = dict(mech.params())
    keys = ("m1", "m2", "m3", "izz1", "izz2", "izz3")
    out = []
    for _ in range(n):
        f = rng.uniform(lo, hi, len(keys))
        q = {k: float(p[k]) for k in _MECH_KEYS if k in p}
        for k, fk in zip(keys, f, strict=True):
            q[k] = q[k] * float(fk)
        out.append(_native.SliderCrank(**q))
    return out


def _metrics(specs: list[dict[str, Any]]) -> list[dict[str, float]]:
    outs = _run_specs(
        _specs(specs), executor=None, chunk_size=None, progress=False, threads=None,
        metrics_only=True,
    )  # fmt: skip
    res = []
    for o in outs:
        if isinstance(o, _Summary) and o.status == "completed":
            res.append(o.metrics)
        else:
            res.append({"rms_e4": math.inf, "max_force": math.inf, "chattering": math.inf})
    return res


def _f32(v: float) -> str:
    """The f32 value of ``v`` as the shortest decimal that reads back to it exactly (as an
    ``f32`` in Rust and a ``float`` in C: both parse it with correct rounding)."""
    x = np.float32(v)
    if x != 0 and (abs(x) < 1e-4 or abs(x) >= 1e16):
        return np.format_float_scientific(x, unique=True, trim="-")
    return np.format_float_positional(x, unique=True, trim="0")


def _resolved(net: SRWNN, cfg: ControllerConfig, mech: Any, force_limit: float) -> dict[str, Any]:
    """Every field of the tuned hybrid and its observer, as a run configures them (Rust)."""
    full: dict[str, Any] = _native.design_config(
        cfg.overrides(), network=net.to_bytes("f64"), nominal=mech, force_limit=force_limit
    )
    return full


def _rust_source(name: str, net: SRWNN, cfg: ControllerConfig, header: str,
                 full: dict[str, Any]) -> str:  # fmt: skip
    lines = [header, "", net.to_rust("DESIGN_WEIGHTS", "f32"), ""]
    lines.append("/// The designed hybrid's tuned settings (schema names, SI units).")
    for k, v in sorted(cfg.settings().items()):
        lines.append(f"pub const HYBRID_{k.upper()}: f32 = {_f32(float(v))}_f32;")
    for k, v in sorted(cfg.observer.items()):
        lines.append(f"pub const OBSERVER_{k.upper()}: f32 = {_f32(float(v))}_f32;")

    def r(key: str) -> str:
        v = float(full[key])
        return "f32::INFINITY" if math.isinf(v) else f"{_f32(v)}_f32"

    def r4(key: str) -> str:
        return "[" + ", ".join(f"{_f32(v)}_f32" for v in full[key]) + "]"

    def sw(key: str) -> str:
        v = float(full[key])
        if v == 0:
            return "sc::observer::Switching::Sign"
        return f"sc::observer::Switching::Saturation {{ boundary_layer: {_f32(v)}_f32 }}"

    def b(key: str) -> str:
        return "true" if full[key] else "false"

    mp = ", ".join(f"{k}: {_f32(v)}_f32" for k, v in full["mechanism"].items())
    limit = ("sc::control::ForceLimit::none()" if math.isinf(full["force_limit"]) else
             f"sc::control::ForceLimit::new({r('force_limit')})"
             '.ok_or(sc::control::ConfigError::NotPositive("force_limit"))?')  # fmt: skip
    law = "PaperLiteral" if full["paper_literal"] else "Usual"
    grad = "Exact" if full["exact_gradient"] else "Truncated"
    term = ("Constrained", "Unconstrained", "None")[int(full["observer_model_term"])]
    proj = "Tangent" if full["observer_project"] else "None"
    lines += [
        "",
        "/// The complete designed configuration, in `f32`: the hybrid (its network, gains,",
        "/// adaptation law and force limit) and its observer, both on the design's nominal",
        "/// mechanism; the same values as `design.h`'s `SC_DESIGN`. Build the controller with",
        "/// `ObservedController::new(observer, Hybrid::new(hybrid)?)`.",
        "pub fn design_config() -> Result<(slidercrank_control::hybrid::HybridConfig<f32, "
        f"{net.n_inputs}, {net.n_wavelons}>, slidercrank_control::observer::ObserverConfig<f32>), "
        "slidercrank_control::control::ConfigError> {",
        "    use slidercrank_control as sc;",
        f"    let model = sc::model::SliderCrank::new(sc::model::Params {{ {mp} }})",
        "        .map_err(sc::control::ConfigError::Model)?;",
        "    let hybrid = sc::hybrid::HybridConfig {",
        f"        smc: sc::smc::SmcConfig {{ lambda: {r('lambda')}, ka: {r('ka')}, kb: {r('kb')}, "
        f"law: sc::smc::SlidingLaw::{law}, switching: {sw('boundary_layer')}, "
        f"ds4_filter: {r('ds4_filter')}, force_limit: {limit}, "
        "lambda_i: 0.0_f32, integral_limit: sc::smc::DEFAULT_INTEGRAL_LIMIT as f32 },",
        "        model,",
        "        weights: DESIGN_WEIGHTS,",
        "        net: DESIGN_WEIGHTS_CONFIG,",
        "        inputs: DESIGN_WEIGHTS_INPUTS,",
        f"        output_scale: {r('output_scale')},",
        f"        adaptation: sc::hybrid::Adaptation {{ enabled: {b('adapt')}, "
        f"rates: sc::srwnn::PerGroup {{ a: {r('rate_a')}, m: {r('rate_m')}, d: {r('rate_d')}, "
        f"theta: {r('rate_theta')}, w: {r('rate_w')} }}, "
        f"gradient: sc::srwnn::GradientMode::{grad}, sigma: {r('sigma')}, radius: {r('radius')}, "
        f"s4_dead_zone: {r('dead_zone')}, s4_limit: {r('s4_limit')}, normalize: {b('normalize')}, "
        f"freeze_when_saturated: {b('freeze_when_saturated')}, "
        f"freeze_delay: {r('freeze_delay')}, s4_filter: {r('s4_filter')}, "
        f"e_modification: {r('e_modification')}, "
        f"authority_weighting: {b('authority_weighting')} }},",
        "    };",
        "    let observer = sc::observer::ObserverConfig {",
        "        model,",
        f"        k0: {r4('observer_k0')},",
        f"        k1: {r4('observer_k1')},",
        f"        lp: {r4('observer_lp')},",
        f"        switching: {sw('observer_boundary_layer')},",
        f"        model_term: sc::observer::ModelTerm::{term},",
        f"        projection: sc::observer::VelocityProjection::{proj},",
        f"        ki: {r4('observer_ki')},",
        f"        gate: sc::observer::Gate {{ enabled: {b('gate')}, closure: {r('gate_closure')}, "
        f"innovation_theta: {r('gate_theta')}, innovation_a: {r('gate_a')}, "
        f"reacquire_after: {r('gate_reacquire')}, arm_after: {r('gate_arm')} }},",
        "    };",
        "    Ok((hybrid, observer))",
        "}",
    ]  # fmt: skip
    return "\n".join(lines) + "\n"


def _c_header(net: SRWNN, header: str, full: dict[str, Any]) -> str:
    """``design.h``: ``SC_DESIGN``, an ``ScDesign`` of the C ABI (``slidercrank.h``)."""

    def c(v: float) -> str:
        return "INFINITY" if math.isinf(v) else f"{_f32(v)}f"

    def arr(v: Any) -> str:
        return "{" + ", ".join(c(x) for x in v) + "}"

    ints = {"paper_literal", "adapt", "exact_gradient", "normalize", "freeze_when_saturated",
            "authority_weighting", "observer_model_term", "observer_project", "gate"}  # fmt: skip
    # (C field, resolved key), in the order of the struct.
    fields = [
        ("m1_kg", "m1"), ("m2_kg", "m2"), ("m3_kg", "m3"), ("l1_m", "l1"), ("l2_m", "l2"),
        ("lc1_m", "lc1"), ("lc2_m", "lc2"), ("izz1_kg_m2", "izz1"), ("izz2_kg_m2", "izz2"),
        ("izz3_kg_m2", "izz3"), ("gravity_m_s2", "gravity"),
        ("lambda_1_s", "lambda"), ("ka_n", "ka"), ("kb_n_s_m", "kb"),
        ("boundary_layer_m_s", "boundary_layer"), ("paper_literal", "paper_literal"),
        ("ds4_filter_s", "ds4_filter"), ("force_limit_n", "force_limit"), ("weights", "weights"),
        ("d_min", "d_min"), ("sensitivity_limit", "sensitivity_limit"),
        ("input_features", "input_features"), ("input_offset", "input_offset"),
        ("input_scale", "input_scale"), ("output_scale_n", "output_scale"), ("adapt", "adapt"),
        ("rate_a", "rate_a"), ("rate_m", "rate_m"), ("rate_d", "rate_d"),
        ("rate_theta", "rate_theta"), ("rate_w", "rate_w"), ("exact_gradient", "exact_gradient"),
        ("sigma_1_s", "sigma"), ("radius", "radius"), ("dead_zone_m_s", "dead_zone"),
        ("s4_limit_m_s", "s4_limit"), ("normalize", "normalize"),
        ("freeze_when_saturated", "freeze_when_saturated"), ("freeze_delay_s", "freeze_delay"),
        ("s4_filter_s", "s4_filter"), ("e_modification_1_m", "e_modification"),
        ("authority_weighting", "authority_weighting"), ("observer_k0", "observer_k0"),
        ("observer_k1", "observer_k1"), ("observer_lp", "observer_lp"),
        ("observer_ki", "observer_ki"), ("observer_boundary_layer", "observer_boundary_layer"),
        ("observer_model_term", "observer_model_term"), ("observer_project", "observer_project"),
        ("gate", "gate"), ("gate_closure_m", "gate_closure"), ("gate_theta_rad", "gate_theta"),
        ("gate_a_m", "gate_a"), ("gate_reacquire_s", "gate_reacquire"), ("gate_arm_s", "gate_arm"),
    ]  # fmt: skip
    values = {**full, **full["mechanism"]}
    body = [
        "    .version = SC_DESIGN_VERSION,",
        f"    .n_inputs = {net.n_inputs},",
        f"    .n_wavelons = {net.n_wavelons},",
    ]
    for field, key in fields:
        v = values[key]
        if key == "input_features":
            text = "{" + ", ".join(str(int(x)) for x in v) + "}"
        elif key in ints:
            text = str(int(v))
        elif isinstance(v, list):
            text = arr(v)
        else:
            text = c(float(v))
        body.append(f"    .{field} = {text},")
    lines = [
        "/* " + header.replace("// ", "").replace("\n", "\n * ") + " */",
        "#ifndef SLIDERCRANK_DESIGN_H",
        "#define SLIDERCRANK_DESIGN_H",
        "",
        "#include <math.h>",
        '#include "slidercrank.h"',
        "",
        "/* The designed observer + hybrid controller (f32): sc_design_init(state, size,",
        " * &SC_DESIGN). Flat weights [a_k, m_jk, d_jk, theta_jk, w_j], j major; input",
        " * x_i = (feature_i - offset_i) * scale_i, feature codes as the weight blob's. */",
        "static const ScDesign SC_DESIGN = {",
        *body,
        "};",
        "",
        "#endif /* SLIDERCRANK_DESIGN_H */",
        "",
    ]
    return "\n".join(lines)


def design(
    mech_file: str | Path,
    out: str | Path,
    *,
    budget: int | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = print,
) -> DesignResult:
    """Designs, tunes and compares every controller for the mechanism of ``mech_file``.

    Parameters
    ----------
    mech_file : str or Path
        The mechanism file (module docs; validated, errors name the key).
    out : str or Path
        The folder the files go to (created).
    budget : int, optional
        Trials per controller, instead of the file's ``design.budget``.
    progress : bool
        Show progress bars (teacher data, training, every tuning).
    log : callable, optional
        Called with a line of text at each stage (default ``print``; None: quiet).

    Returns
    -------
    DesignResult
        The network, every tuning, the comparison table and the wall time.

    Raises
    ------
    ValueError
        For a bad mechanism file (naming ``section.key``) or a failed stage.
    """
    t0 = time.perf_counter()
    say = log if log is not None else (lambda _s: None)
    spec, mech = load_mechanism_file(mech_file)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    act, refs_s, pl, dz = spec["actuator"], spec["references"], spec["plants"], spec["design"]
    seed = int(dz["seed"])
    n_trials = int(budget) if budget is not None else int(dz["budget"])
    flim, dt, tf = float(act["force_limit"]), float(act["dt"]), float(refs_s["t_final"])
    lo, hi = (float(v) for v in pl["inertia_range"])
    noise = [0.0, 0.0, 0.0, float(spec["noise"]["slider"])]

    from slidercrank import training

    say("normalization from the mechanism, the family's frequency and the force limit")
    norm = hybrid_normalization(mech, omega=float(refs_s["omega"]), force_limit=flim)
    norm_spec = {k: norm[k] for k in ("features", "offset", "scale", "output_scale")}
    n_train, n_held = int(refs_s["train"]), int(refs_s["held_out"])
    say(f"drawing {n_train} training and {n_held} held-out references of the family")
    fam = training.reference_family(
        mech, n=n_train, seed=seed, t_final=tf, max_force=flim, heavy=hi
    )
    held = training.reference_family(
        mech, n=n_held, seed=seed + 1000, t_final=tf, max_force=flim, heavy=hi, exclude=fam
    )
    say(f"teacher data on {n_train} runs, training {dz['epochs']} epochs")
    x, y = teacher_data(
        mech=mech, reference=[m.reference for m in fam], runs=n_train, t_final=tf, dt=dt,
        inertia_range=(lo, hi), noise_std=noise, seed=seed, observer=True,
        theta0_offset=0.0, omega0_offset=0.0, input_spec=norm_spec,
    )  # fmt: skip
    k = min(round(0.5 / dt), x.shape[1] - 1)
    net = training.initial_network(seed=seed)
    training.fit(net, x[:, k:], y[:, k:], epochs=int(dz["epochs"]), seed=seed, progress=progress)
    net = net.with_input_spec(norm_spec)
    fit_rms = math.sqrt(2 * net.evaluate(x[:, k:], y[:, k:])) * float(norm["output_scale"])

    tune_refs = [m.reference for m in fam[: int(refs_s["tune"])]]
    tune_plants = [mech.scaled_inertia(lo), mech, mech.scaled_inertia(hi)]
    common = {"dt": dt}
    tuning: dict[str, TuneResult] = {}
    for name in dz["controllers"]:
        base = (
            HybridConfig(preset="tuned", network=net)
            if name == "hybrid"
            else _CONFIGS[name](preset="tuned")
        )
        say(f"tuning {name}: {n_trials} trials x {len(tune_refs) * len(tune_plants)} cases")
        tuning[name] = tune(
            base, mech=mech, references=tune_refs, plants=tune_plants, noise_std=noise,
            force_limit=flim, criterion=Criterion(), budget=n_trials, seed=seed,
            progress=progress, t_final=tf, scenario=common,
        )  # fmt: skip

    say(f"evaluating on {n_held} held-out references and {pl['monte_carlo']} Monte Carlo plants")
    mc = _mc_plants(mech, lo, hi, int(pl["monte_carlo"]), seed)
    base_case = {"nominal": mech, "noise_std": noise, "force_limit": flim, "t_final": tf,
                 "seed": seed, "dt": dt}  # fmt: skip
    table = []
    for name, r in tuning.items():
        held_m = _metrics(
            [{"controller": r.config, "plant": mech, "reference": m.reference, **base_case}
             for m in held]
        )  # fmt: skip
        mc_m = _metrics(
            [{"controller": r.config, "plant": p, "reference": held[0].reference, **base_case}
             for p in mc]
        )  # fmt: skip
        he = [m["rms_e4"] for m in held_m]
        me = [m["rms_e4"] for m in mc_m]
        table.append(
            {
                "controller": name,
                "tuned_value_mm": r.value * 1e3 if r.feasible else math.nan,
                "held_out_mean_mm": float(np.mean(he)) * 1e3,
                "held_out_worst_mm": float(np.max(he)) * 1e3,
                "mc_median_mm": float(np.median(me)) * 1e3,
                "mc_worst_mm": float(np.max(me)) * 1e3,
                "max_force_N": float(max(m["max_force"] for m in held_m + mc_m)),
                "max_chattering_N_s": float(max(m["chattering"] for m in held_m)),
                "mc_rms_mm": [v * 1e3 for v in me],
            }
        )

    say("writing the files")
    (out / "network_f64.srwnn").write_bytes(net.to_bytes("f64"))
    (out / "network_f32.srwnn").write_bytes(net.to_bytes("f32"))
    shutil.copyfile(mech_file, out / "mech.toml")
    header = (
        f"// Designed by `slidercrank design` (seed {seed}, {n_trials} trials per controller)\n"
        f"// for the mechanism of mech.toml; generated, do not edit."
    )
    if "hybrid" in tuning:
        hc = tuning["hybrid"].config
        full = _resolved(net, hc, mech, flim)
        (out / "design.rs").write_text(
            _rust_source("design", net, hc, header, full), encoding="utf-8"
        )
        (out / "design.h").write_text(_c_header(net, header, full), encoding="utf-8")
    tuned = {
        n: {"settings": r.config.settings(), "observer": r.config.observer, "value": r.value,
            "feasible": r.feasible}
        for n, r in tuning.items()
    }  # fmt: skip
    (out / "tuned.json").write_text(json.dumps(tuned, indent=2, sort_keys=True) + "\n")
    _figures(out, tuning, table, held, base_case, mech)
    (out / "report.md").write_text(
        _report(spec, norm, fit_rms, n_trials, table, tuning, held, len(mc)), encoding="utf-8"
    )
    seconds = time.perf_counter() - t0
    say(f"done in {seconds:.0f} s: {out}")
    return DesignResult(out=out, network=net, tuning=tuning, table=table, seconds=seconds)


def _figures(
    out: Path,
    tuning: Mapping[str, TuneResult],
    table: list[dict[str, Any]],
    held: list[Any],
    base_case: Mapping[str, Any],
    mech: _native.SliderCrank,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "slidercrank"
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, r in tuning.items():
        res = simulate(r.config, plant=mech, reference=held[0].reference, **base_case)
        ax[0].plot(res.t, res.e4 * 1e3, lw=0.8, label=name)
        ax[1].plot(res.t, res.force, lw=0.8, label=name)
    ax[0].set_ylabel("e4 (mm)")
    ax[1].set_ylabel("force (N)")
    ax[1].set_xlabel("t (s)")
    ax[0].legend(fontsize=7, ncol=3)
    ax[0].set_title(f"held-out reference: {held[0].describe()}")
    fig.tight_layout()
    fig.savefig(out / "tracking.png", dpi=100, metadata={"Software": None})
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    # A failed run (infinite error) is drawn at 1 m.
    ax.boxplot([np.minimum(row["mc_rms_mm"], 1e3) for row in table])
    ax.set_xticks(range(1, len(table) + 1), [row["controller"] for row in table])
    ax.set_yscale("log")
    ax.set_ylabel("RMS e4 (mm)")
    ax.set_title("Monte Carlo of plant mismatch")
    fig.tight_layout()
    fig.savefig(out / "monte_carlo.png", dpi=100, metadata={"Software": None})
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name, r in tuning.items():
        _, best = r.history()
        ax.semilogy(best, label=name)
    ax.set_xlabel("trial")
    ax.set_ylabel("best criterion value (m)")
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("tuning histories (equal budget)")
    fig.tight_layout()
    fig.savefig(out / "tuning.png", dpi=100, metadata={"Software": None})
    plt.close(fig)


def _report(
    spec: Mapping[str, Any],
    norm: Mapping[str, Any],
    fit_rms: float,
    n_trials: int,
    table: list[dict[str, Any]],
    tuning: Mapping[str, TuneResult],
    held: list[Any],
    n_mc: int,
) -> str:
    mech = spec["mechanism"]
    lines = [
        "# Controller design report",
        "",
        "Made by `slidercrank design` from `mech.toml` (in this folder); the same file gives "
        "the same report.",
        "",
        "## Mechanism and normalization",
        "",
        "Mechanism: "
        + (", ".join(f"{k} = {v:g}" for k, v in mech.items()) or "the paper's")
        + f"; force limit {spec['actuator']['force_limit']:g} N, sample time "
        f"{spec['actuator']['dt']:g} s, slider noise {spec['noise']['slider']:g} m.",
        "",
        "Hybrid normalization (`docs/normalization.md`): offsets "
        + ", ".join(f"{v:.4g}" for v in norm["offset"])
        + "; scales "
        + ", ".join(f"{v:.4g}" for v in norm["scale"])
        + f"; output scale {norm['output_scale']:g} N (RMS inverse-dynamics force "
        f"{norm['force_rms']:.3g} N). Network fit: {fit_rms:.3g} N RMS on the training data.",
        "",
        "## Comparison",
        "",
        f"Every controller tuned by `sc.tune` with the same budget ({n_trials} trials, TPE, seed "
        f"{spec['design']['seed']}) and the same criterion (peak force within the limit and "
        "chattering at most 1000 N/s on every case, then the worst case of RMS e4) on "
        f"{spec['references']['tune']} training references x 3 plants "
        f"({spec['plants']['inertia_range'][0]:g}x, 1x, {spec['plants']['inertia_range'][1]:g}x). "
        f"Evaluation: {len(held)} held-out references of the family on the nominal plant, and "
        f"{n_mc} Monte Carlo plants (every mass and inertia drawn in the range) on the first "
        "held-out reference. RMS e4 in mm.",
        "",
        "| controller | tuned value | held-out mean | held-out worst | MC median | MC worst "
        "| peak force (N) | chattering (N/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        lines.append(
            f"| {r['controller']} | {r['tuned_value_mm']:.4g} | {r['held_out_mean_mm']:.4g} "
            f"| {r['held_out_worst_mm']:.4g} | {r['mc_median_mm']:.4g} | {r['mc_worst_mm']:.4g} "
            f"| {r['max_force_N']:.3g} | {r['max_chattering_N_s']:.4g} |"
        )
    best = min(table, key=lambda r: r["mc_median_mm"])
    lines += [
        "",
        f"Lowest Monte Carlo median: **{best['controller']}**.",
        "",
        "Held-out references: " + "; ".join(m.describe() for m in held) + ".",
        "",
        "![tracking](tracking.png)",
        "",
        "![Monte Carlo](monte_carlo.png)",
        "",
        "![tuning](tuning.png)",
        "",
        "## Tuned settings",
        "",
    ]
    for name, tr in tuning.items():
        s = ", ".join(f"{k} = {v:.4g}" for k, v in sorted(tr.settings.items()))
        lines.append(f"- {name}: {s}")
    return "\n".join(lines) + "\n"
