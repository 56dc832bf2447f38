"""One-dimensional random road profiles from a displacement spectrum ``Gd(n)``.

Two generators give statistically equivalent profiles whose ensemble variance
equals ``psd.variance()`` and whose ensemble PSD equals ``psd`` across the
band, both with EXACT bin variances (the integral of ``Gd`` over each bin):

``method="fft"`` (default, O(N log N))
    Spectral synthesis on the frequency grid of a padded FFT period
    (:mod:`roadsurf.profiles.fft1d`); the profile is the first ``nx`` samples of one period.
``method="harmonic"``
    Cosines with random phases at frequencies jittered inside log-spaced bins
    (:mod:`roadsurf.profiles.harmonic`); not periodic, O(N x M).

The FFT building blocks are public so that multivariate generators
(:mod:`roadsurf.tracks`) reuse the same grid and draw order and reproduce
``profile(psd, length, dx, seed)`` exactly as their first track.

Modules: :mod:`~roadsurf.profiles.generate` (:func:`profile`),
:mod:`~roadsurf.profiles.fft1d`, :mod:`~roadsurf.profiles.harmonic`,
:mod:`~roadsurf.profiles.sampled` (the :class:`Profile` type and the
:class:`SampledRoad` base of every sampled road). This package face re-exports
their public names. See docs/profiles.md.
"""

from __future__ import annotations

from .fft1d import (
    AMPLITUDES,
    FFT_PAD_CYCLES,
    FFTGrid,
    bin_variances,
    check_nyquist_step,
    check_sampling,
    fft_grid,
    fft_synthesize,
    spectral_noise,
)
from .generate import METHODS, check_start, profile, start_at
from .harmonic import HARMONICS_PER_OCTAVE, harmonic_bins, harmonic_bytes, harmonic_synthesize
from .sampled import Profile, SampledRoad

__all__ = [
    "AMPLITUDES",
    "FFT_PAD_CYCLES",
    "HARMONICS_PER_OCTAVE",
    "METHODS",
    "FFTGrid",
    "Profile",
    "SampledRoad",
    "bin_variances",
    "check_nyquist_step",
    "check_sampling",
    "check_start",
    "fft_grid",
    "fft_synthesize",
    "harmonic_bins",
    "harmonic_bytes",
    "harmonic_synthesize",
    "profile",
    "spectral_noise",
    "start_at",
]
