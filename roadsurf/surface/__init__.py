"""Homogeneous isotropic 2D road surfaces consistent with a 1D road spectrum.

A road is a 2D random surface ``z(x, y)`` (x longitudinal, y lateral, m) whose
spectrum is the isotropic ``S2r(|k|)`` of :mod:`roadsurf.isotropic`,
band-limited along x: every longitudinal line has the road's 1D PSD, and lines
have the physical coherence, so wheel tracks taken from one surface are
correlated as on a real road.

Modules: :mod:`~roadsurf.surface.generate` (:func:`surface`, ``METHODS``),
:mod:`~roadsurf.surface.fft` (the padded FFT: :func:`fft_plan`, :func:`fft_surface`),
:mod:`~roadsurf.surface.randomization` (plane waves at any points: :func:`surface_at`),
:mod:`~roadsurf.surface.sampled` (the :class:`Surface` type). This package face
re-exports their public names. See docs/surfaces.md.

``roadsurf.surface`` as an attribute of :mod:`roadsurf` is the function
:func:`surface`; this package is reached with ``import roadsurf.surface`` or
``from roadsurf.surface import ...``.
"""

from __future__ import annotations

from .fft import (
    DEFAULT_PAD,
    FFTPlan,
    cell_variances,
    check_pad,
    clear_plan_cache,
    fft_plan,
    fft_surface,
)
from .generate import METHODS, surface
from .randomization import (
    DEFAULT_MODES,
    Modes,
    check_modes,
    evaluate_modes,
    random_modes,
    surface_at,
)
from .sampled import Surface

__all__ = [
    "DEFAULT_MODES",
    "DEFAULT_PAD",
    "METHODS",
    "FFTPlan",
    "Modes",
    "Surface",
    "cell_variances",
    "check_modes",
    "check_pad",
    "clear_plan_cache",
    "evaluate_modes",
    "fft_plan",
    "fft_surface",
    "random_modes",
    "surface",
    "surface_at",
]
