"""The :func:`surface` generator: a homogeneous isotropic random road surface on a grid.

The 2D spectrum is the isotropic ``S2r(|k|)`` of :func:`roadsurf.isotropic_spectrum`
(``Gd`` continued past the band to ``n_outer``, default ``8 n_max``), band-limited
along x only: every longitudinal line has exactly the 1D PSD ``Gd`` on
``[n_min, n_max]`` and the coherence between lines is the isotropic one.
``method="fft"`` draws the grid by the padded FFT of :mod:`roadsurf.surface.fft`;
``method="randomization"`` evaluates the plane waves of
:mod:`roadsurf.surface.randomization` at the grid points. ``x = i dx`` from 0,
``y = (j - (ny - 1)/2) dy`` centred on 0. See docs/surfaces.md (padding rule,
error bounds, strata, draw order).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..checks import SeedLike, check_in, check_memory, check_positive, seed_record, surface_bytes
from ..isotropic import outer_band, surface_spectrum
from ..profiles import check_nyquist_step, check_sampling
from ..psd import RoadPSD
from .fft import DEFAULT_PAD, check_pad, fft_plan, fft_surface
from .randomization import DEFAULT_MODES, check_modes, evaluate_modes, random_modes
from .sampled import Surface

__all__ = ["METHODS", "surface"]

#: Generation methods of :func:`surface`.
METHODS = ("fft", "randomization")


# ----------------------------------------------------------------------------
# Public generator
# ----------------------------------------------------------------------------

def _lateral(psd: RoadPSD, width: Any, dy: Any) -> np.ndarray:
    width = check_positive("width", width)
    dy = check_nyquist_step("dy", check_positive("dy", dy), psd.n_max, " laterally")
    if width < dy:
        raise ValueError(f"width must be >= dy={dy} m (at least two lines); got width={width}")
    ny = round(width / dy) + 1
    return (np.arange(ny) - 0.5 * (ny - 1)) * dy


def surface(psd: RoadPSD, length: float, width: float, dx: float, dy: float | None = None,
            seed: SeedLike = None, method: str = "fft", *, n_modes: int | None = None,
            pad: float | None = None, n_outer: float | None = None) -> Surface:
    """Generate a homogeneous isotropic random road surface.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited 1D road spectrum ``Gd`` (m^3), e.g. ``ISO8608("C")``;
        every straight line of the surface has this PSD on ``[n_min, n_max]``.
    length : float
        Length, m (> 0): ``nx = round(length / dx) + 1`` samples at ``x = i dx``.
    width : float
        Width, m (>= dy): ``ny = round(width / dy) + 1`` lines at
        ``y = (j - (ny - 1)/2) dy`` (centred on 0, positive to the left).
    dx : float
        Longitudinal spacing, m, ``<= 1/(2 n_max)``.
    dy : float, optional
        Lateral spacing, m, ``<= 1/(2 n_max)``; default ``dx``.
    seed : int, SeedSequence, Generator or None
        Randomness; the same seed and inputs give a bit-identical surface.
    method : {"fft", "randomization"}
        Generator (see the module docstring and docs/surfaces.md).
    n_modes : int, optional
        Plane waves of ``"randomization"`` (default 2000).
    pad : float, optional
        FFT padding in units of ``1/n_min`` (default 2, must be >= 1): both
        periods exceed the returned extent by ``pad / n_min``.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``;
        :func:`roadsurf.isotropic_spectrum`). The surface is band-limited along
        x only (``|k1| <= n_max``): its lines along x have exactly ``Gd`` on
        the band, the coherence between them is the isotropic one.

    Returns
    -------
    Surface
        ``x`` (nx,), ``y`` (ny,), ``z`` (ny, nx), m.

    Raises
    ------
    ValueError
        Non-positive or non-finite sizes or steps; ``dx`` or ``dy`` coarser than
        ``1/(2 n_max)``; an unbounded spectrum; an option of the other method.

    Examples
    --------
    >>> import roadsurf as rs
    >>> s = rs.surface(rs.ISO8608("C"), length=20.0, width=4.0, dx=0.1, seed=1)
    >>> s.z.shape
    (41, 201)
    >>> s.track(0.9).z.shape
    (201,)
    """
    outer = outer_band(psd, n_outer) if isinstance(psd, RoadPSD) else None
    check_memory(f"surface(length={length!r}, width={width!r}, dx={dx!r}, dy={dy!r})",
                 surface_bytes(psd, length, width, dx, dy, method=method, pad=pad or DEFAULT_PAD,
                               n_modes=n_modes or DEFAULT_MODES, n_outer=outer),
                 hint="use a smaller or coarser surface (or surface_at in chunks)")
    check_in("method", method, METHODS)
    iso = surface_spectrum(psd, n_outer)
    psd = iso.psd
    length, dx, nx = check_sampling(psd, length, dx)
    y = _lateral(psd, width, dx if dy is None else dy)
    meta: dict[str, Any] = {"n_outer": iso.n_outer}
    if method == "fft":
        if n_modes is not None:
            raise ValueError(f"n_modes applies to method='randomization' only; got "
                             f"n_modes={n_modes!r} with method='fft'")
        p = check_pad(DEFAULT_PAD if pad is None else pad)
        plan = fft_plan(psd, nx, dx, float(y[-1] - y[0]), p, n_outer=iso.n_outer)
        rng, rec = seed_record(seed)
        z = fft_surface(plan, y, rng)
        meta["pad"] = p
    else:
        if pad is not None:
            raise ValueError(f"pad applies to method='fft' only; got pad={pad!r} with "
                             f"method='randomization'")
        m = check_modes(DEFAULT_MODES if n_modes is None else n_modes)
        rng, rec = seed_record(seed)
        z = evaluate_modes(random_modes(iso, m, rng), np.arange(nx) * dx, y)
        meta["n_modes"] = m
    return Surface(x=np.arange(nx) * dx, y=y, z=z, psd=psd, method=method, seed=rec, meta=meta)

