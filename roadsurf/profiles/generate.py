"""The :func:`profile` generator: a 1D random road profile from a spectrum ``Gd(n)``.

Two methods (``method="fft"``, the default, on the padded FFT period of
:mod:`roadsurf.profiles.fft1d`; ``method="harmonic"``, jittered cosines of
:mod:`roadsurf.profiles.harmonic`) give profiles whose ensemble variance and
PSD equal the target's, with exact bin variances. See docs/profiles.md.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..checks import SeedLike, check_in, check_memory, is_number, profile_bytes, seed_record
from ..psd import RoadPSD
from .fft1d import (
    AMPLITUDES,
    bin_variances,
    check_sampling,
    fft_grid,
    fft_synthesize,
    spectral_noise,
)
from .harmonic import harmonic_bins, harmonic_bytes, harmonic_synthesize
from .sampled import Profile

__all__ = ["METHODS", "check_start", "profile", "start_at"]

#: Generation methods accepted by :func:`profile`.
METHODS = ("fft", "harmonic")


def profile(psd: RoadPSD, length: float, dx: float, seed: SeedLike = None, *,
            method: str = "fft", amplitudes: str = "deterministic",
            n_harmonics: int | None = None, start: float = 0.0) -> Profile:
    """Generate a random road profile with one-sided displacement PSD ``psd``.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited target spectrum ``Gd(n)`` (m^3), e.g. ``ISO8608("C")``.
    length : float
        Length, m (> 0). ``nx = round(length / dx) + 1`` samples at
        ``x = start + i * dx``.
    dx : float
        Spacing, m; ``0 < dx <= 1/(2 n_max)`` (no aliasing of the band).
    seed : int, SeedSequence, Generator or None
        Randomness. Same seed and inputs give a bit-identical profile. ``None``
        draws fresh entropy, recorded in ``Profile.seed`` so the profile can be
        reproduced.
    method : {"fft", "harmonic"}
        ``"fft"``: spectral synthesis on a padded FFT period (:func:`fft_grid`).
        ``"harmonic"``: cosines, one per bin of ``[n_min, n_max]`` (log-spaced,
        then linear at the FFT grid's resolution: :func:`harmonic_bins`), each
        frequency uniform within its bin (not periodic).
    amplitudes : {"deterministic", "rayleigh"}
        ``"deterministic"``: each bin's amplitude is ``sqrt(2 var_k)`` and only
        the phase is random (the classic random-phase method; a realisation's
        spectrum is smooth). ``"rayleigh"``: complex Gaussian coefficients,
        i.e. a Gaussian process (amplitudes Rayleigh-distributed). Both have
        the same ensemble variance and PSD.
    n_harmonics : int, optional
        ``method="harmonic"`` only: use this many purely log-spaced bins
        instead of the default log-then-linear bins. The ensemble PSD is the
        bin-averaged ``Gd`` (uniform jitter), within ``w r / 2`` of ``Gd`` for
        relative bin width ``r`` (0.54 % for ``w = 2`` and 0.54 % log bins).
    start : float, keyword-only, default 0.0
        ``x`` of the first sample, m (finite), e.g. ``-L/2`` so that a tyre
        patch of length ``L`` centred on ``x = 0`` has road under it. The
        heights do not depend on it: the same seed gives the same ``z``,
        placed from ``start`` (the process is stationary).

    Returns
    -------
    Profile
        ``x`` (nx,), m; ``z`` (nx,), m; with ``psd``, ``method``,
        ``amplitudes`` and ``seed`` metadata.

    Notes
    -----
    Draw order (a contract, see :func:`spectral_noise`): ``rng =
    as_generator(seed)``; ``fft``: ``xi = spectral_noise(rng, grid.nf,
    amplitudes)``, ``z = fft_synthesize(grid, grid.amplitude * xi)``.
    ``harmonic``: with ``m`` bins (:func:`harmonic_bins`), ``xi =
    spectral_noise(rng, m, amplitudes)`` then ``u = rng.random(m)`` (the
    jitter: frequency ``lo_k + u_k (hi_k - lo_k)``).

    Examples
    --------
    >>> import roadsurf as rs
    >>> p = rs.profile(rs.ISO8608("C"), length=200.0, dx=0.05, seed=1)
    >>> p.x.shape, p.z.shape
    ((4001,), (4001,))
    """
    x0 = check_start(start)
    check_memory(f"profile(length={length!r}, dx={dx!r})", profile_bytes(psd, length, dx),
                 hint="use a shorter length or a coarser dx")
    check_in("method", method, METHODS)
    check_in("amplitudes", amplitudes, AMPLITUDES)
    length, dx, nx = check_sampling(psd, length, dx)
    if method == "harmonic" and n_harmonics is not None:
        if not (isinstance(n_harmonics, (int, np.integer)) and not isinstance(n_harmonics, bool)
                and n_harmonics >= 1):
            raise ValueError(f"n_harmonics must be an integer >= 1; got {n_harmonics!r}")
    elif method != "harmonic" and n_harmonics is not None:
        raise ValueError(
            f"n_harmonics applies to method='harmonic' only; got n_harmonics={n_harmonics!r} "
            f"with method={method!r}"
        )
    if method == "harmonic":
        check_memory(f"profile(length={length!r}, dx={dx!r}, method='harmonic')",
                     harmonic_bytes(psd, length, dx, n_harmonics),
                     hint="use a shorter length, a coarser dx, n_harmonics= or method='fft'")
    rng, rec = seed_record(seed)
    x = np.arange(nx) * dx
    if method == "fft":
        grid = fft_grid(psd, length, dx)
        xi = spectral_noise(rng, grid.nf, amplitudes)
        z = fft_synthesize(grid, grid.amplitude * xi)
    else:
        edges = harmonic_bins(psd, (nx - 1) * dx, n_harmonics)
        m = edges.size - 1
        var = bin_variances(psd, edges)
        xi = spectral_noise(rng, m, amplitudes)
        u = rng.random(m)
        freqs = edges[:-1] + u * np.diff(edges)
        z = harmonic_synthesize(x, freqs, np.sqrt(2.0 * var) * xi)
    meta: dict[str, Any] = {}
    if method == "harmonic":
        meta["n_harmonics"] = int(m)
    return Profile(x=start_at(x, x0), z=z, psd=psd, method=method, amplitudes=amplitudes,
                   seed=rec, meta=meta)


def check_start(start: Any) -> float:
    """``start`` (``x`` of the first sample, m) validated: a finite number."""
    if not is_number(start):
        raise ValueError(f"start must be a finite number (m, x of the first sample); got "
                         f"{start!r}")
    try:
        v = float(start)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        raise ValueError(f"start must be a finite number (m, x of the first sample); got "
                         f"{start!r}")
    return v


def start_at(x: np.ndarray, start: float) -> np.ndarray:
    """Positions ``x`` (from 0) moved to begin at ``start``: ``start + x`` (``x`` if 0)."""
    return x if start == 0.0 else start + x
