"""The randomization method of the 2D road surface: stratified random plane waves
evaluated at any points (:func:`surface_at`, ``method="randomization"`` of
:func:`roadsurf.surface`).

See docs/surfaces.md for the strata, the band limit along x and the
draw order. Numba kernels at module level with ``cache=True``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit, prange

from ..checks import (
    SeedLike,
    check_finite_array,
    check_memory,
    seed_record,
    surface_at_bytes,
    uniform_step,
)
from ..isotropic import IsotropicSpectrum, surface_spectrum
from ..progress import Progress, chunk_size
from ..psd import RoadPSD

__all__ = ["DEFAULT_MODES", "Modes", "check_modes", "evaluate_modes", "random_modes",
           "surface_at"]

#: Default number of plane waves of the randomization method.
DEFAULT_MODES = 2000
#: Share of the randomization strata spread log-uniformly over the band.
_BETA = 0.5


def check_modes(n_modes: Any) -> int:
    """``n_modes`` validated: an integer >= 1."""
    if not (isinstance(n_modes, (int, np.integer)) and not isinstance(n_modes, bool)
            and n_modes >= 1):
        raise ValueError(f"n_modes must be an integer >= 1; got {n_modes!r}")
    return int(n_modes)



@dataclass(frozen=True, eq=False)
class Modes:
    """Plane waves of the randomization method (see :func:`random_modes`).

    Attributes
    ----------
    k1, k2 : ndarray, shape (n_modes,)
        Wavenumber components (cycles/m), longitudinal and lateral.
    a, b : ndarray, shape (n_modes,)
        Cosine and sine amplitudes, m.
    """

    k1: np.ndarray
    k2: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def n_modes(self) -> int:
        """Number of plane waves."""
        return int(self.k1.size)


def random_modes(psd: RoadPSD | IsotropicSpectrum, n_modes: int = DEFAULT_MODES,
                 seed: SeedLike = None, *, n_outer: float | None = None) -> Modes:
    """Draw the plane waves of the randomization method.

    Parameters
    ----------
    psd : RoadPSD or IsotropicSpectrum
        Band-limited 1D road spectrum (its isotropic 2D spectrum is used).
    n_modes : int
        Number of plane waves.
    seed : int, SeedSequence, Generator or None
        Randomness.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``, or
        that of an :class:`IsotropicSpectrum` passed as ``psd``).

    Returns
    -------
    Modes

    Notes
    -----
    Draw order (a contract): ``u = rng.random(M)`` (position in each radial
    stratum), ``perm = rng.permutation(M)`` and ``v = rng.random(M)`` (direction
    ``phi = phi0 + (pi - 2 phi0) (perm + v) / M``, ``phi0 = arccos(min(1,
    n_max / kappa))``), ``xi = rng.standard_normal((2, M))`` (amplitudes). See
    the module docstring for the strata. Band limit along x: a mode of radius
    ``kappa > n_max`` takes its direction uniformly on the arcs where
    ``|k1| <= n_max`` and carries the variance of its stratum times the arcs'
    share ``2 arcsin(n_max / kappa) / pi``, so the expected covariance is exactly
    that of the 2D spectrum restricted to ``|k1| <= n_max``.
    """
    iso = surface_spectrum(psd, n_outer)
    m = check_modes(n_modes)
    rng = seed if isinstance(seed, np.random.Generator) else seed_record(seed)[0]
    var = iso.variance
    lo, hi = iso.n_min, iso.n_outer
    s = np.linspace(0.0, 1.0, 1025)
    kt = np.unique(np.concatenate([np.geomspace(lo, hi, 4097), lo + (hi - lo) * 0.02 * s**2,
                                   hi - (hi - lo) * 0.02 * s**2]))
    kt = np.clip(kt, lo, hi)
    ft = iso.radial_cdf(kt) / var
    ft[0], ft[-1] = 0.0, 1.0
    gt = (1.0 - _BETA) * np.maximum.accumulate(ft) + _BETA * np.log(kt / lo) / math.log(hi / lo)
    k_edges = np.interp(np.arange(m + 1) / m, gt, kt)
    f_edges = np.clip(iso.radial_cdf(k_edges) / var, 0.0, 1.0)
    f_edges[0], f_edges[-1] = 0.0, 1.0
    f_edges = np.maximum.accumulate(f_edges)
    w = np.diff(f_edges)
    u = rng.random(m)
    kappa = iso.radial_ppf(np.clip(f_edges[:-1] + u * w, 0.0, 1.0))
    perm = rng.permutation(m)
    v = rng.random(m)
    c = np.minimum(1.0, iso.n_max / kappa)
    phi0 = np.arccos(c)
    phi = phi0 + (math.pi - 2.0 * phi0) * (perm + v) / m
    xi = rng.standard_normal((2, m))
    amp = np.sqrt(var * w * (2.0 / math.pi) * np.arcsin(c))
    return Modes(k1=kappa * np.cos(phi), k2=kappa * np.sin(phi), a=amp * xi[0], b=amp * xi[1])


# sin on [-pi/2, pi/2]: Taylor polynomial of degree 19 (error < 4e-14), Horner form.
# Module-level numba kernels with cache=True: compiled once per machine (on-disk cache),
# not once per process (a closure would recompile in every process, 1-2 s each).
_S0, _S1, _S2, _S3, _S4, _S5, _S6, _S7, _S8, _S9 = (
    (-1.0) ** k / math.factorial(2 * k + 1) for k in range(10))
_HALF_PI = 0.5 * math.pi


@njit(inline="always", fastmath=True, cache=True)
def _sin_poly(v):  # pragma: no cover - compiled
    v2 = v * v
    p = _S9 * v2 + _S8
    p = p * v2 + _S7
    p = p * v2 + _S6
    p = p * v2 + _S5
    p = p * v2 + _S4
    p = p * v2 + _S3
    p = p * v2 + _S2
    p = p * v2 + _S1
    p = p * v2 + _S0
    return v * p


@njit(inline="always", fastmath=True, cache=True)
def _wave(t, a, b):  # pragma: no cover - compiled
    # a cos(2 pi t) + b sin(2 pi t), t in cycles: exact reduction to one period,
    # then branch-free reflections so that the loop over modes vectorises (SIMD)
    t = t - np.floor(t + 0.5)
    u = 2.0 * np.pi * t                       # [-pi, pi)
    v = u
    if u > _HALF_PI:
        v = np.pi - u
    if u < -_HALF_PI:
        v = -np.pi - u
    return a * _sin_poly(_HALF_PI - abs(u)) + b * _sin_poly(v)


@njit(parallel=True, cache=True, fastmath=True)
def _sum_points(x, y, k1, k2, a, b, out):  # pragma: no cover - compiled
    n = x.size
    m = k1.size
    ch = 512
    nch = (n + ch - 1) // ch
    for c in prange(nch):
        lo = c * ch
        hi = min(n, lo + ch)
        for i in range(lo, hi):
            xi = x[i]
            yi = y[i]
            s = 0.0
            for j in range(m):
                s += _wave(k1[j] * xi + k2[j] * yi, a[j], b[j])
            out[i] = s


@njit(parallel=True, cache=True)
def _sum_rows(x0, dx, nx, y, k1, k2, a, b, out):  # pragma: no cover - compiled
    # uniform x: phase rotation along x, re-anchored exactly every 256 samples
    m = k1.size
    blk = 256
    nb = (nx + blk - 1) // blk
    ny = y.size
    for t in prange(ny * nb):
        r = t // nb
        lo = (t - r * nb) * blk
        hi = min(nx, lo + blk)
        c = np.empty(m)
        s = np.empty(m)
        cd = np.empty(m)
        sd = np.empty(m)
        xlo = x0 + lo * dx
        for j in range(m):
            th = 2.0 * np.pi * (k1[j] * xlo + k2[j] * y[r])
            c[j] = np.cos(th)
            s[j] = np.sin(th)
            d = 2.0 * np.pi * k1[j] * dx
            cd[j] = np.cos(d)
            sd[j] = np.sin(d)
        for i in range(lo, hi):
            acc = 0.0
            for j in range(m):
                acc += a[j] * c[j] + b[j] * s[j]
                cn = c[j] * cd[j] - s[j] * sd[j]
                s[j] = s[j] * cd[j] + c[j] * sd[j]
                c[j] = cn
            out[r, i] = acc


@njit(parallel=True, cache=True, fastmath=True)
def _sum_grid(x, y, k1, k2, a, b, out):  # pragma: no cover - compiled
    nx = x.size
    ny = y.size
    m = k1.size
    ch = 512
    nb = (nx + ch - 1) // ch
    for t in prange(ny * nb):
        r = t // nb
        lo = (t - r * nb) * ch
        hi = min(nx, lo + ch)
        yr = y[r]
        for i in range(lo, hi):
            xi = x[i]
            s = 0.0
            for j in range(m):
                s += _wave(k1[j] * xi + k2[j] * yr, a[j], b[j])
            out[r, i] = s


def _kernel_array(a: Any) -> np.ndarray:
    """``a`` as the one array type the kernels are compiled for: float64, C-contiguous,
    writeable (a copy only if needed; same values).

    Read-only inputs (the arrays of a ``Surface``, ``Profile`` or ``Tracks``, memory
    maps, broadcast views) would otherwise make numba compile, and cache, another
    specialisation of each kernel (compiled once per machine).
    """
    return np.require(a, dtype=np.float64, requirements=["C", "W"])


def evaluate_modes(modes: Modes, x: Any, y: Any, *, grid: bool = True) -> np.ndarray:
    """Sum the plane waves ``modes`` at the given points (numba, parallel).

    Parameters
    ----------
    modes : Modes
        From :func:`random_modes`.
    x, y : array_like
        ``grid=True``: 1-D longitudinal positions ``x`` (nx,) and lateral
        positions ``y`` (ny,), m; the result is the grid ``(ny, nx)``.
        ``grid=False``: any shapes that broadcast together; the result has the
        broadcast shape.
    grid : bool
        See above.

    Returns
    -------
    ndarray
        Heights, m.
    """
    args = (_kernel_array(modes.k1), _kernel_array(modes.k2), _kernel_array(modes.a),
            _kernel_array(modes.b))
    if grid:
        xa = check_finite_array("x", x, ndim=1)
        ya = check_finite_array("y", y, ndim=1)
        out = np.empty((ya.size, xa.size))
        if xa.size == 0 or ya.size == 0:
            return out
        _grid_in_chunks(xa, _kernel_array(ya), args, out)
        return out
    xa = check_finite_array("x", x)
    ya = check_finite_array("y", y)
    try:
        xb, yb = np.broadcast_arrays(xa, ya)
    except ValueError:
        raise ValueError(f"x and y must broadcast together with grid=False; got shapes "
                         f"{xa.shape} and {ya.shape}") from None
    shape = xb.shape
    xf = _kernel_array(xb.ravel())
    yf = _kernel_array(yb.ravel())
    out = np.empty(xf.size)
    step = 512 * chunk_size(512.0 * 30.0 * max(1, modes.n_modes))  # whole kernel chunks
    report = Progress("randomization surface", xf.size)
    try:
        for i0 in range(0, xf.size, step):
            i1 = min(xf.size, i0 + step)
            _sum_points(xf[i0:i1], yf[i0:i1], *args, out[i0:i1])
            report.update(i1)
    finally:
        report.close()
    return out.reshape(shape)


def _grid_in_chunks(xa: np.ndarray, ya: np.ndarray, args: tuple[np.ndarray, ...],
                    out: np.ndarray) -> None:
    """The grid kernels over rows of ``out`` in chunks of about
    :data:`roadsurf.progress.CHUNK_SECONDS` (progress and Ctrl-C between chunks).

    Every row is computed by the same operations whatever rows a call covers
    (the kernels' parallel loops are over rows and blocks of one row), so the
    result does not depend on the chunks.
    """
    dx = uniform_step(xa)  # the row kernel evaluates at x[0] + i dx (the one uniform rule)
    xk = _kernel_array(xa)
    per_row = xa.size * args[0].size * (8.0 if dx is not None else 30.0)
    step = chunk_size(per_row)
    report = Progress("randomization surface", ya.size)
    try:
        for r0 in range(0, ya.size, step):
            r1 = min(ya.size, r0 + step)
            if dx is not None:
                _sum_rows(float(xa[0]), float(dx), int(xa.size), ya[r0:r1], *args, out[r0:r1])
            else:
                _sum_grid(xk, ya[r0:r1], *args, out[r0:r1])
            report.update(r1)
    finally:
        report.close()


def surface_at(psd: RoadPSD, x: Any, y: Any, seed: SeedLike = None, *,
               n_modes: int = DEFAULT_MODES, grid: bool = True,
               n_outer: float | None = None) -> np.ndarray:
    """Heights of a random isotropic road surface at arbitrary points (randomization).

    The same ``(psd, seed, n_modes, n_outer)`` always define the same surface,
    whatever points are asked for: evaluating a long road chunk by chunk
    along x gives the same values as evaluating it at once (up to rounding,
    ~1e-12 relative), with memory for the output only.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited road spectrum ``Gd`` (m^3); the surface has its isotropic
        2D spectrum (:func:`~roadsurf.isotropic.isotropic_spectrum`).
    x, y : array_like
        Positions, m (x longitudinal, y lateral positive to the left). With
        ``grid=True`` (default) two 1-D arrays, x (nx,) and y (ny,), and the
        result is ``(ny, nx)`` (one row per lateral position, like
        ``Surface.z`` and ``Tracks.z``); uniformly spaced ``x`` takes a fast
        path (phase rotation). With ``grid=False``, any arrays that broadcast
        together; the result has the broadcast shape.
    seed : int, SeedSequence, Generator or None
        Randomness (see :func:`random_modes` for the draw order).
    n_modes : int, default 2000
        Number of plane waves. The ensemble statistics are exact for any
        ``n_modes``; a single realisation is closer to Gaussian and its line
        spectrum smoother with more modes. Cost is linear in ``n_modes``.
    grid : bool, default True
        Grid or point-set evaluation (see ``x, y``).
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``;
        :func:`roadsurf.isotropic_spectrum`). The surface is band-limited along
        x (``|k1| <= n_max``), so its lines along x have ``Gd`` on the band.

    Returns
    -------
    ndarray
        Heights, m: shape ``(ny, nx)`` with ``grid=True``, else the broadcast
        shape of ``x`` and ``y``.

    Examples
    --------
    >>> import numpy as np, roadsurf as rs
    >>> x = np.arange(0.0, 100.0, 0.05)
    >>> z = rs.surface_at(rs.ISO8608("C"), x, [-0.915, 0.915], seed=1)
    >>> z.shape
    (2, 2000)
    """
    check_memory("surface_at", surface_at_bytes(x, y, grid, n_modes),
                 hint="evaluate fewer points at a time (chunks along x give the same values)")
    modes = random_modes(psd, n_modes, seed, n_outer=n_outer)
    return evaluate_modes(modes, x, y, grid=grid)

