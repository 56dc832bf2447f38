"""Shared fixtures (kept small: each test module builds what it needs)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def iso_c():
    """The ISO 8608 class-C spectrum on the default band 0.011-2.83 cycles/m."""
    import roadsurf as rs

    return rs.ISO8608("C")


@pytest.fixture
def rng():
    """A seeded Generator for test data (never unseeded randomness)."""
    return np.random.default_rng(20260612)
