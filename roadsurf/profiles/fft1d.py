"""FFT synthesis of 1D road profiles: exact bin variances, the padded frequency grid,
the spectral noise and the inverse transform (``method="fft"`` of
:func:`roadsurf.profile`; reused by :mod:`roadsurf.tracks`).

See :mod:`roadsurf.profiles` for the methods and docs/profiles.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.fft

from ..checks import check_in, check_positive
from ..psd import RoadPSD

__all__ = ["AMPLITUDES", "FFT_PAD_CYCLES", "FFTGrid", "bin_variances", "check_nyquist_step",
           "check_sampling", "fft_grid", "fft_synthesize", "spectral_noise"]

#: Padding rule of the FFT period, in longest wavelengths ``1/n_min`` (see :func:`fft_grid`).
FFT_PAD_CYCLES = 8
#: Amplitude models accepted by :func:`profile` and :func:`spectral_noise`.
AMPLITUDES = ("deterministic", "rayleigh")


def _power_law_knots(psd: RoadPSD) -> np.ndarray | None:
    """Knots between which ``Gd`` is an EXACT power law (``psd.segments()``), or None."""
    seg = psd.segments()
    return None if seg is None else np.asarray(seg.knots, dtype=float)


#: Gauss-Legendre rule and the widest panel (in ln n) of the generic bin quadrature.
_GL8 = np.polynomial.legendre.leggauss(8)
_GL_PANEL = 0.05


def _quadrature_bins(psd: RoadPSD, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``integral_a^b Gd dn`` per contiguous bin for a spectrum without exact pieces.

    Panels split at ``psd.kinks()`` and at most ``_GL_PANEL`` wide in ``ln n``,
    8-point Gauss-Legendre in ``ln n`` on each: for a smooth ``Gd`` the error is
    at rounding level (degree-15 exactness on panels where ``ln Gd`` varies by
    less than ~0.05 w).
    """
    out = np.zeros(a.shape)
    act = b > a
    if not np.any(act):
        return out
    lo, hi = float(a[act][0]), float(b[act][-1])
    kinks = np.asarray(psd.kinks(), dtype=float)
    f = np.unique(np.concatenate([a[act], b[act], kinks[(kinks > lo) & (kinks < hi)]]))
    la, lb = np.log(f[:-1]), np.log(f[1:])
    m = np.maximum(1, np.ceil((lb - la) / _GL_PANEL)).astype(int)
    owner = np.repeat(np.arange(la.size), m)
    step = np.repeat((lb - la) / m, m)
    start = np.repeat(la, m) + step * (np.arange(owner.size) - np.repeat(np.cumsum(m) - m, m))
    x, wq = _GL8
    u = start[:, None] + 0.5 * step[:, None] * (x[None, :] + 1.0)
    nn = np.exp(u)
    sub = np.sum(psd(nn) * nn * wq[None, :], axis=1) * 0.5 * step
    panel = np.bincount(owner, weights=sub, minlength=la.size)
    ia = np.searchsorted(f, a[act])
    out[act] = np.add.reduceat(panel, ia)
    return out


def bin_variances(psd: RoadPSD, edges: np.ndarray) -> np.ndarray:
    """Exact variance of ``Gd`` in each frequency bin, ``psd.variance(e[k], e[k+1])``.

    Vectorised closed form for spectra with exact pieces
    (:meth:`~roadsurf.psd.RoadPSD.segments`: ISO 8608, two-slope,
    tabulated): on a piece where ``Gd(n) = g_j (n/k_j)**s_j``,
    ``integral_a^b Gd dn = g_j k_j (a/k_j)**(s_j+1) expm1((s_j+1) ln(b/a)) / (s_j+1)``,
    free of cancellation between neighbouring bins; bins that straddle a
    knot call ``psd.variance(lo, hi)``. Any other
    :class:`~roadsurf.psd.RoadPSD` subclass: vectorised Gauss-Legendre
    quadrature of ``Gd`` in ``ln n`` on panels split at ``psd.kinks()``
    (rounding-level accuracy for a smooth ``_shape``).

    Parameters
    ----------
    psd : RoadPSD
        Spectrum (band-limited).
    edges : ndarray, shape (nb + 1,)
        Increasing bin edges, cycles/m (may extend beyond the band).

    Returns
    -------
    ndarray, shape (nb,)
        Bin variances, m^2 (zero for bins outside the band).
    """
    e = np.clip(np.asarray(edges, dtype=float), psd.n_min, psd.n_max)
    a, b = e[:-1], e[1:]
    out = np.zeros(a.shape)
    knots = _power_law_knots(psd) if psd.bounded else None
    if knots is None:
        if not psd.bounded:
            for i in np.flatnonzero(b > a):
                out[i] = psd.variance(a[i], b[i])
            return out
        return _quadrature_bins(psd, a, b)
    g = psd(knots)
    seg_a = np.searchsorted(knots, a, side="right") - 1
    seg_b = np.searchsorted(knots, b, side="left") - 1
    active = b > a
    inside = active & (seg_a == seg_b)
    j = seg_a[inside]
    kj = knots[j]
    s = np.log(g[j + 1] / g[j]) / np.log(knots[j + 1] / kj)
    u = s + 1.0
    ai, bi = a[inside], b[inside]
    lr = np.log(bi / ai)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(u == 0.0, lr, np.expm1(u * lr) / np.where(u == 0.0, 1.0, u))
    out[inside] = g[j] * kj * (ai / kj) ** u * ratio
    for i in np.flatnonzero(active & ~inside):
        out[i] = psd.variance(a[i], b[i])
    return out


def check_nyquist_step(name: str, step: float, n_max: float, direction: str = "") -> float:
    """``step`` (m) checked against the band: ``step <= 1/(2 n_max)``, so that the band up
    to ``n_max`` (cycles/m) is not aliased (``direction``, e.g. ``" laterally"``, goes
    into the message). Returns ``step``."""
    bound = 1.0 / (2.0 * n_max)
    if step > bound * (1.0 + 1e-12):
        raise ValueError(
            f"{name} must be <= 1/(2*n_max) = {bound:.6g} m so that the band up to "
            f"n_max={n_max} cycles/m is not aliased{direction}; got {name}={step}"
        )
    return step


def check_sampling(psd: RoadPSD, length: Any, dx: Any) -> tuple[float, float, int]:
    """Validate ``length``, ``dx`` and the spectrum's band; return ``(length, dx, nx)``.

    ``nx = round(length / dx) + 1`` samples at ``x = i * dx``, ``i = 0 .. nx-1``
    (so the profile spans ``(nx - 1) * dx``, which equals ``length`` when
    ``length`` is a multiple of ``dx``).

    Raises
    ------
    ValueError
        ``length`` or ``dx`` not positive and finite; ``dx > 1/(2 n_max)``
        (the band would alias); ``length < dx``; a spectrum without a finite
        band ``0 < n_min < n_max < inf``.
    """
    if not isinstance(psd, RoadPSD):
        raise ValueError(f"psd must be a roadsurf.RoadPSD spectrum; got {type(psd).__name__}")
    length = check_positive("length", length)
    dx = check_positive("dx", dx)
    if not psd.bounded:
        raise ValueError(
            f"psd must be band-limited (0 < n_min < n_max < inf) to generate a profile; "
            f"got n_min={psd.n_min}, n_max={psd.n_max} cycles/m"
        )
    check_nyquist_step("dx", dx, psd.n_max)
    if length < dx:
        raise ValueError(f"length must be >= dx={dx} m; got length={length}")
    nx = round(length / dx) + 1
    return length, dx, nx


@dataclass(frozen=True, eq=False)
class FFTGrid:
    """Frequency grid of the FFT synthesis (see :func:`fft_grid`).

    Attributes
    ----------
    n_fft : int
        FFT length (samples per period); the period is ``n_fft * dx`` m.
    nx : int
        Number of profile samples kept (``nx <= n_fft``).
    dx : float
        Sample spacing, m.
    dn : float
        Frequency resolution ``1 / (n_fft dx)``, cycles/m.
    k0 : int
        Index, in the ``rfft`` array of length ``n_fft // 2 + 1``, of the
        first band bin: ``n[i] = (k0 + i) * dn``.
    n : ndarray, shape (nf,)
        Centre frequencies of the bins that carry variance, cycles/m.
    bin_variance : ndarray, shape (nf,)
        Exact variance of ``Gd`` over each bin ``[n - dn/2, n + dn/2]``, m^2;
        sums to ``psd.variance()``.
    """

    n_fft: int
    nx: int
    dx: float
    dn: float
    k0: int
    n: np.ndarray = field(repr=False)
    bin_variance: np.ndarray = field(repr=False)

    @property
    def nf(self) -> int:
        """Number of band bins (length of the noise and coefficient vectors)."""
        return int(self.n.size)

    @property
    def amplitude(self) -> np.ndarray:
        """Cosine amplitude of each bin, ``sqrt(2 * bin_variance)``, m; shape (nf,)."""
        return np.sqrt(2.0 * self.bin_variance)

    @property
    def period(self) -> float:
        """Period of the synthesised signal, ``n_fft * dx``, m."""
        return self.n_fft * self.dx

    @property
    def x(self) -> np.ndarray:
        """Sample positions ``i * dx``, m; shape (nx,)."""
        return np.arange(self.nx) * self.dx


def fft_grid(psd: RoadPSD, length: float, dx: float) -> FFTGrid:
    """FFT frequency grid for a profile of ``length`` (m) sampled at ``dx`` (m).

    Padding rule: the period ``T = n_fft * dx`` satisfies
    ``T >= length + K / n_min`` with ``K = FFT_PAD_CYCLES = 8``, and ``n_fft``
    is the next fast (5-smooth) FFT size. Reasons:

    * resolution: ``dn = 1/T <= n_min / K``, so the lowest octave
      ``[n_min, 2 n_min]`` (half the variance of a ``w = 2`` road) is split
      into at least 8 bins and the ensemble PSD follows ``Gd`` there;
    * no wrap-around: the synthesised signal is ``T``-periodic; the cyclic
      distance between the profile's two ends is at least ``K / n_min``, where
      the correlation of a band-limited ``w = 2`` ISO spectrum is below 1e-3
      (0.08 % for the default band), so the profile's ends are independent.

    Bin ``k`` of the real FFT is centred at ``k dn`` and covers
    ``[(k - 1/2) dn, (k + 1/2) dn]``; its variance is the exact integral of
    ``Gd`` over the part inside the band. The bins reach the Nyquist frequency
    ``1/(2 dx) >= n_max`` (required), so the bin variances sum to
    ``psd.variance()``. Only the contiguous run of bins with non-zero variance
    is kept (``k0 .. k0 + nf - 1``).

    Parameters
    ----------
    psd : RoadPSD
        Band-limited spectrum.
    length : float
        Profile length, m (``nx = round(length/dx) + 1`` samples).
    dx : float
        Sample spacing, m; must be ``<= 1/(2 n_max)``.

    Returns
    -------
    FFTGrid
    """
    length, dx, nx = check_sampling(psd, length, dx)
    period_min = (nx - 1) * dx + FFT_PAD_CYCLES / psd.n_min
    n_fft = int(scipy.fft.next_fast_len(max(nx, math.ceil(period_min / dx - 1e-9)), real=True))
    dn = 1.0 / (n_fft * dx)
    n_half = n_fft // 2
    k_lo = max(math.floor(psd.n_min / dn + 0.5), 1)
    k_hi = min(math.ceil(psd.n_max / dn + 0.5), n_half + 1)  # exclusive
    k = np.arange(k_lo, k_hi)
    edges = (np.arange(k_lo, k_hi + 1) - 0.5) * dn
    var = bin_variances(psd, edges)
    nz = np.flatnonzero(var > 0)
    first, last = (int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0)
    return FFTGrid(n_fft=n_fft, nx=nx, dx=dx, dn=dn, k0=k_lo + first, n=k[first:last] * dn,
                   bin_variance=var[first:last])


def spectral_noise(rng: np.random.Generator, nf: int,
                   amplitudes: str = "deterministic") -> np.ndarray:
    """Complex spectral noise ``xi`` with uniform phase and ``E|xi|^2 = 1``.

    Draw order (a contract: :func:`profile` and the multi-track generators
    rely on it to reproduce each other bit for bit):

    * ``"deterministic"``: exactly one call ``u = rng.random(nf)``;
      ``xi = exp(2j*pi*u)`` (``|xi| = 1``);
    * ``"rayleigh"``: exactly one call ``g = rng.standard_normal(2*nf)``;
      ``xi = (g[:nf] + 1j*g[nf:]) / sqrt(2)`` (complex Gaussian: Rayleigh
      modulus, uniform phase, ``E|xi|^2 = 1``).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness (its stream advances).
    nf : int
        Number of values (``FFTGrid.nf`` or the number of harmonics).
    amplitudes : {"deterministic", "rayleigh"}
        Amplitude model.

    Returns
    -------
    ndarray of complex, shape (nf,)
    """
    check_in("amplitudes", amplitudes, AMPLITUDES)
    if amplitudes == "deterministic":
        u = rng.random(nf)
        u *= 2.0 * np.pi
        return np.cos(u) + 1j * np.sin(u)
    g = rng.standard_normal(2 * nf)
    g *= 1.0 / math.sqrt(2.0)
    return g[:nf] + 1j * g[nf:]


def fft_synthesize(grid: FFTGrid, coefficients: np.ndarray) -> np.ndarray:
    """Synthesise ``z(x_i) = sum_k Re(c_k exp(2j pi n_k x_i))`` by one inverse real FFT.

    Parameters
    ----------
    grid : FFTGrid
        Grid from :func:`fft_grid`.
    coefficients : array_like of complex, shape (..., nf)
        Complex cosine amplitudes ``c_k`` (m) of the band bins; for one profile
        ``c = grid.amplitude * spectral_noise(rng, grid.nf, amplitudes)``. A
        coefficient at the Nyquist bin contributes ``Re(c) cos(pi i)`` (its
        ensemble variance is still ``E|c|^2 / 2`` for a uniform phase).

    Returns
    -------
    ndarray, shape (..., nx)
        Heights at ``x = i * dx``, m: the first ``nx`` samples of the period
        (irfft over the last axis, truncated). Each leading index is
        transformed independently with the same arithmetic as a 1-D call.
    """
    c = np.asarray(coefficients)
    if c.shape[-1:] != (grid.nf,):
        raise ValueError(
            f"coefficients must have shape (..., {grid.nf}) (grid.nf); got {c.shape}"
        )
    spec = np.zeros((*c.shape[:-1], grid.n_fft // 2 + 1), dtype=complex)
    # irfft with norm="forward": z = X_0 + 2 sum Re(X_k e^{..}) (+ X_Nyq (-1)^i)
    spec[..., grid.k0:grid.k0 + grid.nf] = c
    spec[..., grid.k0:grid.k0 + grid.nf] *= 0.5
    if grid.n_fft % 2 == 0 and grid.k0 + grid.nf == grid.n_fft // 2 + 1:
        spec[..., -1] *= 2.0
    if spec.ndim == 1:
        return scipy.fft.irfft(spec, n=grid.n_fft, norm="forward")[:grid.nx].copy()
    out = np.empty((*c.shape[:-1], grid.nx))
    for idx in np.ndindex(*c.shape[:-1]):  # row by row: bit-identical to the 1-D call
        out[idx] = scipy.fft.irfft(spec[idx], n=grid.n_fft, norm="forward")[:grid.nx]
    return out
