"""Checks of :func:`slidercrank.simulate`'s arguments that Python makes before the native
parser (which checks everything else): strings where numbers belong are refused with the string
quoted, the seed's bound is stated, and a :class:`~slidercrank.SampledReference` is compared
with the run's time span.

Kept apart from ``simulate.py`` so that each check is one small function."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from slidercrank._native import SampledReference

__all__ = ["check_scenario"]

#: The settings that take a number, or an array of numbers (one per controller sample).
NUMERIC = (
    "t_final",
    "dt",
    "noise_std",
    "force_limit",
    "friction",
    "coulomb",
    "coulomb_band",
    "load_torque",
    "disturbance_force",
    "quant_rad",
    "quant_m",
    "theta0",
    "omega0",
    "observer_after",
    "rtol",
    "atol",
)
#: Largest seed (the generator's seed is an unsigned 64-bit integer).
SEED_MAX = 2**64 - 1


def check_no_strings(scenario: Mapping[str, Any]) -> None:
    """``TypeError`` naming the setting if a number (or array of numbers) is given as a
    string, the string quoted (``'10'`` is not ``10``)."""
    for name in NUMERIC:
        v = scenario.get(name)
        if isinstance(v, (str, bytes)):
            raise TypeError(f"{name} must be a number, got the string {v!r}")


def check_seed(scenario: Mapping[str, Any]) -> None:
    """``TypeError`` stating the bound for a seed that is not an integer in
    ``[0, 2**64 - 1]``."""
    seed = scenario.get("seed")
    if seed is None:
        return
    bound = f"seed must be an integer in [0, 2**64 - 1] (= {SEED_MAX})"
    if isinstance(seed, bool) or not hasattr(seed, "__index__"):
        raise TypeError(f"{bound}, got {seed!r}")
    # Out of range is a TypeError too, as the native parser's (no u64 holds it).
    if not 0 <= seed.__index__() <= SEED_MAX:
        raise TypeError(f"{bound}, got {seed}")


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
            stacklevel=5,
        )
    if t1 < t_final - eps:
        warnings.warn(
            f"reference: the SampledReference ends at t = {t1:g} s, before t_final = "
            f"{t_final:g} s; after it the reference is held at a[-1] = {a[-1]:g} m",
            UserWarning,
            stacklevel=5,
        )


def check_scenario(scenario: Mapping[str, Any], default_t_final: float) -> None:
    """Every check above on one scenario (the keyword arguments of ``simulate``)."""
    check_no_strings(scenario)
    check_seed(scenario)
    t_final = scenario.get("t_final", default_t_final)
    if isinstance(t_final, (int, float)) and t_final > 0:
        check_sampled_span(scenario.get("reference"), float(t_final))
