"""The lateral average of a tyre patch on a road line (the patch width on wheel-path lines).

A tyre patch of width ``W`` reads the average of the road over ``[y - W/2, y + W/2]``.
On a surface (several lines across the patch) :func:`vbi_backends.contact.road_elevation`
takes that average from the lines themselves. A line-based road (tracks only at the
wheel paths: ``identical``, ``independent``, ``isotropic`` or fitted-coherence tracks)
has no lateral data, so the width is applied as the EXACT second-order transfer of the
lateral average of an isotropic pavement: the average over ``u`` in ``[-W/2, W/2]`` of
lines of an isotropic surface has the one-sided PSD ``Gd(n) H_W(n)``,

    H_W(n) = (2 / W) * integral_0^W (1 - b / W) gamma(n, b) db,

``gamma`` the pavement's isotropic coherence (:func:`roadsurf.coherence`, the same
pavement property whatever description generated the wheel-path lines). The line is
filtered by ``sqrt(H_W(n))`` as a zero-phase filter (FFT, real positive transfer; the
line is extended by even reflection at both ends first, so the ends do not wrap);
the along-x patch average (length ``L``) follows as for every road. ``W -> 0`` gives
``H_W -> 1`` (the line); the surface's own lateral average is not touched.

``H_W`` is computed by Gauss-Legendre quadrature in ``b`` (:data:`N_B` nodes) of
:func:`roadsurf.coherence` on :data:`N_NODES` frequencies across the spectrum's band
(log-spaced, refined towards ``n_max``) and interpolated by a cubic spline in ``log n``
(cached per spectrum and width); below ``n_min`` / above ``n_max`` it is held at its
band-edge value (a line has no power there).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

import roadsurf as rs
from roadsurf.checks import check_positive

__all__ = ["N_B", "N_NODES", "has_spectrum", "lateral_patch_line", "lateral_transfer"]

#: Gauss-Legendre nodes of the ``b`` quadrature of ``H_W``.
N_B = 32
#: Frequencies of the ``H_W`` interpolation table.
N_NODES = 64
#: Even-reflection padding at each end of a filtered line, in patch widths.
PAD_WIDTHS = 40.0


def has_spectrum(road: Any) -> bool:
    """Whether ``road`` carries a line spectrum (``road.psd``, a :class:`roadsurf.RoadPSD`)
    from which the lateral transfer of a patch width can be computed."""
    return isinstance(getattr(road, "psd", None), rs.RoadPSD)


@functools.lru_cache(maxsize=32)
def _table(psd: Any, width: float) -> tuple[float, float, CubicSpline]:
    lo, hi = float(psd.n_min), float(psd.n_max)
    s = np.linspace(0.0, 1.0, N_NODES)
    n_log = lo * (hi / lo) ** s
    n_top = hi - (hi - lo) * (1.0 - s) ** 2 * 0.1      # clustered at n_max
    nodes = np.unique(np.clip(np.concatenate([n_log, n_top[n_top > 0.9 * hi]]), lo, hi))
    u, wq = np.polynomial.legendre.leggauss(N_B)
    b = 0.5 * width * (u + 1.0)
    wb = 0.5 * width * wq
    g = rs.coherence(psd, nodes[:, None], b[None, :])
    h = (2.0 / width) * np.sum((1.0 - b / width) * g * wb, axis=1)
    return lo, hi, CubicSpline(np.log(nodes), h)


def lateral_transfer(psd: Any, n: Any, width: float) -> np.ndarray:
    """The power transfer ``H_W(n)`` of the lateral average over a patch width (module
    docstring), dimensionless.

    Parameters
    ----------
    psd : roadsurf.RoadPSD
        Line spectrum of the isotropic pavement (band ``n_min .. n_max``).
    n : array_like
        Spatial frequencies, cycles/m (>= 0; held at the band-edge value outside the band).
    width : float
        Patch width ``W``, m (>= 0; 0 gives 1).

    Returns
    -------
    ndarray, shape of ``n``
        ``H_W(n)`` in ``[0, 1]``.
    """
    width = check_positive("width (tyre patch width)", width, allow_zero=True)
    n = np.asarray(n, dtype=float)
    if width == 0:
        return np.ones(n.shape)
    lo, hi, spline = _table(psd, float(width))
    return np.clip(spline(np.log(np.clip(n, lo, hi))), 0.0, 1.0)


def lateral_patch_line(z: Any, dx: float, psd: Any, width: float) -> np.ndarray:
    """A road line read through the lateral average of a patch of width ``width`` (m):
    ``z`` filtered by ``sqrt(H_W(n))`` (zero phase; module docstring).

    Parameters
    ----------
    z : array_like, shape (nx,)
        Line elevations, m, on a uniform grid of step ``dx``.
    dx : float
        Sampling step, m.
    psd : roadsurf.RoadPSD
        The pavement's line spectrum (:func:`lateral_transfer`).
    width : float
        Patch width, m (0: ``z`` unchanged).

    Returns
    -------
    ndarray, shape (nx,)
        m.
    """
    z = np.asarray(z, dtype=float)
    dx = check_positive("dx", dx)
    if width == 0 or z.size < 2:
        return z.copy()
    pad = min(z.size - 1, math.ceil(PAD_WIDTHS * width / dx))
    zz = np.concatenate([z[pad:0:-1], z, z[-2:-pad - 2:-1]]) if pad > 0 else z
    n = np.fft.rfftfreq(zz.size, dx)
    h = np.sqrt(lateral_transfer(psd, n, width))
    return np.fft.irfft(np.fft.rfft(zz) * h, zz.size)[pad:pad + z.size]
