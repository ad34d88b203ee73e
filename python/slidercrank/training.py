"""Training the hybrid controller's network on a family of references.

Three pieces, used by ``slidercrank train-hybrid`` (the generator of the shipped tuned weights)
and open to a user who trains a network for a mechanism of their own:

- :func:`duty_cycle`: a point-to-point duty cycle (rest-to-rest minimum-jerk moves through
  waypoints, with dwells), as a ``SampledReference`` any closed loop and :func:`teacher_data`
  take;
- :func:`reference_family`: a seeded family of references valid for a mechanism (sines of
  several amplitudes, offsets and frequencies, duty cycles, multi-sines), each checked with the
  teacher on a heavy plant against the actuator limit, and none near the held-out set;
- :func:`held_out`: the fixed held-out references H1-H7 that training never sees, and
  :func:`train_hybrid`, the recipe of the tuned network (``docs/tuning.md``).

>>> import slidercrank as sc
>>> from slidercrank import training
>>> fam = training.reference_family(n=3, seed=1, t_final=2.0)
>>> [m.kind for m in fam]
['sine', 'point_to_point', 'multi_sine']
>>> x, y = sc.teacher_data(reference=[m.reference for m in fam], runs=3, t_final=2.0)
>>> x.shape
(3, 2000, 5)
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray

from slidercrank import _native
from slidercrank.network import SRWNN, ReferenceLike, teacher_data, train

__all__ = [
    "FAMILY_KINDS",
    "HELD_OUT_DISTANCE",
    "TRAIN_SEED",
    "VALIDATION_SEED",
    "FamilyMember",
    "HybridTraining",
    "duty_cycle",
    "fit",
    "held_out",
    "initial_network",
    "parameter_distance",
    "reference_family",
    "train_hybrid",
]

PathLike = Union[str, "os.PathLike[str]"]

#: The kinds :func:`reference_family` draws.
FAMILY_KINDS: tuple[str, ...] = ("sine", "point_to_point", "multi_sine")

#: Seed of the training references and plants of the tuned network (fixed before training).
TRAIN_SEED = 20261216
#: Seed of its validation runs.
VALIDATION_SEED = 20261217

#: A drawn reference closer than this to a held-out one (:func:`parameter_distance`) is
#: redrawn.
HELD_OUT_DISTANCE = 0.1


@dataclass(frozen=True)
class FamilyMember:
    """One reference of a family, with the parameters it was built from.

    Attributes
    ----------
    kind : str
        ``"sine"``, ``"point_to_point"`` (a duty cycle) or ``"multi_sine"``.
    params : dict
        sine: ``offset``, ``amplitude`` (m), ``omega`` (rad/s); multi_sine: ``offset`` (m),
        ``amplitudes`` (m), ``omegas`` (rad/s), ``phases`` (rad); point_to_point:
        ``points`` (m), ``move_time`` (s), ``dwell`` (s).
    reference : Sine, MultiSine or SampledReference
        The reference itself.
    name : str
        A short label (``"H4"`` for a held-out reference).
    """

    kind: str
    params: dict[str, Any]
    reference: ReferenceLike
    name: str = field(default="")

    def describe(self) -> str:
        """A one-line description in metres, seconds and rad/s.

        Returns
        -------
        str
            For example ``"sine 0.3 + 0.3 sin(3.1 t)"``.

        Examples
        --------
        >>> from slidercrank import training
        >>> training.held_out()[0].describe()
        'sine 0.3 + 0.3 sin(3.1 t)'
        """
        p = self.params
        if self.kind == "sine":
            return f"sine {p['offset']:.3g} + {p['amplitude']:.3g} sin({p['omega']:.3g} t)"
        if self.kind == "multi_sine":
            terms = " + ".join(
                f"{a:.3g} sin({w:.3g} t{'' if ph == 0 else f' + {ph:.3g}'})"
                for a, w, ph in zip(p["amplitudes"], p["omegas"], p["phases"], strict=True)
            )
            return f"multi-sine {p['offset']:.3g} + {terms}"
        pts = " -> ".join(f"{v:.3g}" for v in p["points"])
        return f"point-to-point {pts} m, {p['move_time']:.3g} s moves, {p['dwell']:.3g} s dwell"


# -------------------------------------------------------------------------------------------
# Duty cycles
# -------------------------------------------------------------------------------------------


def duty_cycle(
    points: Sequence[float],
    move_time: float,
    dwell: float,
    *,
    t_final: float,
    dt: float = 1e-3,
) -> _native.SampledReference:
    """A point-to-point duty cycle: minimum-jerk moves through ``points``, a dwell after each.

    The slider starts at rest at ``points[0]`` and moves to ``points[1]`` over ``move_time``
    (the quintic ``10 s^3 - 15 s^4 + 6 s^5`` of ``sc.PointToPoint``), dwells, moves on, and so
    on; after the last point it moves back to the first (if it is not there already) and the
    cycle repeats until ``t_final``. Tabulated every ``dt`` for a ``SampledReference``, whose
    quintic Hermite reproduces the moves to about ``dt^2`` (1e-6 relative at 1 ms).

    Parameters
    ----------
    points : sequence of float
        The waypoints, m (at least 2, consecutive ones distinct).
    move_time : float
        Duration of each move, s (> 0).
    dwell : float
        Rest after each move, s (>= 0).
    t_final : float
        Length of the table, s (> 0).
    dt : float
        Spacing of the table, s (> 0, at most ``move_time / 10``).

    Returns
    -------
    SampledReference
        The duty cycle (validate it against a mechanism before use, as a run does).

    Raises
    ------
    ValueError
        For fewer than two points, a non-finite value, or a non-positive time (naming it).

    Examples
    --------
    >>> from slidercrank import training
    >>> r = training.duty_cycle([0.1, 0.5, 0.1], 1.2, 0.5, t_final=10.0)
    >>> s = r.sample([0.6, 1.2, 1.5])
    >>> [round(float(v), 6) for v in s["a"]]
    [0.3, 0.5, 0.5]
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 1 or pts.size < 2:
        raise ValueError(f"points must hold at least 2 positions, got {points!r}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite")
    for name, v in (("move_time", move_time), ("t_final", t_final), ("dt", dt)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if not (math.isfinite(dwell) and dwell >= 0):
        raise ValueError(f"dwell must be finite and >= 0, got {dwell!r}")
    if dt > move_time / 10:
        raise ValueError(f"dt must be at most move_time / 10 = {move_time / 10:g} s, got {dt!r}")
    path = list(pts)
    if path[-1] != path[0]:
        path.append(path[0])
    moves = list(itertools.pairwise(path))
    n = round(t_final / dt) + 1
    t = dt * np.arange(n)
    # Move k starts at k (move_time + dwell).
    k = (t // (move_time + dwell)).astype(np.int64)
    tau = np.clip((t - k * (move_time + dwell)) / move_time, 0.0, 1.0)
    start = np.array([m[0] for m in moves])[k % len(moves)]
    end = np.array([m[1] for m in moves])[k % len(moves)]
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    a = start + (end - start) * s
    return _native.SampledReference(t, a)


# -------------------------------------------------------------------------------------------
# The held-out set
# -------------------------------------------------------------------------------------------


def held_out(t_final: float = 10.0) -> list[FamilyMember]:
    """The held-out references H1-H7 on the paper's mechanism (stroke 0.6 m).

    Fixed before any training and never drawn by :func:`reference_family`:

    - H1: full-stroke sine ``0.3 + 0.3 sin(3.1 t)``;
    - H2: ``0.35 + 0.15 sin(1.9 t)``; H3: ``0.20 + 0.08 sin(4.5 t)``;
    - H4: point-to-point 0.10 -> 0.50 -> 0.10 m, 1.2 s moves, 0.5 s dwell;
    - H5: point-to-point 0.30 -> 0.55 -> 0.05 -> 0.30 m, 0.9 s moves, 0.3 s dwell;
    - H6: ``0.30 + 0.15 sin(2.0 t) + 0.08 sin(5.3 t + 1)``;
    - H7: ``0.25 + 0.10 sin(1.3 t) + 0.10 sin(3.7 t + 0.5) + 0.03 sin(7.1 t)``.

    Parameters
    ----------
    t_final : float
        Length of the duty cycles' tables, s.

    Returns
    -------
    list of FamilyMember
        H1 to H7, in order (``name`` set).

    Examples
    --------
    >>> from slidercrank import training
    >>> [m.name for m in training.held_out()]
    ['H1', 'H2', 'H3', 'H4', 'H5', 'H6', 'H7']
    """
    out = [
        _sine(0.3, 0.3, 3.1),
        _sine(0.35, 0.15, 1.9),
        _sine(0.20, 0.08, 4.5),
        _cycle([0.10, 0.50, 0.10], 1.2, 0.5, t_final),
        _cycle([0.30, 0.55, 0.05, 0.30], 0.9, 0.3, t_final),
        _multi(0.30, [0.15, 0.08], [2.0, 5.3], [0.0, 1.0]),
        _multi(0.25, [0.10, 0.10, 0.03], [1.3, 3.7, 7.1], [0.0, 0.5, 0.0]),
    ]
    return [FamilyMember(m.kind, m.params, m.reference, f"H{i + 1}") for i, m in enumerate(out)]


def _sine(offset: float, amplitude: float, omega: float) -> FamilyMember:
    return FamilyMember(
        "sine",
        {"offset": offset, "amplitude": amplitude, "omega": omega},
        _native.Sine(offset=offset, amplitude=amplitude, omega=omega),
    )


def _multi(
    offset: float, amplitudes: list[float], omegas: list[float], phases: list[float]
) -> FamilyMember:
    return FamilyMember(
        "multi_sine",
        {"offset": offset, "amplitudes": amplitudes, "omegas": omegas, "phases": phases},
        _native.MultiSine(offset=offset, amplitudes=amplitudes, omegas=omegas, phases=phases),
    )


def _cycle(points: list[float], move_time: float, dwell: float, t_final: float) -> FamilyMember:
    return FamilyMember(
        "point_to_point",
        {"points": points, "move_time": move_time, "dwell": dwell},
        duty_cycle(points, move_time, dwell, t_final=t_final),
    )


def parameter_distance(a: FamilyMember, b: FamilyMember, stroke: float = 0.6) -> float:
    """How far apart two references are in their parameters (0: the same reference).

    The largest relative difference over the parameters: positions and amplitudes relative
    to the ``stroke``, frequencies and times relative to the larger of the two, phases in
    radians over 2 pi. References of different kinds, numbers of components or numbers of
    waypoints are infinitely far apart (a duty cycle's path is compared as the loop it
    repeats, from its first point).

    Parameters
    ----------
    a, b : FamilyMember
        The references.
    stroke : float
        The stroke of the mechanism, m.

    Returns
    -------
    float
        The distance (dimensionless).

    Examples
    --------
    >>> from slidercrank import training
    >>> h = training.held_out()
    >>> training.parameter_distance(h[0], h[0])
    0.0
    >>> round(training.parameter_distance(h[1], h[2]), 2)
    0.58
    """
    if a.kind != b.kind:
        return math.inf
    pa, pb = a.params, b.params

    def rel(x: float, y: float) -> float:
        m = max(abs(x), abs(y))
        return 0.0 if m == 0 else abs(x - y) / m

    if a.kind == "sine":
        return float(
            max(
                abs(pa["offset"] - pb["offset"]) / stroke,
                abs(pa["amplitude"] - pb["amplitude"]) / stroke,
                rel(pa["omega"], pb["omega"]),
            )
        )
    if a.kind == "multi_sine":
        if len(pa["amplitudes"]) != len(pb["amplitudes"]):
            return math.inf
        d = float(abs(pa["offset"] - pb["offset"]) / stroke)
        # Components compared in order of frequency.
        ca = sorted(zip(pa["omegas"], pa["amplitudes"], pa["phases"], strict=True))
        cb = sorted(zip(pb["omegas"], pb["amplitudes"], pb["phases"], strict=True))
        for (wa, aa, fa), (wb, ab, fb) in zip(ca, cb, strict=True):
            dphi = abs((fa - fb + math.pi) % (2 * math.pi) - math.pi) / (2 * math.pi)
            d = max(d, rel(wa, wb), abs(aa - ab) / stroke, dphi)
        return d
    la, lb = _loop(pa["points"]), _loop(pb["points"])
    if len(la) != len(lb):
        return math.inf
    d = max(rel(pa["move_time"], pb["move_time"]), rel(pa["dwell"], pb["dwell"]))
    return max(d, *(abs(x - y) / stroke for x, y in zip(la, lb, strict=True)))


def _loop(points: Sequence[float]) -> list[float]:
    p = list(points)
    return p[:-1] if len(p) > 1 and p[-1] == p[0] else p


# -------------------------------------------------------------------------------------------
# The family
# -------------------------------------------------------------------------------------------


def reference_family(
    mech: _native.SliderCrank | None = None,
    n: int = 24,
    seed: int = TRAIN_SEED,
    kinds: Sequence[str] = FAMILY_KINDS,
    *,
    t_final: float = 10.0,
    max_force: float = 40.0,
    heavy: float = 1.5,
    exclude: Sequence[FamilyMember] | None = None,
) -> list[FamilyMember]:
    """A seeded family of slider references valid for ``mech``, kinds in turn.

    With ``S`` the stroke ``2 l1`` and the margin ``0.05 S`` from the dead centres:

    - ``"sine"``: every third one full stroke (offset = amplitude = S/2, the only references
      allowed through the dead centres) at omega in [1.5, 3.4] rad/s; the others inside the
      margins, amplitude in [0.05, 0.4] S, offset uniform where the sine fits, omega in
      [1, 6] rad/s;
    - ``"point_to_point"``: a duty cycle (:func:`duty_cycle`) through 2 or 3 waypoints inside
      the margins, at least 0.1 S apart, moves of 0.6-1.6 s, dwells of 0-0.6 s;
    - ``"multi_sine"``: 2 or 3 components, frequencies in [1, 8] rad/s, phases in
      [0, 2 pi), amplitudes drawn in [0.02, 0.2] S and scaled so that the sum fits inside the
      margins around an offset drawn in the middle half of the stroke.

    Speeds and accelerations are then bounded by the actuator: each drawn reference is run
    under the teacher (``teacher_data``) on a plant with ``heavy`` times the nominal masses
    and inertias, and redrawn if the teacher needs more than ``max_force`` (40 N, the tuned
    controllers' limit, on a 1.5x plant by default): so every reference is one the limited
    actuator can follow on every plant of the training range. A reference within
    :data:`HELD_OUT_DISTANCE` of one of ``exclude`` (default: :func:`held_out`) is redrawn
    too, so that held-out cases stay unseen.

    Parameters
    ----------
    mech : SliderCrank, optional
        The nominal mechanism (default: the paper's).
    n : int
        Number of references (>= 1).
    seed : int
        Seed (>= 0); the same seed gives the same family.
    kinds : sequence of str
        The kinds drawn in turn (``FAMILY_KINDS`` by default).
    t_final : float
        Duration the references are checked (and duty cycles tabulated) over, s.
    max_force : float
        Largest teacher force allowed on the heavy plant, N (> 0).
    heavy : float
        Mass and inertia factor of the plant of that check (> 0).
    exclude : sequence of FamilyMember, optional
        References the family must stay away from (default: the held-out set); ``[]`` for
        none.

    Returns
    -------
    list of FamilyMember
        ``n`` references.

    Raises
    ------
    ValueError
        For an unknown kind, a bad ``n``, ``seed``, ``t_final``, ``max_force`` or ``heavy``,
        or when 200 draws in a row fail the checks (the bounds cannot be met on ``mech``).

    Examples
    --------
    >>> from slidercrank import training
    >>> fam = training.reference_family(n=2, seed=3, kinds=("sine",), t_final=2.0)
    >>> all(m.kind == "sine" for m in fam)
    True
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    kinds = tuple(kinds)
    if not kinds:
        raise ValueError("kinds must name at least one kind")
    for k in kinds:
        if k not in FAMILY_KINDS:
            raise ValueError(f"kinds has unknown kind {k!r} (allowed: {', '.join(FAMILY_KINDS)})")
    for name, v in (("t_final", t_final), ("max_force", max_force), ("heavy", heavy)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    mech = mech if mech is not None else _native.SliderCrank()
    if not isinstance(mech, _native.SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    avoid = held_out(t_final) if exclude is None else list(exclude)
    stroke = float(mech.stroke)
    rng = np.random.default_rng(seed)
    out: list[FamilyMember] = []
    n_sine = 0
    for i in range(int(n)):
        kind = kinds[i % len(kinds)]
        for _attempt in range(200):
            if kind == "sine":
                m = _draw_sine(rng, stroke, full=n_sine % 3 == 0)
            elif kind == "point_to_point":
                m = _draw_cycle(rng, stroke, t_final)
            else:
                m = _draw_multi(rng, stroke)
            if any(parameter_distance(m, h, stroke) < HELD_OUT_DISTANCE for h in avoid):
                continue
            if _fits(m, mech, t_final, max_force, heavy):
                break
        else:
            raise ValueError(
                f"no {kind} reference met the bounds in 200 draws (max_force={max_force} N on "
                f"a {heavy}x plant): the mechanism needs other ranges"
            )
        if kind == "sine":
            n_sine += 1
        out.append(FamilyMember(m.kind, m.params, m.reference, f"{kind}[{i}]"))
    return out


def _draw_sine(rng: np.random.Generator, stroke: float, full: bool) -> FamilyMember:
    if full:
        return _sine(0.5 * stroke, 0.5 * stroke, float(rng.uniform(1.5, 3.4)))
    margin = 0.05 * stroke
    amp = float(rng.uniform(0.05, 0.4) * stroke)
    lo, hi = margin + amp, stroke - margin - amp
    offset = float(rng.uniform(lo, hi))
    return _sine(offset, amp, float(rng.uniform(1.0, 6.0)))


def _draw_cycle(rng: np.random.Generator, stroke: float, t_final: float) -> FamilyMember:
    margin = 0.05 * stroke
    k = int(rng.integers(2, 4))
    while True:
        pts = [float(v) for v in rng.uniform(margin, stroke - margin, k)]
        if all(abs(a - b) >= 0.1 * stroke for a, b in itertools.pairwise([*pts, pts[0]])):
            break
    return _cycle(
        [*pts, pts[0]], float(rng.uniform(0.6, 1.6)), float(rng.uniform(0.0, 0.6)), t_final
    )


def _draw_multi(rng: np.random.Generator, stroke: float) -> FamilyMember:
    margin = 0.05 * stroke
    k = int(rng.integers(2, 4))
    offset = float(rng.uniform(0.25, 0.75) * stroke)
    amps = rng.uniform(0.02, 0.2, k) * stroke
    room = min(offset - margin, stroke - margin - offset)
    if amps.sum() > room:
        amps *= room / amps.sum()
    omegas = rng.uniform(1.0, 8.0, k)
    phases = rng.uniform(0.0, 2 * math.pi, k)
    return _multi(
        offset, [float(v) for v in amps], [float(v) for v in omegas], [float(v) for v in phases]
    )


def _fits(
    m: FamilyMember, mech: _native.SliderCrank, t_final: float, max_force: float, heavy: float
) -> bool:
    """The reference fits the mechanism and the teacher follows it within ``max_force`` on
    the heavy plant (started on the reference, no noise, true velocities)."""
    try:
        m.reference.validate(mech)
    except ValueError:
        return False
    _x, _y, rec = teacher_data(
        mech=mech,
        reference=m.reference,
        runs=1,
        t_final=t_final,
        dt=2e-3,
        inertia_range=(heavy, heavy),
        observer=False,
        theta0_offset=0.0,
        omega0_offset=0.0,
        record=True,
    )
    return bool(np.max(np.abs(rec["force"])) <= max_force)


# -------------------------------------------------------------------------------------------
# The tuned network's recipe
# -------------------------------------------------------------------------------------------


@dataclass
class HybridTraining:
    """What :func:`train_hybrid` did.

    Attributes
    ----------
    net : SRWNN
        The trained (5, 8) network, memory reset.
    loss : ndarray
        Loss history (mean e^2/2 per epoch, online, in network units).
    train_rms_N : float
        RMS force error of the trained network on the training data, N (memory reset per
        run, no update).
    validation_rms_N : float
        The same on the validation runs, N.
    untrained_validation_rms_N : float
        The same for the initial network, N.
    paper_validation_rms_N : float
        The same on two runs of the paper's sine on validation plants, N.
    force_rms_N : float
        RMS of the teacher force on the training data, N.
    references : list of FamilyMember
        The training references.
    seconds : float
        Wall time, s.
    settings : dict
        The recipe's settings (seeds, sizes, ranges, epochs, learning rate).
    """

    net: SRWNN
    loss: NDArray[np.float64]
    train_rms_N: float
    validation_rms_N: float
    untrained_validation_rms_N: float
    paper_validation_rms_N: float
    force_rms_N: float
    references: list[FamilyMember]
    seconds: float
    settings: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """The fit in one line.

        Returns
        -------
        str
            RMS teacher force and RMS fit errors (train, validation), N.

        Examples
        --------
        >>> from slidercrank import training
        >>> r = training.train_hybrid(n_references=3, epochs=1, t_final=1.0, progress=False)
        >>> "validation" in r.summary()
        True
        """
        return (
            f"RMS teacher force {self.force_rms_N:.3f} N; RMS fit error: train "
            f"{self.train_rms_N:.3f} N, validation {self.validation_rms_N:.3f} N (untrained "
            f"{self.untrained_validation_rms_N:.3f} N), paper's sine on validation plants "
            f"{self.paper_validation_rms_N:.3f} N; {len(self.loss)} epochs, "
            f"{self.seconds:.0f} s"
        )


#: Output scale of the tuned network, N per unit: the tuned hybrid's ``output_scale``, read
#: from the Rust schema (``teacher_data(inputs="tuned")`` divides by it).
_OUTPUT_SCALE = float(_native.closed_loop_schema()["values"]["tuned"]["hybrid"]["output_scale"])


def initial_network(seed: int = 7, d_min: float = 1e-3) -> SRWNN:
    """The untrained (5, 8) network the tuned recipe starts from.

    Weights uniform in: ``a`` [-0.2, 0.2], ``m`` [-1, 1], ``d`` [1, 3], ``theta`` 0 (no
    self-recurrence: the recipe does not train it), ``w`` [-0.5, 0.5], from
    ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    seed : int
        Seed of the weights.
    d_min : float
        Smallest allowed ``|d_jk|`` (the network's configuration, kept by training and by
        the hybrid that runs it).

    Returns
    -------
    SRWNN
        The network.

    Examples
    --------
    >>> from slidercrank import training
    >>> training.initial_network().n_weights
    133
    """
    net = SRWNN(5, 8, d_min=d_min)
    rng = np.random.default_rng(seed)
    lay = net.layout()
    w = np.zeros(net.n_weights)
    for g, (lo, hi) in {"a": (-0.2, 0.2), "m": (-1, 1), "d": (1, 3), "w": (-0.5, 0.5)}.items():
        s = lay[g]
        w[s] = rng.uniform(lo, hi, s.stop - s.start)
    net.weights = w
    return net


def fit(
    net: SRWNN,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    *,
    epochs: int,
    lr: tuple[float, float] = (1e-4, 3e-6),
    stride: int = 5,
    seed: int = 1,
    progress: bool = True,
) -> NDArray[np.float64]:
    """Fits ``net`` to teacher data the way the tuned recipe does; returns the loss history.

    Adam on ``a, m, d, w`` with ``theta`` kept at 0 (no self-recurrence: the network is then a
    static map, so training on every ``stride``-th sample loses little of the strongly
    correlated 1 kHz data), truncated gradients, whole runs shuffled (seeded), the learning
    rate falling geometrically from ``lr[0]`` in the first epoch to ``lr[1]`` in the last: one
    :func:`slidercrank.train` call per epoch (Adam's moments restart each epoch). A large
    constant rate makes Adam chase the target sample by sample: a good online error, a bad
    static map at the end.

    Parameters
    ----------
    net : SRWNN
        The network, trained in place (its ``theta`` group should be 0).
    x : ndarray, shape (runs, N, n_inputs)
        Inputs, as :func:`slidercrank.teacher_data` returns them.
    y : ndarray, shape (runs, N)
        Targets.
    epochs : int
        Passes over the data (>= 1).
    lr : tuple of float
        Learning rate in the first and the last epoch (> 0).
    stride : int
        Every ``stride``-th sample is used (>= 1).
    seed : int
        Seed of the shuffling (epoch ``e`` uses ``seed + e``).
    progress : bool
        Show a progress bar with the RMS fit error in network units.

    Returns
    -------
    ndarray, shape (epochs,)
        The loss of each epoch (mean e^2/2, online).

    Raises
    ------
    ValueError
        For a bad ``epochs``, ``lr`` or ``stride`` (named), or bad data (from ``train``).

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import training
    >>> x, y = sc.teacher_data(runs=2, t_final=1.0)
    >>> loss = training.fit(training.initial_network(), x, y, epochs=3, progress=False)
    >>> loss.shape
    (3,)
    """
    lr0, lr1 = (float(v) for v in lr)
    if not all(math.isfinite(v) and v > 0 for v in (lr0, lr1)):
        raise ValueError(f"lr must be two finite rates > 0, got {lr!r}")
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1, got {stride!r}")
    if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)) or epochs < 1:
        raise ValueError(f"epochs must be an integer >= 1, got {epochs!r}")
    xa, ya = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if xa.ndim != 3 or xa.shape[2] != net.n_inputs:
        raise ValueError(
            f"x must have shape (runs, N, n_inputs = {net.n_inputs}) (what teacher_data "
            f"returns; one run of shape (N, n_inputs) is x[None]), got shape {xa.shape}"
        )
    if ya.shape != xa.shape[:2]:
        raise ValueError(f"y must have shape (runs, N) = {xa.shape[:2]}, got shape {ya.shape}")
    xs = np.ascontiguousarray(xa[:, ::stride])
    ys = np.ascontiguousarray(ya[:, ::stride])
    bar: Any = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(epochs), desc="SRWNN training", unit="epoch")
    losses: list[float] = []
    try:
        for e in range(int(epochs)):
            rate = lr0 * (lr1 / lr0) ** (e / max(int(epochs) - 1, 1))
            rates = {"a": rate, "m": rate, "d": rate, "theta": 0.0, "w": rate}
            h = train(
                net, xs, ys, epochs=1, lr=rates, optimizer="adam", mode="truncated", seed=seed + e
            )
            losses.append(float(h[-1]))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(rms=f"{math.sqrt(2 * h[-1]):.4f}")
    finally:
        if bar is not None:
            bar.close()
    return np.asarray(losses)


def train_hybrid(
    *,
    seed: int = TRAIN_SEED,
    validation_seed: int = VALIDATION_SEED,
    epochs: int = 60,
    n_references: int = 48,
    paper_runs: int = 0,
    n_validation: int = 8,
    t_final: float = 10.0,
    inertia_range: tuple[float, float] = (0.7, 1.5),
    noise_std: float = 1e-5,
    lr: tuple[float, float] = (1e-4, 3e-6),
    skip: float = 0.5,
    stride: int = 5,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> HybridTraining:
    """Trains the tuned hybrid's (5, 8) network on a family (the recipe of the shipped
    weights; ``slidercrank train-hybrid`` runs it and writes the Rust constant).

    Data: ``n_references`` references of :func:`reference_family` drawn with ``seed`` (sines,
    duty cycles, multi-sines, none near the held-out set) plus ``paper_runs`` runs of the
    paper's sine (none by default: 16 of them improved the static fit on that sine, 4.3 to
    2.6 N RMS on the nominal plant, but made the closed loop worse, 0.021 to 0.028 mm RMS e4
    on the nominal plant and 0.080 to 0.121 mm on the 1.3x one), one teacher run of
    ``t_final`` s
    at 1 kHz on each, the plant's masses and inertias drawn per run in ``inertia_range``,
    ``noise_std`` m of Gaussian noise on the measured slider position, the velocities of the
    tuned observer, each run started on its reference, the first ``skip`` s left out (the
    start-up transient of the observer and the teacher); inputs of the tuned input spec, target
    the teacher force / 10 N. Validation: ``n_validation`` runs drawn the same
    way with ``validation_seed`` (references and plants), at the full 1 kHz. Training: from
    :func:`initial_network`, Adam on ``a, m, d, w`` with ``theta`` kept at 0 (no
    self-recurrence offline: the network is then a static map, so every ``stride``-th sample
    carries nearly all of the information of the strongly correlated 1 kHz samples, at a
    fifth of the cost), truncated gradients, whole runs shuffled (seeded); the learning rate
    falls geometrically from ``lr[0]`` in the first epoch to ``lr[1]`` in the last, one
    ``sc.train`` call per epoch (Adam's moments restart each epoch).

    Parameters
    ----------
    seed, validation_seed : int
        Seeds of the training and validation data.
    epochs : int
        Passes over the training data.
    n_references, n_validation : int
        Number of training and validation runs on family references (one reference each).
    paper_runs : int
        Number of training runs on the paper's sine (>= 0).
    t_final : float
        Length of each run, s.
    inertia_range : tuple of float
        Range of the plant's mass and inertia factor.
    noise_std : float
        Slider position noise, m.
    lr : tuple of float
        Adam's learning rate in the first and in the last epoch. A large constant rate makes
        Adam chase the target sample by sample: a good online error, a bad static map at the
        end (2e-4 constant: validation error 3-12 N from epoch to epoch).
    skip : float
        Start of every run left out of the data, s.
    stride : int
        Training on every ``stride``-th sample.
    progress : bool
        Show progress bars (data and training).
    log : callable, optional
        Called with a line of text at each stage (e.g. ``print``).

    Returns
    -------
    HybridTraining
        The network and its fit.

    Raises
    ------
    ValueError
        For bad settings (from :func:`reference_family`, ``teacher_data`` or ``train``).

    Examples
    --------
    >>> from slidercrank import training
    >>> r = training.train_hybrid(n_references=3, epochs=2, t_final=1.0, progress=False)
    >>> r.net.n_inputs, len(r.loss)
    (5, 2)
    """
    for name, v, low in (
        ("epochs", epochs, 1),
        ("n_references", n_references, 1),
        ("n_validation", n_validation, 1),
        ("paper_runs", paper_runs, 0),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    lr0, lr1 = (float(v) for v in lr)
    if not all(math.isfinite(v) and v > 0 for v in (lr0, lr1)):
        raise ValueError(f"lr must be two finite rates > 0, got {lr!r}")
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1, got {stride!r}")
    if not (math.isfinite(skip) and 0 <= skip < t_final):
        raise ValueError(f"skip must be in [0, t_final), got {skip!r}")
    t0 = time.perf_counter()
    say = log if log is not None else (lambda _s: None)

    def data(s: int, n: int, paper: int) -> tuple[Any, Any, list[FamilyMember]]:
        fam = reference_family(n=n, seed=s, t_final=t_final)
        refs = [m.reference for m in fam] + [_native.Sine()] * paper
        x, y = teacher_data(
            reference=refs,
            runs=len(refs),
            t_final=t_final,
            inertia_range=inertia_range,
            noise_std=[0.0, 0.0, 0.0, noise_std],
            seed=s,
            observer=True,
            theta0_offset=0.0,
            omega0_offset=0.0,
        )
        k = round(skip / 1e-3)
        return x[:, k:], y[:, k:], fam

    say(f"drawing {n_references} training references (seed {seed}) and running the teacher")
    x, y, fam = data(seed, n_references, paper_runs)
    say(f"drawing {n_validation} validation references (seed {validation_seed})")
    xv, yv, _ = data(validation_seed, n_validation, 0)
    # The paper's sine on other plants of the range (the validation seed's plants).
    xp, yp = (a[n_validation:] for a in data(validation_seed, n_validation, 2)[:2])
    net = initial_network()
    untrained = math.sqrt(2 * net.evaluate(xv, yv)) * _OUTPUT_SCALE
    say(f"training {epochs} epochs on {x.shape[0] * len(range(0, x.shape[1], stride))} samples")
    loss = fit(net, x, y, epochs=epochs, lr=(lr0, lr1), stride=stride, progress=progress)
    return HybridTraining(
        net=net,
        loss=loss,
        train_rms_N=math.sqrt(2 * net.evaluate(x, y)) * _OUTPUT_SCALE,
        validation_rms_N=math.sqrt(2 * net.evaluate(xv, yv)) * _OUTPUT_SCALE,
        paper_validation_rms_N=math.sqrt(2 * net.evaluate(xp, yp)) * _OUTPUT_SCALE,
        untrained_validation_rms_N=untrained,
        force_rms_N=float(np.sqrt(np.mean(y**2))) * _OUTPUT_SCALE,
        references=fam,
        seconds=time.perf_counter() - t0,
        settings={
            "seed": seed,
            "validation_seed": validation_seed,
            "epochs": epochs,
            "n_references": n_references,
            "paper_runs": paper_runs,
            "n_validation": n_validation,
            "t_final": t_final,
            "inertia_range": tuple(inertia_range),
            "noise_std": noise_std,
            "lr": (lr0, lr1),
            "skip": skip,
            "stride": stride,
        },
    )


def tuned_weights_source(result: HybridTraining, command: str) -> str:
    """The Rust source of ``crates/slidercrank-control/src/hybrid/tuned_weights.rs``.

    The weights as ``net.to_rust("TUNED_WEIGHTS")`` writes them (bit-exact literals), with the
    crate-internal path, under a header that names the generating ``command`` and the fit.

    Parameters
    ----------
    result : HybridTraining
        What :func:`train_hybrid` returned.
    command : str
        The command line that generated it.

    Returns
    -------
    str
        The file's contents.

    Raises
    ------
    ValueError
        If the network's configuration is not the default one the tuned hybrid uses.

    Examples
    --------
    >>> from slidercrank import training
    >>> r = training.train_hybrid(n_references=3, epochs=1, t_final=1.0, progress=False)
    >>> src = training.tuned_weights_source(r, "slidercrank train-hybrid")
    >>> "pub const TUNED_WEIGHTS: Weights<f64, 5, 8>" in src
    True
    """
    net = result.net
    default = SRWNN(net.n_inputs, net.n_wavelons)
    if (net.d_min, net.sensitivity_limit) != (default.d_min, default.sensitivity_limit):
        raise ValueError("net must have the default configuration (d_min, sensitivity_limit)")
    src = net.to_rust("TUNED_WEIGHTS")
    # Keep the weights constant only (the tuned hybrid uses SrwnnConfig::default()).
    body = src[src.index("pub const TUNED_WEIGHTS:") : src.index("/// Network configuration")]
    body = body.replace("slidercrank_control::srwnn::", "").rstrip() + "\n"
    st = result.settings
    lo, hi = st.get("inertia_range", (math.nan, math.nan))
    header = (
        "//! Offline-trained SRWNN weights of the tuned hybrid preset (generated, do not edit):\n"
        f"//! `{command}`.\n"
        f"//! Inputs `InputSpec::extended()`, output scale {_OUTPUT_SCALE:g} N. Trained on "
        f"{len(result.references)} references of the\n"
        f"//! family (seed {st.get('seed')}) and {st.get('paper_runs')} runs of the paper's "
        f"sine, plants {lo:g}-{hi:g}x the nominal\n"
        f"//! masses and inertias, {st.get('epochs')} epochs; "
        f"RMS fit error {result.train_rms_N:.3f} N (train),\n"
        f"//! {result.validation_rms_N:.3f} N (validation, seed {st.get('validation_seed')}), "
        f"{result.paper_validation_rms_N:.3f} N on the paper's sine.\n"
        "//! Recipe: docs/tuning.md.\n"
    )
    return _rustfmt(header + "\nuse crate::srwnn::Weights;\n\n/// The weights.\n" + body)


def _rustfmt(src: str) -> str:
    """``src`` as ``cargo fmt`` leaves it (the workspace checks the format), if rustfmt is on
    the PATH; unchanged otherwise."""
    import shutil
    import subprocess

    exe = shutil.which("rustfmt")
    if exe is None:
        return src
    r = subprocess.run(
        [exe, "--edition", "2021", "--emit", "stdout"],
        input=src,
        capture_output=True,
        text=True,
        check=False,
    )
    return r.stdout if r.returncode == 0 and r.stdout else src


def write_tuned_weights(result: HybridTraining, out: PathLike, command: str) -> Path:
    """Writes :func:`tuned_weights_source` to ``out`` (parent directories must exist).

    Parameters
    ----------
    result : HybridTraining
        What :func:`train_hybrid` returned.
    out : str or path-like
        The file to write.
    command : str
        The command line named in the header.

    Returns
    -------
    Path
        The path written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from slidercrank import training
    >>> r = training.train_hybrid(n_references=3, epochs=1, t_final=1.0, progress=False)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = training.write_tuned_weights(r, pathlib.Path(d) / "w.rs", "cmd")
    ...     p.read_text().startswith("//! Offline-trained")
    True
    """
    p = Path(out)
    p.write_text(tuned_weights_source(result, command))
    return p
