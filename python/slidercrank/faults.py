"""Sensor faults injected into the measurement the controller sees (never into the plant).

>>> import slidercrank as sc
>>> burst = sc.SensorFault("zero", start=5.0, duration=0.05, channel="a")
>>> res = sc.simulate("hybrid", t_final=6.0, sensor_faults=[burst])
>>> int(res.sensor_fault.sum())
50

A fault corrupts one channel (``"theta1"``, the crank encoder, which ``theta2`` and
``theta3`` are computed from; ``"a"``, the slider; or ``"both"``) on the samples ``t_k`` in
``[start, start + duration)``, after the noise and the quantization. The kinds:

- ``"dropout"``: the sample is lost and the last value handed on is held;
- ``"dropout_nan"``: the sample is lost and reads NaN;
- ``"freeze"``: the sensor freezes at the value it read just before the fault;
- ``"bias"``: ``value`` (rad or m) is added;
- ``"drift"``: an offset growing at ``value`` per second (rad/s or m/s) is added;
- ``"spike"``: the reading is off by ``value`` (rad or m), alternating in sign;
- ``"zero"``: the reading is 0 (a cable that reads zero);
- ``"stuck"``: the reading is stuck at ``value`` (rad or m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FAULT_KINDS", "SensorFault", "random_bursts"]

#: The kinds of sensor fault, and whether each takes a ``value``.
FAULT_KINDS: dict[str, bool] = {
    "dropout": False,
    "dropout_nan": False,
    "freeze": False,
    "bias": True,
    "drift": True,
    "spike": True,
    "zero": False,
    "stuck": True,
}

_CHANNELS = ("theta1", "a", "both")


@dataclass(frozen=True)
class SensorFault:
    """One sensor fault of a run: ``kind`` on ``channel`` from ``start`` for ``duration``
    seconds, with ``value`` for the kinds that take one (see the module's docs)."""

    kind: str
    start: float
    duration: float
    channel: str = "a"
    value: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in FAULT_KINDS:
            raise ValueError(f"kind must be one of {', '.join(FAULT_KINDS)}, got {self.kind!r}")
        if not isinstance(self.channel, str) or self.channel not in _CHANNELS:
            raise ValueError(f"channel must be one of {', '.join(_CHANNELS)}, got {self.channel!r}")
        for name in ("start", "duration", "value"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TypeError(f"{name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
        if self.start < 0.0:
            raise ValueError(f"start must be >= 0 s, got {self.start!r}")
        if self.duration <= 0.0:
            raise ValueError(f"duration must be > 0 s, got {self.duration!r}")
        if self.value != 0.0 and not FAULT_KINDS[self.kind]:
            raise ValueError(f"value is not used by a {self.kind!r} fault, got {self.value!r}")

    def _native(self) -> tuple[str, str, float, float, float]:
        return (self.kind, self.channel, float(self.start), float(self.duration), float(self.value))


def random_bursts(
    kind: str,
    *,
    n: int,
    t_final: float,
    duration: float,
    channel: str = "a",
    value: float = 0.0,
    t_min: float = 0.0,
    seed: int = 0,
) -> list[SensorFault]:
    """``n`` bursts of ``kind`` of ``duration`` seconds each, at start times drawn uniformly
    from ``[t_min, t_final - duration]`` with the seed ``seed`` (sorted; they may overlap).

    >>> [round(f.start, 3) for f in random_bursts("spike", n=2, t_final=10.0, duration=0.01,
    ...                                          value=1e-3, seed=1)]
    [5.113, 9.495]
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    if not (math.isfinite(t_final) and math.isfinite(t_min) and t_final - duration > t_min):
        raise ValueError(
            f"t_final - duration must exceed t_min, got t_final {t_final!r}, duration "
            f"{duration!r}, t_min {t_min!r}"
        )
    rng = np.random.default_rng(seed)
    starts = np.sort(rng.uniform(t_min, t_final - duration, size=n))
    return [SensorFault(kind, float(t), duration, channel, value) for t in starts]
