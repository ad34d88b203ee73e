"""Closed-loop simulation: a controller (with its observer) driving the plant.

>>> import slidercrank as sc
>>> res = sc.simulate("computed_torque_full", t_final=3.0)
>>> res.q.shape
(3000, 4)
>>> res.metrics["rms_e4"] < 1e-3
True

The run itself happens in Rust (``slidercrank-sim``'s closed-loop runner) with the GIL
released: the controller at a fixed sample time ``dt`` with a zero-order hold, the plant
integrated between samples by Dormand–Prince, the measurement ``q`` with optional Gaussian noise
and encoder quantization, the controller's velocities from the sliding-mode observer (or the
true ones with ``true_velocity=True``), the controller and observer built on the ``nominal``
model while the plant uses ``plant`` (model mismatch). Arrays are time-first: ``res.q[:, 3]``
is the slider displacement. ``res.force[k]`` is held over ``[t_k, t_k + dt)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from slidercrank import _native
from slidercrank._native import SliderCrank

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueConfig",
    "ComputedTorqueFullConfig",
    "ControllerConfig",
    "HybridConfig",
    "PidConfig",
    "SimulationResult",
    "SmcConfig",
    "WnnConfig",
    "simulate",
]

FloatArray = NDArray[np.float64]

#: The controller kinds, by name.
CONTROLLERS = (
    "hybrid",
    "smc",
    "computed_torque",
    "computed_torque_full",
    "wnn",
    "pid",
)
PRESETS = ("paper", "tuned")
#: The observer's model terms, in the order of their codes in Rust (`MODEL_TERM_CODES`).
MODEL_TERMS = ("closed_chain", "paper", "none")


@dataclass(frozen=True)
class ControllerConfig:
    """Base of the controller configurations: a preset and overrides of its settings.

    ``preset`` is ``"paper"``, ``"tuned"`` or ``None`` (the default: the config carries no
    preset of its own, and :func:`simulate`'s ``preset=`` argument applies, else
    ``"tuned"``). A config that carries a preset always runs with it; passing a different
    ``preset=`` to :func:`simulate` with it is a ``ValueError``.

    Every field left at ``None`` keeps the preset's value; the others override it (the Rust
    configs of ``slidercrank-control`` are the reference for their meaning and units).
    ``observer`` overrides the paired observer: ``wn`` (rad/s) and ``zeta`` set the linear
    error dynamics, ``k0`` the switching gain, ``boundary_layer`` (0: sign), ``project``,
    ``ki`` the integral (disturbance) injection gain, ``model_term`` the model term of eq. (7):
    ``"closed_chain"`` (the default of both presets), ``"paper"`` (the paper-literal open
    chain ``D^-1 (tau - C qd - g)``) or ``"none"``.
    """

    preset: str | None = None
    observer: Mapping[str, float | str] = field(default_factory=dict)

    #: The controller kind (set by each subclass).
    kind = ""

    def overrides(self) -> dict[str, float]:
        """The ``name: value`` overrides passed to Rust."""
        out: dict[str, float] = {}
        for f in fields(self):
            if f.name in ("preset", "observer"):
                continue
            v = getattr(self, f.name)
            if v is not None:
                out[f.name] = float(v)
        for k, v in dict(self.observer).items():
            if k == "model_term":
                if v not in MODEL_TERMS:
                    raise ValueError(
                        f"observer model_term must be one of {', '.join(MODEL_TERMS)}, got {v!r}"
                    )
                out["observer.model_term"] = float(MODEL_TERMS.index(v))
            else:
                out[f"observer.{k}"] = float(v)
        return out


@dataclass(frozen=True)
class SmcConfig(ControllerConfig):
    """Sliding-mode controller, eq. (36): ``U = ka sw(sigma) + kb s4``, ``s4 = de4 + lambda e4``."""

    kind = "smc"
    lambda_: float | None = None
    ka: float | None = None
    kb: float | None = None
    boundary_layer: float | None = None
    paper_literal: bool | None = None
    ds4_filter: float | None = None

    def overrides(self) -> dict[str, float]:
        out = super().overrides()
        if "lambda_" in out:
            out["lambda"] = out.pop("lambda_")
        return out


@dataclass(frozen=True)
class HybridConfig(SmcConfig):
    """The hybrid SRWNN + SMC controller, eq. (35), with online adaptation (rates per weight
    group, sigma leak, projection radius, dead zone on ``|s4|``, ...)."""

    kind = "hybrid"
    adapt: bool | None = None
    rate_a: float | None = None
    rate_m: float | None = None
    rate_d: float | None = None
    rate_theta: float | None = None
    rate_w: float | None = None
    sigma: float | None = None
    radius: float | None = None
    dead_zone: float | None = None
    normalize: bool | None = None
    authority_weighting: bool | None = None
    freeze_when_saturated: bool | None = None
    exact_gradient: bool | None = None
    output_scale: float | None = None
    smc_force_limit: float | None = None


@dataclass(frozen=True)
class ComputedTorqueConfig(ControllerConfig):
    """Computed torque in the paper's form (slider row of the model): gains ``kp``, ``kv``."""

    kind = "computed_torque"
    kp: float | None = None
    kv: float | None = None


@dataclass(frozen=True)
class ComputedTorqueFullConfig(ControllerConfig):
    """Full model-based computed torque on the closed chain (slider and crank gains, blend)."""

    kind = "computed_torque_full"
    kp: float | None = None
    kv: float | None = None
    kp_crank: float | None = None
    kv_crank: float | None = None
    blend_lo: float | None = None
    blend_hi: float | None = None
    delta: float | None = None


@dataclass(frozen=True)
class WnnConfig(ControllerConfig):
    """Wai's (2003) wavelet-neural-network controller (online learning, robust term)."""

    kind = "wnn"
    lambda_: float | None = None
    eta_w: float | None = None
    eta_m: float | None = None
    eta_d: float | None = None
    k_rb: float | None = None
    eta_rb: float | None = None
    k_rb_max: float | None = None
    boundary_layer: float | None = None
    kp: float | None = None
    kd: float | None = None
    adapt: bool | None = None

    def overrides(self) -> dict[str, float]:
        out = super().overrides()
        if "lambda_" in out:
            out["lambda"] = out.pop("lambda_")
        return out


@dataclass(frozen=True)
class PidConfig(ControllerConfig):
    """PID with anti-windup on the slider error."""

    kind = "pid"
    kp: float | None = None
    ki: float | None = None
    kd: float | None = None


_CONFIG_TYPES: dict[str, type[ControllerConfig]] = {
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

ControllerLike = str | ControllerConfig | Mapping[str, Any]


@dataclass
class SimulationResult:
    """The record of a closed-loop run, one row per controller sample (time-first).

    ``reference`` has the columns ``(a_d, da_d, theta1_d)`` (m, m/s, rad); ``e4 = a_d - a`` is
    the true slider error; ``saturated`` and ``fault`` are per-sample flags (fault codes: 0
    none, 1 non-finite input, 2 non-finite output). ``metrics`` are taken over the window
    ``[metrics['window_start'], metrics['window_end']]`` (the observer's error after 0.5 s).
    ``status`` is ``'completed'``, ``'diverged'`` or ``'plant_failed'`` (the record then stops
    early; ``message`` says when).
    """

    controller: str
    preset: str
    label: str
    status: str
    message: str
    dt: float
    t: FloatArray
    q: FloatArray
    qd: FloatArray
    q_meas: FloatArray
    q_hat: FloatArray
    qd_hat: FloatArray
    reference: FloatArray
    force: FloatArray
    u_smc: FloatArray
    u_nn: FloatArray
    e4: FloatArray
    s4: FloatArray
    weight_norm: FloatArray
    saturated: NDArray[np.bool_]
    fault: NDArray[np.int64]
    metrics: dict[str, float]
    rhs_evals: int

    @property
    def completed(self) -> bool:
        """Whether every sample was simulated."""
        return self.status == "completed"

    @property
    def a_d(self) -> FloatArray:
        """Slider reference, m."""
        return self.reference[:, 0]

    @property
    def theta1_d(self) -> FloatArray:
        """Crank-angle reference theta1_d(a_d), rad."""
        return self.reference[:, 2]

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"SimulationResult(controller={self.controller!r}, preset={self.preset!r}, "
            f"samples={len(self.t)}, status={self.status!r}, "
            f"rms_e4={m.get('rms_e4', math.nan):.3e} m, "
            f"max_force={m.get('max_force', math.nan):.3g} N)"
        )

    def to_time_response(self) -> Any:
        """The record as a python-control ``TimeResponseData`` with named signals (needs
        ``control``; see :func:`slidercrank.interop.time_response`)."""
        from slidercrank.interop import time_response

        return time_response(self)

    def plot(self, ax: Sequence[Axes] | None = None) -> list[Line2D]:
        """Plots e4 (mm), the slider position with its reference, and F1 on three axes
        (new figure when ``ax`` is None); returns the line handles."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
            ax = list(axes)
        if len(ax) < 3:
            raise ValueError(f"ax must hold 3 axes, got {len(ax)}")
        name = f"{self.controller} ({self.preset})"
        lines: list[Line2D] = []
        lines += ax[0].plot(self.t, 1e3 * self.e4, label=name)
        ax[0].set_ylabel("e4 = a_d - a [mm]")
        lines += ax[1].plot(self.t, self.q[:, 3], label=name)
        lines += ax[1].plot(self.t, self.a_d, "k--", lw=0.8, label="reference")
        ax[1].set_ylabel("a [m]")
        lines += ax[2].plot(self.t, self.force, label=name)
        ax[2].set_ylabel("F1 [N]")
        ax[2].set_xlabel("t [s]")
        for a in ax[:3]:
            a.grid(True, alpha=0.3)
            a.legend(loc="upper right", fontsize=8)
        return lines


def _resolve_preset(own: Any, preset: str | None) -> str:
    """The preset of a config or dict that carries ``own`` (``None``: none of its own), given
    :func:`simulate`'s ``preset=`` argument: its own preset wins, the argument applies
    otherwise (default ``"tuned"``), and an argument that contradicts its own is an error."""
    if own is None:
        return "tuned" if preset is None else preset
    if not isinstance(own, str):
        raise TypeError(f"preset must be a string, got {type(own).__name__}")
    if preset is not None and preset != own:
        raise ValueError(
            f"preset={preset!r} contradicts the controller's own preset {own!r}: pass one or "
            "the other (a config or dict with a preset runs with that preset)"
        )
    return own


def _spec(controller: ControllerLike, preset: str | None) -> tuple[str, str, dict[str, float]]:
    """(kind, preset, overrides) of the ``controller`` argument (preset rule: :func:`simulate`)."""
    if preset is not None and not isinstance(preset, str):
        raise TypeError(f"preset must be a string or None, got {type(preset).__name__}")
    if isinstance(controller, str):
        if controller not in CONTROLLERS:
            raise ValueError(
                f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}"
            )
        return controller, _resolve_preset(None, preset), {}
    if isinstance(controller, ControllerConfig):
        return controller.kind, _resolve_preset(controller.preset, preset), controller.overrides()
    if isinstance(controller, Mapping):
        d = dict(controller)
        kind = d.pop("kind", d.pop("controller", None))
        if not isinstance(kind, str) or kind not in _CONFIG_TYPES:
            raise ValueError(
                f"controller dict must have 'kind' in {', '.join(CONTROLLERS)}, got {kind!r}"
            )
        p = _resolve_preset(d.pop("preset", None), preset)
        obs = d.pop("observer", {})
        try:
            cfg = _CONFIG_TYPES[kind](preset=p, observer=obs, **d)
        except TypeError as e:
            raise ValueError(f"controller dict has a setting {kind} does not know: {e}") from None
        return kind, p, cfg.overrides()
    raise TypeError(
        f"controller must be a name, a ControllerConfig or a dict, got {type(controller).__name__}"
    )


def _check_float(name: str, v: Any, *, positive: bool = False, allow_none: bool = False) -> Any:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(v).__name__}")
    x = float(v)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if positive and x <= 0:
        raise ValueError(f"{name} must be positive, got {x}")
    return x


def _scenario(
    controller: ControllerLike = "hybrid",
    preset: str | None = None,
    t_final: float = 10.0,
    dt: float = 1e-3,
    plant: SliderCrank | None = None,
    nominal: SliderCrank | None = None,
    noise_std: float | Sequence[float] = 0.0,
    force_limit: float | None = None,
    seed: int = 0,
    true_velocity: bool = False,
    *,
    quant_rad: float = 0.0,
    quant_m: float = 0.0,
    theta0: float | None = None,
    omega0: float | None = None,
    observer_qd0: Sequence[float] | None = None,
    window: tuple[float, float] = (2.5, 10.0),
    observer_after: float = 0.5,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    label: str = "",
) -> dict[str, Any]:
    kind, p, overrides = _spec(controller, preset)
    if p not in PRESETS:
        raise ValueError(f"preset must be 'paper' or 'tuned', got {p!r}")
    for name, mech in (("plant", plant), ("nominal", nominal)):
        if mech is not None and not isinstance(mech, SliderCrank):
            raise TypeError(f"{name} must be a SliderCrank, got {type(mech).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"seed must be a non-negative integer, got {seed!r}")
    if not isinstance(true_velocity, (bool, np.bool_)):
        raise TypeError(f"true_velocity must be a bool, got {type(true_velocity).__name__}")
    t_final = _check_float("t_final", t_final, positive=True)
    dt = _check_float("dt", dt, positive=True)
    if dt > t_final:
        raise ValueError(f"dt must not exceed t_final, got dt={dt}, t_final={t_final}")
    # math.inf: no limit at all (also not the preset's own); otherwise positive and finite.
    no_limit = isinstance(force_limit, (int, float, np.floating)) and force_limit == math.inf
    if force_limit is not None and not no_limit:
        force_limit = _check_float("force_limit", force_limit, positive=True)
    ns = np.asarray(noise_std, dtype=float)
    if ns.shape not in ((), (4,)):
        raise ValueError(f"noise_std must be a number or 4 numbers, got shape {ns.shape}")
    if not np.all(np.isfinite(ns)) or np.any(ns < 0):
        raise ValueError(f"noise_std must be finite and >= 0, got {noise_std}")
    return {
        "controller": kind,
        "preset": p,
        "overrides": overrides,
        "t_final": t_final,
        "dt": dt,
        "plant": plant,
        "nominal": nominal,
        "noise_std": ns.tolist(),
        "force_limit": force_limit,
        "seed": int(seed),
        "true_velocity": bool(true_velocity),
        "quant_rad": _check_float("quant_rad", quant_rad),
        "quant_m": _check_float("quant_m", quant_m),
        "theta0": _check_float("theta0", theta0, allow_none=True),
        "omega0": _check_float("omega0", omega0, allow_none=True),
        "observer_qd0": None if observer_qd0 is None else list(observer_qd0),
        "window": (float(window[0]), float(window[1])),
        "observer_after": _check_float("observer_after", observer_after),
        "rtol": _check_float("rtol", rtol, positive=True),
        "atol": _check_float("atol", atol),
        "label": str(label),
    }


def _result(d: dict[str, Any]) -> SimulationResult:
    reference = np.column_stack([d["a_d"], d["da_d"], d["theta1_d"]])
    return SimulationResult(
        controller=d["controller"],
        preset=d["preset"],
        label=d["label"],
        status=d["status"],
        message=d["message"],
        dt=d["dt"],
        t=d["t"],
        q=d["q"],
        qd=d["qd"],
        q_meas=d["q_meas"],
        q_hat=d["q_hat"],
        qd_hat=d["qd_hat"],
        reference=reference,
        force=d["force"],
        u_smc=d["u_smc"],
        u_nn=d["u_nn"],
        e4=d["e4"],
        s4=d["s4"],
        weight_norm=d["weight_norm"],
        saturated=d["saturated"].astype(bool),
        fault=d["fault"].astype(np.int64),
        metrics=dict(d["metrics"]),
        rhs_evals=int(d["rhs_evals"]),
    )


def simulate(
    controller: ControllerLike = "hybrid",
    preset: str | None = None,
    t_final: float = 10.0,
    dt: float = 1e-3,
    plant: SliderCrank | None = None,
    nominal: SliderCrank | None = None,
    noise_std: float | Sequence[float] = 0.0,
    force_limit: float | None = None,
    seed: int = 0,
    true_velocity: bool = False,
    **options: Any,
) -> SimulationResult:
    """Runs one closed loop and returns its record and metrics.

    Parameters
    ----------
    controller
        A name (``"hybrid"``, ``"smc"``, ``"computed_torque"`` (paper form),
        ``"computed_torque_full"``, ``"wnn"``, ``"pid"``), a :class:`ControllerConfig` (e.g.
        ``SmcConfig(kb=300.0)``) or a dict ``{"kind": "smc", "kb": 300.0, ...}``.
    preset
        ``"paper"`` or ``"tuned"`` for a controller given by name, or by a config or dict
        without a preset of its own (``None``, the default: ``"tuned"``). A config or dict
        that carries its own preset (``SmcConfig(preset="paper")``, ``{"kind": "smc",
        "preset": "paper"}``) runs with that preset; a ``preset=`` that contradicts it raises
        ``ValueError`` (passing the same preset again is allowed).
    t_final, dt
        Duration and controller sample time, s.
    plant, nominal
        True plant and the controller's/observer's nominal model (default: the paper's
        mechanism for both; ``plant=sc.SliderCrank().scaled_inertia(1.3)`` is the 30%-heavier
        plant).
    noise_std
        Gaussian measurement noise on q, one value for all four coordinates or four values
        (rad, rad, rad, m).
    force_limit
        Actuator limit |F1| <= force_limit, N (``None``: the preset's own, if any, which is
        40 N for the tuned presets; ``math.inf``: no limit at all).
    seed
        Seed of the measurement noise.
    true_velocity
        Give the controller the true velocities instead of the observer's (ablation).
    **options
        ``quant_rad``, ``quant_m`` (encoder resolutions), ``theta0``, ``omega0`` (initial plant
        state), ``observer_qd0`` (initial velocity estimate, default 0), ``window`` (metrics
        window, default (2.5, 10)), ``observer_after`` (default 0.5 s), ``rtol``, ``atol``,
        ``label``.
    """
    sc = _scenario(
        controller, preset, t_final, dt, plant, nominal, noise_std, force_limit, seed,
        true_velocity, **options,
    )  # fmt: skip
    return _result(_native.closed_loop_batch([sc])[0])
