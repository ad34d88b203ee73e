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

The reference is the user's (``reference=sc.Sine(...)``, ``sc.PointToPoint(...)``,
``sc.MultiSine(...)``, ``sc.SampledReference(t, a)``), and the true plant may carry friction,
Coulomb friction, a load torque and a disturbance force that the controller is not told of.
The controller settings and the run's defaults are those of the Rust schema
(``sc.settings(kind)``); this module holds no copy of them.
"""

from __future__ import annotations

import inspect
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slidercrank import _checks, _native
from slidercrank._native import MultiSine, PointToPoint, SampledReference, Sine, SliderCrank
from slidercrank.faults import SensorFault
from slidercrank.network import SRWNN

if TYPE_CHECKING:
    from pathlib import Path

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

    from slidercrank.animation import Animation
    from slidercrank.pil import Target

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueConfig",
    "ComputedTorqueFullConfig",
    "ControllerConfig",
    "HybridConfig",
    "MultiSine",
    "PidConfig",
    "PointToPoint",
    "SampledReference",
    "Scenario",
    "Setting",
    "SimulationResult",
    "Sine",
    "SmcConfig",
    "WnnConfig",
    "observer_settings",
    "run_settings",
    "settings",
    "simulate",
]

FloatArray = NDArray[np.float64]

#: A slider reference: one of the classes of the native module.
Reference = Sine | PointToPoint | MultiSine | SampledReference

# The schema and the defaults come from Rust (the one place they are named and defaulted);
# nothing below repeats a setting name or a default value.
_SCHEMA: dict[str, Any] = _native.closed_loop_schema()
_DEFAULTS: dict[str, Any] = _native.closed_loop_defaults()

#: The controller kinds, by name (from Rust).
CONTROLLERS: tuple[str, ...] = tuple(_SCHEMA["controllers"])
PRESETS: tuple[str, ...] = tuple(_SCHEMA["presets"])


@dataclass(frozen=True)
class Setting:
    """One setting of a controller kind or of the observer, as the Rust schema declares it:
    name, unit, meaning, type, the tuner's search interval ``(low, high, log)`` (``None``:
    not tuned) and its value in each preset (a switch as 0/1, a choice as its index)."""

    name: str
    unit: str
    doc: str
    type: str
    choices: tuple[str, ...] = ()
    search: tuple[float, float, bool] | None = None
    paper: float | None = None
    tuned: float | None = None

    def line(self) -> str:
        """A one-line description: ``name [unit] (type; paper P, tuned T): doc``."""
        unit = f" [{self.unit}]" if self.unit else ""
        presets = "".join(
            f"; {p} {v:g}"
            for p, v in (("paper", self.paper), ("tuned", self.tuned))
            if v is not None
        )
        return f"{self.name}{unit} ({self.type}{presets}): {self.doc}"


def _settings_of(
    raw: Sequence[Mapping[str, Any]], kind: str, prefix: str = ""
) -> tuple[Setting, ...]:
    values = _SCHEMA["values"]
    return tuple(
        Setting(
            s["name"],
            s["unit"],
            s["doc"],
            s["type"],
            tuple(s["choices"]),
            None if s["search"] is None else tuple(s["search"]),
            values["paper"][kind].get(prefix + s["name"]),
            values["tuned"][kind].get(prefix + s["name"]),
        )
        for s in raw
    )


def settings(kind: str) -> tuple[Setting, ...]:
    """The settings of the controller ``kind`` (name, unit, doc, type, search interval, and
    the value in each preset), from the Rust schema."""
    if kind not in CONTROLLERS:
        raise ValueError(f"kind must be one of {', '.join(CONTROLLERS)}, got {kind!r}")
    return _settings_of(_SCHEMA["controllers"][kind], kind)


def observer_settings() -> tuple[Setting, ...]:
    """The settings of the observer paired with every controller, from the Rust schema."""
    return _settings_of(_SCHEMA["observer"], "smc", "observer.")


def run_settings() -> tuple[Setting, ...]:
    """The settings of a run (the keywords of :func:`simulate` that are not the controller,
    the mechanisms, the reference, the faults, the window or the label), from the Rust
    schema; their defaults are the Rust runner's (:func:`simulate`'s docs list them)."""
    return tuple(
        Setting(s["name"], s["unit"], s["doc"], s["type"], (), None) for s in _SCHEMA["run"]
    )


class ControllerConfig:
    """A controller kind, a preset and settings that override the preset's values.

    ``preset`` is ``"paper"``, ``"tuned"`` or ``None`` (the default: the config carries no
    preset of its own, and :func:`simulate`'s ``preset=`` argument applies, else
    ``"tuned"``). A config that carries a preset always runs with it; passing a different
    ``preset=`` to :func:`simulate` with it is a ``ValueError``.

    The keyword settings are those of the kind's Rust schema (:func:`settings`; a trailing
    underscore is dropped, so ``lambda_=60.0`` sets ``lambda``); ``observer`` holds settings of
    the paired observer (:func:`observer_settings`). Every setting is checked when the config
    is made: an unknown name is a ``ValueError`` listing the valid ones, a wrong type a
    ``TypeError``, a value out of range a ``ValueError``, each naming the setting.
    """

    #: The controller kind (set by each subclass).
    kind: ClassVar[str] = ""

    def __init__(
        self,
        preset: str | None = None,
        observer: Mapping[str, float | bool | str] | None = None,
        **settings: float | bool | str,
    ) -> None:
        if not self.kind:
            raise TypeError("ControllerConfig is abstract: use SmcConfig, HybridConfig, ...")
        if preset is not None and not isinstance(preset, str):
            raise TypeError(f"preset must be a string or None, got {type(preset).__name__}")
        if observer is not None and not isinstance(observer, Mapping):
            raise TypeError(f"observer must be a dict of settings, got {type(observer).__name__}")
        own = {k[:-1] if k.endswith("_") else k: v for k, v in settings.items()}
        obs = dict(observer or {})
        self._preset = preset
        self._settings = own
        self._observer = obs
        _native.closed_loop_check(self.kind, self.overrides())

    @property
    def preset(self) -> str | None:
        """The config's own preset (``None``: the one of :func:`simulate`)."""
        return self._preset

    @property
    def observer(self) -> dict[str, float | bool | str]:
        """The observer's settings."""
        return dict(self._observer)

    def settings(self) -> dict[str, float | bool | str]:
        """The controller's settings given (by their schema names)."""
        return dict(self._settings)

    def __getattr__(self, name: str) -> Any:
        # A setting of the kind reads as an attribute (None: the preset's value).
        if name.startswith("_"):
            raise AttributeError(name)
        key = name[:-1] if name.endswith("_") else name
        if any(s.name == key for s in settings(self.kind)):
            return self._settings.get(key)
        raise AttributeError(f"{type(self).__name__} has no setting {name!r}")

    def overrides(self) -> dict[str, float | bool | str]:
        """The ``name: value`` overrides passed to Rust (observer ones as ``observer.name``)."""
        out: dict[str, float | bool | str] = dict(self._settings)
        for k, v in self._observer.items():
            out[f"observer.{k}"] = v
        return out

    def _network_blob(self) -> bytes | None:
        """The controller's network as passed to Rust (an f64 weight blob), or ``None``: the
        preset's (only :class:`HybridConfig` takes a network)."""
        return None

    def _replaced(
        self, observer: Mapping[str, float | bool | str], settings: Mapping[str, Any]
    ) -> ControllerConfig:
        """A config of the same kind and preset with these observer and controller settings
        (what the config holds besides them, the hybrid's network, is kept unless
        ``settings`` names it)."""
        return type(self)(preset=self._preset, observer=observer, **settings)

    def _key(self) -> tuple[Any, ...]:
        return (
            self.kind, self._preset, tuple(sorted(self._settings.items())),
            tuple(sorted(self._observer.items())), self._network_blob(),
        )  # fmt: skip

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ControllerConfig):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def _repr_parts(self) -> list[str]:
        parts = [f"preset={self._preset!r}"] if self._preset is not None else []
        parts += [f"{k}={v!r}" for k, v in self._settings.items()]
        if self._observer:
            parts.append(f"observer={self._observer!r}")
        return parts

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(self._repr_parts())})"


_C = TypeVar("_C", bound=ControllerConfig)


def _document(cls: type[_C]) -> type[_C]:
    """Appends the kind's settings (from the Rust schema) to the class docstring."""
    lines = [f"    {s.line()}" for s in settings(cls.kind)]
    obs = [f"    {s.line()}" for s in observer_settings()]
    cls.__doc__ = (
        (cls.__doc__ or "")
        + "\n\nSettings (from the Rust schema)::\n\n"
        + "\n".join(lines)
        + "\n\nObserver settings (``observer={...}``)::\n\n"
        + "\n".join(obs)
        + "\n"
    )
    return cls


@_document
class SmcConfig(ControllerConfig):
    """Sliding-mode controller, eq. (36): ``U = ka sw(s4) + kb s4``, ``s4 = de4 + lambda e4``."""

    kind = "smc"


@_document
class HybridConfig(ControllerConfig):
    """The hybrid SRWNN + SMC controller, eq. (35), with online adaptation.

    Besides the numeric settings below, the hybrid takes the network it starts from:

    Parameters
    ----------
    network : SRWNN, optional
        The controller's SRWNN: its weights are the initial weights of the run and the centre
        of the adaptation's leak (``sigma``) and projection (``radius``), and its ``d_min`` and
        ``sensitivity_limit`` replace the preset's network configuration; the adaptation then
        runs as configured (``adapt=False``: the network is used as it is). Its number of
        inputs must be that of the preset's input spec (``"tuned"``: the 5 scaled inputs of
        ``InputSpec::extended``, e4, de4, a_d, da_d, dda_d; ``"paper"``: (e4, de4), 2 inputs)
        and its number of product nodes one of 1-6, 8, 10, 12, 16. ``None`` (the default): the
        preset's network (``SRWNN.tuned()``, 5 inputs and 8 nodes, for ``"tuned"``;
        ``SRWNN.paper()``, eq. (58), for ``"paper"``). The config keeps a copy of the weights
        and the configuration, not the network's memory (every run starts from a reset
        memory), so training ``network`` further does not change the config.

        The network is not one of the numeric settings of the Rust schema (it is not a
        number: it cannot be a ``name=value`` override of the command line, nor be checked
        by a range), so it is named, documented and checked here, once. The run gives the
        adapted network back as :attr:`SimulationResult.final_network`.

    Raises
    ------
    TypeError
        ``network`` is not an :class:`~slidercrank.SRWNN` (or ``None``).
    ValueError
        ``network`` does not fit the hybrid: its number of inputs is not the input spec's
        (checked here when the config carries a preset, else when it runs), or its number
        of nodes is not supported; the message names both sizes.

    Examples
    --------
    Carry the learning of one run over into the next:

    >>> import slidercrank as sc
    >>> first = sc.simulate(sc.HybridConfig(network=sc.SRWNN.tuned()), t_final=2.0)
    >>> first.final_network.n_inputs, first.final_network.n_wavelons
    (5, 8)
    >>> second = sc.simulate(sc.HybridConfig(network=first.final_network), t_final=2.0)
    >>> second.completed
    True
    """

    kind = "hybrid"

    def __init__(
        self,
        preset: str | None = None,
        observer: Mapping[str, float | bool | str] | None = None,
        network: SRWNN | None = None,
        **settings: float | bool | str,
    ) -> None:
        blob: bytes | None = None
        if network is not None:
            if not isinstance(network, SRWNN):
                raise TypeError(
                    "network must be an sc.SRWNN (or None for the preset's network), got "
                    f"{type(network).__name__}"
                )
            blob = network.to_bytes("f64")
        self._network = blob
        super().__init__(preset, observer, **settings)
        if blob is not None:
            _native.closed_loop_check(self.kind, {}, preset=preset, network=blob)

    @property
    def network(self) -> SRWNN | None:
        """A copy of the network the controller starts from (memory reset), or ``None``: the
        preset's network."""
        return None if self._network is None else SRWNN.from_bytes(self._network)

    def _network_blob(self) -> bytes | None:
        return self._network

    def _replaced(
        self, observer: Mapping[str, float | bool | str], settings: Mapping[str, Any]
    ) -> ControllerConfig:
        own = dict(settings)
        network = own.pop("network", self.network)
        return HybridConfig(preset=self._preset, observer=observer, network=network, **own)

    def _repr_parts(self) -> list[str]:
        parts = super()._repr_parts()
        net = self.network
        if net is not None:
            parts.append(f"network={net!r}")
        return parts


@_document
class ComputedTorqueConfig(ControllerConfig):
    """Computed torque in the paper's form (slider row of the model)."""

    kind = "computed_torque"


@_document
class ComputedTorqueFullConfig(ControllerConfig):
    """Full model-based computed torque on the closed chain (slider and crank gains, blend)."""

    kind = "computed_torque_full"


@_document
class WnnConfig(ControllerConfig):
    """Wai's (2003) wavelet-neural-network controller (online learning, robust term)."""

    kind = "wnn"


@_document
class PidConfig(ControllerConfig):
    """PID with anti-windup on the slider error."""

    kind = "pid"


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


#: Columns of :meth:`SimulationResult.to_dict` / ``to_pandas``: (column, attribute, index or
#: None for a 1-D array), units in the names.
_COLUMNS: tuple[tuple[str, str, int | None], ...] = (
    ("t_s", "t", None),
    ("theta1_rad", "q", 0),
    ("theta2_rad", "q", 1),
    ("theta3_rad", "q", 2),
    ("a_m", "q", 3),
    ("omega1_rad_s", "qd", 0),
    ("omega2_rad_s", "qd", 1),
    ("omega3_rad_s", "qd", 2),
    ("da_m_s", "qd", 3),
    ("theta1_meas_rad", "q_meas", 0),
    ("a_meas_m", "q_meas", 3),
    ("theta1_hat_rad", "q_hat", 0),
    ("a_hat_m", "q_hat", 3),
    ("omega1_hat_rad_s", "qd_hat", 0),
    ("da_hat_m_s", "qd_hat", 3),
    ("a_d_m", "reference", 0),
    ("da_d_m_s", "reference", 1),
    ("theta1_d_rad", "reference", 2),
    ("e4_m", "e4", None),
    ("s4_m_s", "s4", None),
    ("force_N", "force", None),
    ("u_smc_N", "u_smc", None),
    ("u_nn_N", "u_nn", None),
    ("load_torque_Nm", "load_torque", None),
    ("disturbance_force_N", "disturbance_force", None),
    ("weight_norm", "weight_norm", None),
    ("saturated", "saturated", None),
    ("fault", "fault", None),
    ("sensor_fault", "sensor_fault", None),
)


@dataclass(eq=False)
class SimulationResult:
    """The record of a closed-loop run, one row per controller sample (time-first).

    ``reference`` has the columns ``(a_d, da_d, theta1_d)`` (m, m/s, rad); ``e4 = a_d - a`` is
    the true slider error; ``load_torque`` (N m) and ``disturbance_force`` (N) are the
    disturbances held over each sample; ``saturated`` and ``fault`` are per-sample flags (fault
    codes: 0 none, 1 non-finite input, 2 non-finite output, 3 measurement rejected by the
    observer's gates); ``sensor_fault`` flags the samples whose measurement an injected
    :class:`SensorFault` corrupted. ``metrics`` are taken over the window
    ``[metrics['window_start'], metrics['window_end']]``. ``status`` is
    ``'completed'``, ``'diverged'``, ``'plant_failed'`` or ``'cancelled'`` (the record then
    stops early;
    ``message`` says when). ``final_network`` is the hybrid's adapted SRWNN at the end of the
    run (``None`` for the other controllers). ``==`` compares every field (arrays
    elementwise, NaN equal to NaN, the final networks with ``SRWNN.__eq__``).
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
    load_torque: FloatArray
    disturbance_force: FloatArray
    sensor_fault: NDArray[np.bool_]
    #: The controller's SRWNN at the end of the run: the hybrid's adapted weights (its
    #: configuration kept, its memory reset), to carry the learning over into another run with
    #: ``sc.HybridConfig(network=res.final_network)``. ``None`` for the controllers without
    #: an SRWNN: SMC, PID, both computed torques, and the WNN baseline, whose network is not an
    #: SRWNN (no self-recurrent weights and no linear part, so it cannot seed a hybrid).
    final_network: SRWNN | None = None

    @property
    def completed(self) -> bool:
        """Whether every sample was simulated."""
        return self.status == "completed"

    @property
    def a(self) -> FloatArray:
        """Slider displacement, m."""
        return self.q[:, 3]

    @property
    def theta1(self) -> FloatArray:
        """Crank angle, rad (not wrapped)."""
        return self.q[:, 0]

    @property
    def omega1(self) -> FloatArray:
        """Crank speed, rad/s."""
        return self.qd[:, 0]

    @property
    def da(self) -> FloatArray:
        """Slider velocity, m/s."""
        return self.qd[:, 3]

    @property
    def a_hat(self) -> FloatArray:
        """Observer's slider position estimate, m."""
        return self.q_hat[:, 3]

    @property
    def da_hat(self) -> FloatArray:
        """Observer's slider velocity estimate, m/s."""
        return self.qd_hat[:, 3]

    @property
    def a_d(self) -> FloatArray:
        """Slider reference, m."""
        return self.reference[:, 0]

    @property
    def da_d(self) -> FloatArray:
        """Slider reference velocity, m/s."""
        return self.reference[:, 1]

    @property
    def theta1_d(self) -> FloatArray:
        """Crank-angle reference theta1_d(a_d), rad."""
        return self.reference[:, 2]

    def to_dict(self) -> dict[str, NDArray[Any]]:
        """One array per column, one row per sample, units in the names (``t_s``, ``a_m``,
        ``force_N``, ``load_torque_Nm``, ...).

        The per-sample record only: :attr:`final_network` is one object for the whole run, not
        a column (``res.final_network.to_dict()`` describes it, ``.save(path)`` writes it)."""
        out: dict[str, NDArray[Any]] = {}
        for col, attr, i in _COLUMNS:
            v = getattr(self, attr)
            out[col] = v if i is None else v[:, i]
        return out

    def to_pandas(self) -> pd.DataFrame:
        """The record as a ``pandas.DataFrame`` (columns of :meth:`to_dict`; the metadata and
        metrics in ``df.attrs``). Needs pandas (``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas needs pandas: pip install pandas") from e
        df = pd.DataFrame(self.to_dict())
        df.attrs.update(
            controller=self.controller, preset=self.preset, label=self.label,
            status=self.status, message=self.message, dt=self.dt, metrics=dict(self.metrics),
        )  # fmt: skip
        return df

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimulationResult):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if not (isinstance(b, np.ndarray) and a.shape == b.shape):
                    return False
                if not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
                    return False
            elif f.name == "metrics":
                if a.keys() != b.keys():
                    return False
                for k in a:
                    x, y = a[k], b[k]
                    if not (x == y or (math.isnan(x) and math.isnan(y))):
                        return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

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
        """Plots e4 (mm), the slider position with its reference (drawn on top), and F1 on
        three axes (new figure when ``ax`` is None), in the package's style; returns the line
        handles (see :func:`slidercrank.figures.plot_record`). Samples with an injected sensor
        fault are shaded red, samples in fault (a rejected measurement, a held output) grey."""
        from slidercrank.figures import plot_record

        lines = plot_record(self, ax)
        for a in dict.fromkeys(line.axes for line in lines):
            if a is not None:
                _shade(a, self.t, self.dt, self.sensor_fault, "tab:red", 0.15)
                _shade(a, self.t, self.dt, self.fault != 0, "0.5", 0.15)
        return lines

    def animate(self, path: str | Path, **options: Any) -> Animation:
        """Writes an animation of the run to ``path``: the mechanism moving with the slider's
        reference, the tracking error and the force (a GIF, or an MP4 where ffmpeg is
        installed and ``path`` ends in ``.mp4``). ``options``: ``mech`` (the run's plant,
        default the paper's), ``fps``, ``speed``, ``t_range``, ``dpi``, ``poster``; see
        :func:`slidercrank.animation.animate`."""
        from slidercrank.animation import animate

        return animate(self, path, **options)


def _intervals(flags: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The runs of ``True`` in ``flags`` as ``(first, last + 1)`` index pairs."""
    f = np.concatenate(([False], np.asarray(flags, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(f.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _shade(
    ax: Any, t: FloatArray, dt: float, flags: NDArray[np.bool_], color: str, alpha: float
) -> None:
    """Shades the intervals where ``flags`` holds (each sample covers ``[t_k, t_k + dt)``)."""
    for i, j in _intervals(flags):
        ax.axvspan(t[i], t[j - 1] + dt, color=color, alpha=alpha, lw=0)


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


def _spec(
    controller: ControllerLike, preset: str | None
) -> tuple[str, str, dict[str, float | bool | str], bytes | None]:
    """(kind, preset, overrides, network blob) of the ``controller`` argument (preset rule:
    :func:`simulate`)."""
    if preset is not None and not isinstance(preset, str):
        raise TypeError(f"preset must be a string or None, got {type(preset).__name__}")
    if isinstance(controller, str):
        if controller not in CONTROLLERS:
            raise ValueError(
                f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}"
            )
        return controller, _resolve_preset(None, preset), {}, None
    if isinstance(controller, ControllerConfig):
        p = _resolve_preset(controller.preset, preset)
        return controller.kind, p, controller.overrides(), controller._network_blob()
    if isinstance(controller, Mapping):
        d = dict(controller)
        kind = d.pop("kind", d.pop("controller", None))
        if not isinstance(kind, str) or kind not in _CONFIG_TYPES:
            raise ValueError(
                f"controller dict must have 'kind' in {', '.join(CONTROLLERS)}, got {kind!r}"
            )
        p = _resolve_preset(d.pop("preset", None), preset)
        obs = d.pop("observer", None)
        cfg = _CONFIG_TYPES[kind](preset=p, observer=obs, **d)
        return kind, p, cfg.overrides(), cfg._network_blob()
    raise TypeError(
        f"controller must be a name, a ControllerConfig or a dict, got {type(controller).__name__}"
    )


def _native_spec(given: Mapping[str, Any]) -> dict[str, Any]:
    """The native spec of :class:`Scenario`'s keyword arguments ``given`` (as the caller
    spelled them, ``None`` left out): the Python objects among them (a controller config or
    dict, sensor faults) as plain values, everything else as it is, for the native parser."""
    sc = dict(given)
    kind, p, overrides, network = _spec(sc.pop("controller", "hybrid"), sc.pop("preset", None))
    if p not in PRESETS:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {p!r}")
    label = sc.get("label", "")
    if not isinstance(label, str):
        raise TypeError(f"label must be a string, got {type(label).__name__}")
    window = sc.get("window")
    if window is not None:
        if isinstance(window, (str, bytes)) or not isinstance(window, Sequence) or len(window) != 2:
            raise TypeError(f"window must be a pair (t_start, t_end) or None, got {window!r}")
        sc["window"] = tuple(window)
    faults = sc.get("sensor_faults")
    if faults is not None:
        if isinstance(faults, SensorFault) or not isinstance(faults, Sequence):
            raise TypeError("sensor_faults must be a list of SensorFault")
        for i, f in enumerate(faults):
            if not isinstance(f, SensorFault):
                raise TypeError(f"sensor_faults[{i}] must be a SensorFault, got {type(f).__name__}")
        sc["sensor_faults"] = [f._native() for f in faults]
    sc.update(controller=kind, preset=p, overrides=overrides, network=network)
    return {k: v for k, v in sc.items() if v is not None}


def _is_default(name: str, value: Any) -> bool:
    """Whether ``value`` is :func:`simulate`'s default of the keyword ``name`` (``None``, or a
    value of the default's own type equal to it)."""
    if value is None:
        return True
    default = _SIGNATURE.parameters[name].default
    return type(value) is type(default) and bool(value == default)


class Scenario(_native.Scenario):
    """One closed-loop run's settings, checked once and frozen: :func:`simulate`'s keyword
    arguments as an object.

    ``Scenario(**kw)`` takes the keywords of :func:`simulate` and checks them all at once, as a
    run would (a bad one raises ``ValueError``/``TypeError`` naming it as it was spelled);
    the object holds the parsed native scenario, so ``sc.simulate(scenario)``,
    ``sc.simulate_many([...])`` and :func:`~slidercrank.sweep` run it without checking it
    again. It pickles (for a Dask cluster's workers). ``==`` compares the parsed scenarios
    (``Scenario(controller="smc") == Scenario(controller=sc.SmcConfig())``).

    Examples
    --------
    >>> import slidercrank as sc
    >>> s = sc.Scenario(controller="smc", t_final=1.0, seed=3)
    >>> s
    Scenario(controller='smc', t_final=1.0, seed=3)
    >>> s.replace(t_final=2.0).to_dict()
    {'controller': 'smc', 't_final': 2.0, 'seed': 3}
    >>> sc.simulate(s).completed
    True
    """

    __slots__ = ()
    __hash__ = None  # type: ignore[assignment]

    def __new__(cls, **keywords: Any) -> Scenario:
        unknown = [k for k in keywords if k not in _KEYWORDS]
        if unknown:
            raise TypeError(
                f"unexpected keyword argument {unknown[0]!r} (simulate takes "
                f"{', '.join(_KEYWORDS)})"
            )
        given = {k: v for k, v in keywords.items() if v is not None}
        shown = {k: v for k, v in given.items() if not _is_default(k, v)}
        scenario = super().__new__(cls, _native_spec(given), shown)
        _checks.check_sampled_span(given.get("reference"), scenario.t_final)
        return scenario

    def replace(self, **changes: Any) -> Scenario:
        """A scenario with these keywords changed (``None``: back to the default)."""
        return Scenario(**{**self.to_dict(), **changes})

    def __reduce__(self) -> tuple[Any, ...]:
        return (_unpickle, (self._spec(), self.to_dict()))


def _unpickle(spec: dict[str, Any], keywords: dict[str, Any]) -> Scenario:
    """A :class:`Scenario` from its native spec and keywords (what pickling keeps)."""
    return _native.Scenario.__new__(Scenario, spec, keywords)


def _result(d: dict[str, Any]) -> SimulationResult:
    reference = np.column_stack([d["a_d"], d["da_d"], d["theta1_d"]])
    m = dict(d["metrics"])
    if m.get("samples", 0) == 0:
        warnings.warn(
            f"the metrics window [{m['window_start']}, {m['window_end']}] s holds no sample of "
            f"the run ({len(d['t'])} samples from t = 0): its metrics are NaN",
            UserWarning,
            stacklevel=3,
        )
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
        metrics=m,
        rhs_evals=int(d["rhs_evals"]),
        load_torque=d["load_torque"],
        disturbance_force=d["disturbance_force"],
        sensor_fault=d["sensor_fault"].astype(bool),
        final_network=None if d["final_network"] is None else SRWNN._wrap(d["final_network"]),
    )


def simulate(
    controller: ControllerLike | Scenario = "hybrid",
    preset: str | None = None,
    t_final: float | None = None,
    dt: float | None = None,
    plant: SliderCrank | None = None,
    nominal: SliderCrank | None = None,
    noise_std: float | Sequence[float] = 0.0,
    force_limit: float | None = None,
    seed: int = 0,
    true_velocity: bool = False,
    *,
    reference: Reference | None = None,
    friction: float = 0.0,
    coulomb: float = 0.0,
    coulomb_band: float | None = None,
    load_torque: float | ArrayLike = 0.0,
    disturbance_force: float | ArrayLike = 0.0,
    quant_rad: float = 0.0,
    quant_m: float = 0.0,
    theta0: float | None = None,
    omega0: float | None = None,
    observer_qd0: Sequence[float] | None = None,
    window: tuple[float, float] | None = None,
    observer_after: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    sensor_faults: Sequence[SensorFault] | None = None,
    delay: int | None = None,
    label: str = "",
    target: Target | None = None,
) -> SimulationResult:
    """Runs one closed loop and returns its record and metrics.

    Arguments left at ``None`` take the defaults of the Rust runner (listed below from Rust).

    Parameters
    ----------
    controller : str, ControllerConfig, dict or Scenario
        A name (one of :data:`CONTROLLERS`: ``"hybrid"``, ``"smc"``, ``"computed_torque"``
        (paper form), ``"computed_torque_full"``, ``"wnn"``, ``"pid"``), a
        :class:`ControllerConfig` (e.g. ``SmcConfig(kb=300.0)``, or
        ``HybridConfig(network=net)`` for a hybrid that starts from the SRWNN ``net``) or a
        dict ``{"kind": "smc", "kb": 300.0, ...}``. Or a whole :class:`Scenario`
        (``sc.simulate(scenario)``, no other argument: it holds them all).
    preset : {"paper", "tuned"}, optional
        For a controller given by name, or by a config or dict without a preset of its own
        (default ``"tuned"``). A config or dict that carries its own preset runs with it; a
        ``preset=`` that contradicts it raises ``ValueError``.
    t_final, dt : float, optional
        Duration and controller sample time, s (defaults {t_final} s and {dt} s).
    plant, nominal : SliderCrank, optional
        True plant and the controller's/observer's nominal model (default: the paper's
        mechanism for both; ``sc.SliderCrank().scaled_inertia(1.3)`` is the 30%-heavier plant).
    noise_std : float or sequence of 4 floats
        Gaussian measurement noise on q (rad, rad, rad, m); one value for all four.
    force_limit : float, optional
        Actuator limit ``|F1| <= force_limit``, N (``None``: the preset's own, 40 N for every
        tuned controller; ``math.inf``: no limit at all).
    seed : int
        Seed of the measurement noise.
    true_velocity : bool
        Give the controller the true velocities instead of the observer's (ablation).
    reference : Sine, PointToPoint, MultiSine or SampledReference, optional
        The slider reference (default ``Sine()``, the paper's ``0.3 sin(2.5133 t) + 0.3`` m).
        It must fit the stroke of both mechanisms (``ValueError`` otherwise).
    friction : float
        Viscous friction on the crank of the true plant, N m s/rad.
    coulomb : float
        Coulomb friction on the crank of the true plant, N m, smoothed as
        ``coulomb tanh(omega1 / coulomb_band)`` (``coulomb_band`` default {coulomb_band} rad/s).
    load_torque : float or array of one value per controller sample
        Load torque on the crank of the true plant, N m (counter-clockwise positive), held over
        each sample like the force.
    disturbance_force : float or array of one value per controller sample
        Disturbance force on the slider of the true plant, N, adding to F1, held likewise.
        The disturbances act on the true plant only; the controller and observer are not told.
    quant_rad, quant_m : float
        Encoder resolutions of the angles (rad) and of the slider (m); 0: none.
    theta0, omega0 : float, optional
        Initial crank angle (rad) and speed (rad/s) of the plant (default: on the reference at
        t = 0, on the upper branch, with the slider velocity matched).
    observer_qd0 : sequence of 4 floats, optional
        Initial velocity estimate of the observer (default zeros).
    window : (float, float), optional
        Metrics window ``(t_start, t_end)``, s. Default rule: {window_rule}. A window that
        holds no sample gives NaN metrics and a ``UserWarning``.
    observer_after : float, optional
        The observer's error is measured from this time on, s.
    rtol, atol : float, optional
        Tolerances of the plant's integrator (defaults {rtol} and {atol}).
    sensor_faults : list of SensorFault, optional
        Faults injected into the measurement the controller sees (never into the plant):
        dropouts, a frozen sensor, bias, drift, spikes, zeros, a stuck value.
    delay : int, optional
        Computation delay in samples (default 0): the force computed from sample ``k`` is
        applied from sample ``k + delay`` on (the actuator holds 0 N before the first).
    label : str
        A label carried into the result.
    target : Target, optional
        Processor in the loop: the controller runs on this target (``sc.Target.qemu()``, the
        firmware's binary under QEMU; ``sc.Target.serial(port, baudrate)``, a board;
        ``sc.Target.host()``, the same f32 controller here) and the result is a
        :class:`~slidercrank.pil.PilResult` with the cost of every step (see
        :mod:`slidercrank.pil`, ``docs/pil.md``). ``None`` (the default): the simulator's own
        controller.

    Returns
    -------
    SimulationResult
        The record (one row per sample, :meth:`SimulationResult.to_pandas`) and its metrics;
        for the hybrid, :attr:`SimulationResult.final_network` is its adapted SRWNN at the end
        of the run.

    Raises
    ------
    ValueError
        A value out of range, NaN or infinite, a reference outside the stroke, an unknown
        setting (the message lists the valid ones), a disturbance array of the wrong length,
        more than {max_samples} samples; the message starts with the argument's name.
    TypeError
        An argument of the wrong type (named).
    MemoryError
        The record of the run cannot be allocated.

    Examples
    --------
    >>> import slidercrank as sc
    >>> res = sc.simulate("hybrid", t_final=3.0, reference=sc.Sine(amplitude=0.1, omega=1.5))
    >>> res.metrics["max_force"] <= 40.0
    True
    >>> res = sc.simulate(
    ...     "smc", t_final=3.0, friction=0.02, coulomb=0.05, load_torque=0.1,
    ...     reference=sc.PointToPoint(start=0.1, end=0.5, t_start=0.5, duration=1.5),
    ... )
    >>> df = res.to_pandas()
    >>> list(df.columns[:5])
    ['t_s', 'theta1_rad', 'theta2_rad', 'theta3_rad', 'a_m']
    """
    given = dict(locals())
    args = {k: v for k, v in given.items() if k in _KEYWORDS}
    if isinstance(controller, Scenario):
        extra = [k for k, v in args.items() if k != "controller" and not _is_default(k, v)]
        if extra:
            raise TypeError(
                f"simulate(scenario) takes no other setting, got {extra[0]}: use "
                f"scenario.replace({extra[0]}=...)"
            )
        scenario = controller
    else:
        scenario = Scenario(**args)
    if target is not None:
        from slidercrank import pil

        return pil.run(target, scenario)
    return _result(_native.closed_loop_batch([scenario])[0])


def _with_defaults(doc: str) -> str:
    """``doc`` with each ``{name}`` of a Rust default replaced by its value."""
    for k, v in _DEFAULTS.items():
        doc = doc.replace("{" + k + "}", f"{v:g}" if isinstance(v, float) else str(v))
    return doc


if simulate.__doc__ is not None:
    simulate.__doc__ = _with_defaults(simulate.__doc__)

_SIGNATURE = inspect.signature(simulate)
#: The keywords of :func:`simulate` that are not settings of the scenario (:func:`simulate`
#: handles them itself before the native run; ``target`` is a keyword of
#: :func:`simulate_many` too).
_NOT_SCENARIO: frozenset[str] = frozenset({"target"})
#: The keywords of a :class:`Scenario` (and of a scenario dict): :func:`simulate`'s, in order.
_KEYWORDS: tuple[str, ...] = tuple(k for k in _SIGNATURE.parameters if k not in _NOT_SCENARIO)
