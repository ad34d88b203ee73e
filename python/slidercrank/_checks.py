"""Checks of :func:`slidercrank.simulate`'s arguments that Python makes once the native parser
has checked everything else (each setting by its type and range in the Rust schema): a
:class:`~slidercrank.SampledReference` is compared with the run's time span (its warnings are
Python's ``warnings``).

Kept apart from ``simulate.py`` so that each check is one small function."""

from __future__ import annotations

import warnings
from typing import Any

from slidercrank._native import SampledReference

__all__ = ["check_sampled_span"]


def check_sampled_span(reference: Any, t_final: float) -> None:
    """For a :class:`~slidercrank.SampledReference`: ``ValueError`` if its table does not
    overlap the run's ``[0, t_final]`` (e.g. logger time stamps that start at 1000 s), and a
    ``UserWarning`` if it starts after 0 or ends before ``t_final`` (it is held at its first or
    last value there)."""
    if not isinstance(reference, SampledReference):
        return
    t, a = reference.t, reference.a
    t0, t1 = t[0], t[-1]
    if t0 >= t_final or t1 <= 0.0:
        raise ValueError(
            f"reference: the SampledReference's times run from {t0:g} s to {t1:g} s, outside "
            f"the run's 0 to {t_final:g} s: its times are seconds from the start of the run "
            f"(for logger time stamps pass t - t[0])"
        )
    # Rounding of the table's end points is not worth a warning.
    eps = 1e-9 * max(1.0, t_final)
    if t0 > eps:
        warnings.warn(
            f"reference: the SampledReference starts at t = {t0:g} s; before it the reference "
            f"is held at a[0] = {a[0]:g} m",
            UserWarning,
            stacklevel=4,
        )
    if t1 < t_final - eps:
        warnings.warn(
            f"reference: the SampledReference ends at t = {t1:g} s, before t_final = "
            f"{t_final:g} s; after it the reference is held at a[-1] = {a[-1]:g} m",
            UserWarning,
            stacklevel=4,
        )
