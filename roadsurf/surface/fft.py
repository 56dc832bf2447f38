"""FFT synthesis of the 2D road surface: the wavenumber grid, its cell variances
and the padded transform (``method="fft"`` of :func:`roadsurf.surface`).

See docs/surfaces.md for the method, the padding rule and its error bound.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft as sfft

from ..checks import check_finite_array, check_increasing, check_positive
from ..isotropic import IsotropicSpectrum, check_edges, isotropic_spectrum, surface_spectrum
from ..psd import RoadPSD

__all__ = ["DEFAULT_PAD", "FFTPlan", "cell_variances", "check_pad", "clear_plan_cache",
           "fft_plan", "fft_surface"]

#: Default FFT padding, in units of ``1 / n_min`` (see docs/surfaces.md).
DEFAULT_PAD = 2.0
_TWO_PI = 2.0 * math.pi


def check_pad(pad: Any) -> float:
    """``pad`` (units of ``1 / n_min``) validated: a number >= 1."""
    p = check_positive("pad", pad)
    if p < 1.0:
        raise ValueError(
            f"pad must be >= 1 (padding of the FFT periods in units of 1/n_min); got {pad!r}"
        )
    return p



def _s2r_table(iso: IsotropicSpectrum) -> tuple[np.ndarray, np.ndarray]:
    """Table of ``g = S2r(k) sqrt(n_outer^2 - k^2)`` (smooth) on ``[n_min, n_outer)``."""
    lo, hi = iso.n_min, iso.n_outer
    s = np.linspace(0.0, 1.0, 1025)[1:]
    k = np.unique(np.concatenate([np.geomspace(lo, hi, 16385)[:-1],
                                  hi - (hi - lo) * 0.05 * s**2]))
    k = k[k < hi]
    g = iso(k) * np.sqrt((hi - k) * (hi + k))
    return np.log(k), g


#: Cells per block of rows in :func:`cell_variances` (temporaries of ~0.5 MB each).
_BLOCK_CELLS = 1 << 16


class _SmoothQuadrature:
    """The cell classification and the Gauss-Legendre rule of :func:`cell_variances`,
    applied to blocks of rows of the grid (see there for the rule)."""

    def __init__(self, iso: IsotropicSpectrum, e1: np.ndarray, e2: np.ndarray,
                 h: float) -> None:
        self.iso, self.h = iso, h
        a1, b1 = e1[:-1], e1[1:]
        a2, b2 = e2[:-1], e2[1:]
        self.near1 = np.where((a1 <= 0) & (b1 >= 0), 0.0, np.minimum(np.abs(a1), np.abs(b1)))
        self.far1 = np.maximum(np.abs(a1), np.abs(b1))
        self.near2 = np.where((a2 <= 0) & (b2 >= 0), 0.0, np.minimum(np.abs(a2), np.abs(b2)))
        self.far2 = np.maximum(np.abs(a2), np.abs(b2))
        self.c1, self.d1 = 0.5 * (a1 + b1), 0.5 * (b1 - a1)
        self.c2, self.d2 = 0.5 * (a2 + b2), 0.5 * (b2 - a2)
        self.kn = iso.kink_rings()
        # (w + 1) / 3: the steepness of S2r ~ k^-(w+1) in the order tiers below
        self.steep = max(1.0, (float(np.max(iso.slopes, initial=2.0)) + 1.0) / 3.0)
        self._table: tuple[np.ndarray, np.ndarray] | None = None

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """:func:`_s2r_table` of the spectrum, computed on first use."""
        if self._table is None:
            self._table = _s2r_table(self.iso)
        return self._table

    def fill(self, out: np.ndarray, j0: int, j1: int) -> np.ndarray:
        """Integrate the smooth cells of rows ``j0:j1`` into ``out``; return the
        mask ``(j1 - j0, n1)`` of the special cells (left to the exact integrals)."""
        iso, h = self.iso, self.h
        n_min, n_out = iso.n_min, iso.n_outer
        r_lo = np.hypot(self.near2[j0:j1, None], self.near1[None, :])
        r_hi = np.hypot(self.far2[j0:j1, None], self.far1[None, :])
        active = (r_hi > n_min) & (r_lo < n_out)
        special = active & ((r_lo < max(n_min, 6.0 * h)) | (r_hi > n_out - 3.0 * h))
        # rings where S2r has a kink (slope changes >= KINK_SPLIT of the piecewise power
        # law; an unresolved smaller one shifts the cell's variance by ~ |dw| h / kappa
        # <= 3e-3 |dw|): a ring kn meets the cell when r_lo - h < kn < r_hi + h
        if self.kn.size:
            near = (np.searchsorted(self.kn, r_hi + h)
                    > np.searchsorted(self.kn, r_lo - h, side="right"))
            special |= active & near
        smooth = active & ~special
        if not np.any(smooth):
            return special
        # Gauss-Legendre order by the distance (in cells) to the origin and to the outer
        # ring, where S2r ~ k^-(w+1) and ~ (n_outer - k)^-1/2 vary: the tensor midpoint
        # rule's relative error is ~0.4 (h/k)^2 (w = 2) and ~0.03 (h/d)^2 at ring
        # distance d, the 2-point rule's ~0.02 (h/k)^4: all below ~4e-7 with these tiers
        lk, g = self.table()
        dist = np.minimum(r_lo / self.steep, 3.0 * (n_out - r_hi))
        order = np.where(dist >= 1000.0 * h, 1, np.where(dist >= 40.0 * h, 2, 4))
        c2, d2 = self.c2[j0:j1], self.d2[j0:j1]
        for nodes in (1, 2, 4):
            jj, ii = np.nonzero(smooth & (order == nodes))
            if jj.size == 0:
                continue
            gx, gw = np.polynomial.legendre.leggauss(nodes)
            q1 = self.c1[:, None] + self.d1[:, None] * gx[None, :]      # (n1, nodes)
            q2 = c2[:, None] + d2[:, None] * gx[None, :]                # (rows, nodes)
            acc = np.zeros(jj.size)
            for p in range(nodes):
                for q in range(nodes):
                    kk = np.hypot(q1[ii, p], q2[jj, q])
                    val = np.interp(np.log(kk), lk, g) / np.sqrt((n_out - kk) * (n_out + kk))
                    acc += gw[p] * gw[q] * val
            out[j0 + jj, ii] = acc * self.d1[ii] * d2[jj]
        return special


def cell_variances(iso: IsotropicSpectrum, k1_edges: Any, k2_edges: Any) -> np.ndarray:
    """Variance ``integral_cell S2 dk1 dk2`` of each cell of a wavenumber grid, m^2.

    Cells cut by the ``n_min`` circle, closer than six cell sizes to the
    origin (where ``S2r ~ kappa^-(w+1)`` varies fast across a cell), near a
    kink ring (slope change of a two-slope or tabulated spectrum) or within
    three cell sizes of the singular ``n_outer`` ring are integrated exactly by
    :meth:`~roadsurf.isotropic.IsotropicSpectrum.cell_integral`; the others
    (where ``S2r`` is smooth on the cell) by a 4 x 4, 2 x 2 or 1 x 1
    Gauss-Legendre rule on a table of ``S2r``, the order chosen by the distance
    to the origin and to the ``n_outer`` ring in cell sizes (relative error
    below 1e-6 there, checked in the tests against ``cell_integral``). This is
    the same quantity as ``cell_integral``, about 50 times faster on the large
    grids of :func:`surface`.

    Parameters
    ----------
    iso : IsotropicSpectrum
        The 2D spectrum.
    k1_edges : array_like, shape (n1 + 1,)
        Increasing cell edges along ``k1``, cycles/m.
    k2_edges : array_like, shape (n2 + 1,)
        Increasing cell edges along ``k2``, cycles/m.

    Returns
    -------
    ndarray, shape (n2, n1)
        Cell variances, m^2.
    """
    e1, e2 = check_edges(k1_edges, k2_edges)
    h = max(float(np.max(np.diff(e1))), float(np.max(np.diff(e2))))
    n1, n2 = e1.size - 1, e2.size - 1
    out = np.zeros((n2, n1))
    special = np.zeros((n2, n1), dtype=bool)
    quad = _SmoothQuadrature(iso, e1, e2, h)
    # blocks of rows of ~_BLOCK_CELLS cells: every cell's arithmetic is the same as on
    # the whole grid (elementwise), but the temporaries stay in cache (a 4.5e6-cell plan
    # in about half the time, most on the first call of a process, where the whole-grid
    # temporaries were fresh pages: benchmarks/RESULTS.md, bench_scale numba)
    step = max(1, _BLOCK_CELLS // n1)
    for j0 in range(0, n2, step):
        special[j0:j0 + step] = quad.fill(out, j0, min(n2, j0 + step))
    # exact cell integrals on blocks of 16 columns x contiguous runs of special rows
    # (few calls: the per-call overhead of cell_integral dominates otherwise)
    cols = np.flatnonzero(special.any(axis=0))
    for c0 in range(0, cols.size, 16):
        blk = cols[c0:c0 + 16]
        i0, i1 = int(blk[0]), int(blk[-1]) + 1
        rows = np.flatnonzero(special[:, i0:i1].any(axis=1))
        breaks = np.flatnonzero(np.diff(rows) > 1)
        starts = np.concatenate([[0], breaks + 1])
        stops = np.concatenate([breaks + 1, [rows.size]])
        for s0, s1 in zip(starts, stops):
            j0, j1 = int(rows[s0]), int(rows[s1 - 1]) + 1
            exact = iso.cell_integral(e1[i0:i1 + 1], e2[j0:j1 + 1])
            sub = special[j0:j1, i0:i1]
            out[j0:j1, i0:i1][sub] = exact[sub]
    return out


@dataclass(frozen=True, eq=False)
class FFTPlan:
    """Wavenumber grid and cell variances of the padded FFT synthesis.

    Attributes
    ----------
    n_fft : int
        Longitudinal FFT length; the longitudinal period is ``Lx = n_fft dx``.
    nx : int
        Samples kept along x.
    dx : float
        Longitudinal spacing, m.
    lx, ly : float
        Periods, m: ``Lx >= (nx - 1) dx + pad / n_min``, ``Ly = width + pad / n_min``.
    n_outer : float
        Outer wavenumber of the 2D spectrum, cycles/m: the cells cover
        ``|k1| <= n_max`` (band-limited along x) and ``|k2| <= n_outer``.
    width : float
        Largest lateral extent ``y[-1] - y[0]`` the plan serves, m.
    i_max, j_max : int
        Cells ``k1 = i / Lx``, ``i = 0..i_max`` and ``k2 = j / Ly``, ``j = -j_max..j_max``.
    var : ndarray, shape (2 j_max + 1, i_max + 1)
        Cell variances ``integral_cell S2``, m^2 (read-only); the last column is
        integrated up to ``k1 = n_max`` only.
    """

    n_fft: int
    nx: int
    dx: float
    lx: float
    ly: float
    i_max: int
    j_max: int
    width: float
    var: np.ndarray = field(repr=False)
    n_outer: float = math.nan

    @property
    def k1(self) -> np.ndarray:
        """Longitudinal wavenumbers of the cells, shape (i_max + 1,), cycles/m."""
        return np.arange(self.i_max + 1) / self.lx

    @property
    def k2(self) -> np.ndarray:
        """Lateral wavenumbers of the cells, shape (2 j_max + 1,), cycles/m."""
        return np.arange(-self.j_max, self.j_max + 1) / self.ly

    def half_plane_variance(self) -> np.ndarray:
        """Variance of each half-plane mode (``k`` and ``-k`` together), m^2.

        Shape ``(2 j_max + 1, i_max + 1)``: ``2 var`` on ``i > 0`` and on
        ``i = 0, j > 0``; 0 elsewhere. ``E[z(p) z(q)] = sum 2 var cos(2 pi k.(p - q))``.
        """
        v = 2.0 * self.var
        v[: self.j_max + 1, 0] = 0.0
        return v


@functools.lru_cache(maxsize=8)
def _fft_plan_cached(psd: RoadPSD, nx: int, dx: float, width: float, pad: float,
                     n_outer: float | None = None) -> FFTPlan:
    # keyed by the spectrum itself: RoadPSD equality / hash compare type and attribute
    # values (no serialisation), so user subclasses are cached like the built-ins
    iso = isotropic_spectrum(psd, n_outer=n_outer)
    n_min, n_max = iso.n_min, iso.n_max
    length = (nx - 1) * dx
    n_fft = sfft.next_fast_len(math.ceil((length + pad / n_min) / dx), real=True)
    while True:
        lx = n_fft * dx
        i_max = math.ceil(n_max * lx - 0.5)
        if i_max <= n_fft // 2:
            break
        n_fft = sfft.next_fast_len(n_fft + 2, real=True)
    ly = width + pad / n_min
    j_max = math.ceil(iso.n_outer * ly - 0.5)
    e1 = (np.arange(i_max + 2) - 0.5) / lx
    e1[-1] = min(e1[-1], n_max)           # band-limited along x: |k1| <= n_max
    e2 = (np.arange(-j_max, j_max + 2) - 0.5) / ly
    var = cell_variances(iso, e1, e2)
    var.setflags(write=False)
    return FFTPlan(n_fft=n_fft, nx=nx, dx=dx, lx=lx, ly=ly, i_max=i_max, j_max=j_max,
                   width=width, var=var, n_outer=iso.n_outer)


def clear_plan_cache() -> None:
    """Forget the cached FFT plans of :func:`fft_plan` (e.g. to time a cold start)."""
    _fft_plan_cached.cache_clear()


def fft_plan(psd: RoadPSD, nx: int, dx: float, width: float, pad: float = DEFAULT_PAD,
             n_outer: float | None = None) -> FFTPlan:
    """The padded FFT grid for ``nx`` samples at ``dx`` and lines spanning ``width``.

    Cached (the 8 most recent plans), so ensembles of surfaces with the same
    spectrum and sampling pay for the cell variances once.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited spectrum.
    nx : int
        Number of longitudinal samples (>= 2).
    dx : float
        Longitudinal spacing, m (``<= 1/(2 n_max)``).
    width : float
        Lateral extent of the lines to synthesise, ``y[-1] - y[0]``, m (>= 0).
    pad : float
        Padding in units of ``1 / n_min`` (>= 1).
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``;
        :func:`roadsurf.isotropic_spectrum`).

    Returns
    -------
    FFTPlan
    """
    iso = surface_spectrum(psd, n_outer)
    if not (isinstance(nx, (int, np.integer)) and nx >= 2):
        raise ValueError(f"nx must be an integer >= 2; got {nx!r}")
    dx = check_positive("dx", dx)
    width = check_positive("width", width, allow_zero=True)
    return _fft_plan_cached(iso.psd, int(nx), dx, width, check_pad(pad), iso.n_outer)


def _coefficients(plan: FFTPlan, rng: np.random.Generator) -> np.ndarray:
    """The complex cell coefficients of :func:`fft_surface` (its draw order),
    ``(2 j_max + 1, i_max + 1)``.

    The two planes of ``xi`` are drawn one after the other into one buffer (the same
    stream as one ``(2, ...)`` draw) and combined in place: the same values as
    ``sqrt(var / 2) * (xi[0] + 1j * xi[1])`` with half the temporaries, which on a
    large plan were fresh pages on the first call of a process.
    """
    xi = rng.standard_normal(plan.var.shape)
    coef = np.empty(plan.var.shape, dtype=complex)
    coef.real = xi
    rng.standard_normal(out=xi)
    coef.imag = xi
    np.multiply(plan.var, 0.5, out=xi)
    np.sqrt(xi, out=xi)
    np.multiply(coef, xi, out=coef)
    coef[: plan.j_max + 1, 0] = 0.0                        # keep one of k, -k on i = 0
    return coef


def fft_surface(plan: FFTPlan, y: Any, rng: np.random.Generator) -> np.ndarray:
    """Heights ``(ny, nx)`` at ``x = i dx`` and lateral positions ``y`` (FFT method).

    Parameters
    ----------
    plan : FFTPlan
        From :func:`fft_plan`, with ``width >= y[-1] - y[0]``.
    y : array_like, shape (ny,)
        Increasing lateral positions, m.
    rng : numpy.random.Generator
        Randomness.

    Returns
    -------
    ndarray, shape (ny, nx)
        Heights, m.

    Notes
    -----
    Draw order (a contract): ``xi = rng.standard_normal((2, 2 j_max + 1, i_max + 1))``;
    the coefficient of cell ``(k1_i, k2_j)`` is ``sqrt(var_ij / 2) (xi[0] + 1j xi[1])``
    on the half plane ``i > 0`` or ``i = 0, j > 0`` and the surface is
    ``2 Re sum c exp(2 pi i (k1 x + k2 (y - y_c)))``, ``y_c = (y[0] + y[-1]) / 2``
    (the other entries of ``xi`` are drawn and unused).
    """
    ya = check_finite_array("y", y, ndim=1)
    if ya.size == 0:
        raise ValueError("y must be a non-empty strictly increasing array (m); got no position")
    check_increasing("y", ya, unit="m")
    if ya[-1] - ya[0] > plan.width * (1.0 + 1e-9) + 1e-12:
        raise ValueError(f"y spans {ya[-1] - ya[0]:.6g} m, more than the plan's width "
                         f"{plan.width:.6g} m (its lateral padding would be too small)")
    n_fft, nx, i_max = plan.n_fft, plan.nx, plan.i_max
    coef = _coefficients(plan, rng)
    k2 = plan.k2
    yc = 0.5 * (ya[0] + ya[-1])                           # phase origin: centre line
    ny = ya.size
    z = np.empty((ny, nx))
    nfreq = n_fft // 2 + 1
    block = max(1, min(ny, (1 << 21) // nfreq))
    for q0 in range(0, ny, block):
        q1 = min(ny, q0 + block)
        e = np.exp(1j * _TWO_PI * np.outer(k2, ya[q0:q1] - yc))  # (n2, nb)
        b = coef.T @ e                                            # (n1, nb)
        spec = np.zeros((q1 - q0, nfreq), dtype=complex)
        spec[:, 1: i_max + 1] = n_fft * b[1:].T
        if 2 * i_max == n_fft:
            # Nyquist column (dx = 1/(2 n_max)): irfft weighs it once, and its sine
            # part vanishes at the samples; 2 Re(b) (-1)^m is its exact sampled value
            spec[:, i_max] = 2.0 * n_fft * b[i_max].real
        z[q0:q1] = sfft.irfft(spec, n=n_fft, axis=1)[:, :nx]
        z[q0:q1] += 2.0 * b[0].real[:, None]
    return z

