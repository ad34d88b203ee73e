"""The hybrid's normalization derived from a mechanism, its reference family and its actuator.

The network of the hybrid controller sees scaled inputs ``(feature - offset) * scale`` and
supplies ``output_scale * y`` newtons. :func:`hybrid_normalization` derives both from the
mechanism (its stroke and its inverse dynamics), the reference family's characteristic
frequency and the force limit, with the equations of ``docs/normalization.md`` (computed in
Rust: ``slidercrank_control::hybrid::normalization::derive``). On the paper's mechanism it
gives the tuned preset's constants: ``InputSpec::extended`` and 10 N.
"""

from __future__ import annotations

import math
from typing import Any

from slidercrank import _native

__all__ = ["hybrid_normalization"]


def hybrid_normalization(
    mech: _native.SliderCrank | None = None,
    *,
    omega: float = 2.5133,
    force_limit: float = 40.0,
    error_fraction: float = 1.0 / 600.0,
    error_rate: float = 10.0,
) -> dict[str, Any]:
    """The hybrid's input spec and output scale for a mechanism.

    Parameters
    ----------
    mech : SliderCrank, optional
        The nominal mechanism (default: the paper's).
    omega : float
        Characteristic angular frequency of the reference family, rad/s (> 0): the design
        reference is the full-stroke sine at it (the paper's 2.5133 rad/s by default).
    force_limit : float
        Actuator limit, N (> 0; ``math.inf``: none): it caps the output scale.
    error_fraction : float
        Slider error of one input unit as a fraction of the stroke (> 0).
    error_rate : float
        Velocity error of one input unit is ``error_fraction * stroke * error_rate``, 1/s (> 0).

    Returns
    -------
    dict
        ``features`` (names), ``offset``, ``scale``, ``output_scale`` (N), the form
        :meth:`SRWNN.with_input_spec` and ``teacher_data(input_spec=...)`` take, and
        ``force_rms`` (N), the RMS inverse-dynamics force of the design reference.

    Raises
    ------
    ValueError
        For a value out of range (named).
    TypeError
        If ``mech`` is not a SliderCrank.

    Examples
    --------
    >>> import slidercrank as sc
    >>> n = sc.hybrid_normalization()
    >>> n["features"]
    ['e4', 'de4', 'ref_pos', 'ref_vel', 'ref_acc']
    >>> n["offset"][2], n["output_scale"]
    (0.3, 10.0)
    """
    if mech is not None and not isinstance(mech, _native.SliderCrank):
        raise TypeError(f"mech must be a SliderCrank, got {type(mech).__name__}")
    for name, v in (
        ("omega", omega),
        ("force_limit", force_limit),
        ("error_fraction", error_fraction),
        ("error_rate", error_rate),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"{name} must be a number, got {type(v).__name__}")
        if math.isnan(v):
            raise ValueError(f"{name} must not be NaN")
    return dict(
        _native.hybrid_normalization(
            mech,
            omega=float(omega),
            force_limit=float(force_limit),
            error_fraction=float(error_fraction),
            error_rate=float(error_rate),
        )
    )
