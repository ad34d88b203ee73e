"""Shared fixtures of the Python tests."""

from __future__ import annotations

import os

# Plots in tests are drawn off-screen: select the backend before matplotlib is imported.
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest

import slidercrank as sc


@pytest.fixture
def mech() -> sc.SliderCrank:
    """The default mechanism (Table 1 of the paper, masses 1 kg, horizontal plane)."""
    return sc.SliderCrank()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test run draws the same numbers."""
    return np.random.default_rng(20240611)


@pytest.fixture(params=[0.0, 9.81], ids=["horizontal", "vertical"])
def any_mech(request: pytest.FixtureRequest) -> sc.SliderCrank:
    """The mechanism without and with in-plane gravity, and with unequal masses so that
    symmetric mistakes (m1 for m2, ...) show."""
    return sc.SliderCrank(m1=1.3, m2=0.7, m3=1.9, gravity=request.param)
