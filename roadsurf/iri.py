"""International Roughness Index (IRI, ASTM E1926), HRI, MRI and IRI <-> spectrum.

The IRI is the mean rectified suspension slope of the Golden Car (a quarter
car normalised by the sprung mass, ``k1 = 653 s^-2``, ``k2 = 63.3 s^-2``,
``c = 6 s^-1``, ``mu = 0.15``, at 80 km/h), in m/km, computed as ASTM E1926
prescribes: the 0.25 m moving-average pre-filter, the 11 m initialisation and
the exact state-transition recursion (a compiled numba loop, ``cache=True``).
Per segment the car runs on continuously and each step belongs to the segment
holding the centre of its slope base.

Inputs: anything with ``x`` (nx,) and ``z`` (nx,) or (n_tracks, nx) (a
:class:`~roadsurf.profiles.Profile` or :class:`~roadsurf.tracks.Tracks`, by duck
typing: this module imports only :mod:`roadsurf.checks`), an array ``z`` with
``dx``, or an array with ``x=``; an ``x`` that is not uniform by the rule of
:func:`roadsurf.checks.uniform_step` is resampled linearly onto a uniform grid.

For a Gaussian profile with PSD ``Gd(n)`` the relative slope is Gaussian with
PSD ``|Hr|^2 Gd`` (:func:`slope_gain`), so ``E[IRI] = 1000 sqrt(2/pi) sigma_r``
(:func:`expected_iri`), and the rectified process's covariance gives the
spread of a segment's IRI (:func:`iri_std`). See docs/iri.md (the algorithm
step by step, the approximations, the ISO class <-> IRI table).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import scipy.linalg

from .checks import check_finite_array, check_increasing, check_positive, uniform_step

__all__ = [
    "BASE_LENGTH",
    "GOLDEN_CAR",
    "LEAD_IN",
    "SPEED",
    "ExpectedIRI",
    "SegmentIRI",
    "expected_hri",
    "expected_iri",
    "expected_iri_of",
    "gd_scale_for_iri",
    "hri",
    "iri",
    "iri_std",
    "mri",
    "quarter_car_matrices",
    "rectified_slope",
    "slope_gain",
]

#: Golden Car parameters (per unit sprung mass): k1, k2 in s^-2, c in s^-1, mu = mu/ms.
GOLDEN_CAR = {"k1": 653.0, "k2": 63.3, "c": 6.0, "mu": 0.15}
#: Simulation speed, m/s (80 km/h).
SPEED = 80.0 / 3.6
#: Base length of the moving-average pre-filter, m.
BASE_LENGTH = 0.25
#: Length over which the initial slope is taken, m.
LEAD_IN = 11.0


# ----------------------------------------------------------------------------
# The quarter car
# ----------------------------------------------------------------------------

def _system() -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``A`` (4, 4) in 1/s and ``B`` (4,) of the Golden Car, slope form."""
    k1, k2, c, mu = (GOLDEN_CAR[k] for k in ("k1", "k2", "c", "mu"))
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-k2, -c, k2, c],
                  [0.0, 0.0, 0.0, 1.0],
                  [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu]])
    b = np.array([0.0, 0.0, 0.0, k1 / mu])
    return a, b


def quarter_car_matrices(dx: float, speed: float = SPEED) -> tuple[np.ndarray, np.ndarray]:
    """State-transition matrices of the Golden Car for one step of ``dx``.

    Parameters
    ----------
    dx : float
        Step, m (``dt = dx / speed``).
    speed : float, default 80/3.6
        Speed, m/s.

    Returns
    -------
    ST : ndarray, shape (4, 4)
        ``expm(A dt)``.
    PR : ndarray, shape (4,)
        ``A^{-1} (ST - I) B``: the response to a slope held constant over the step.
    """
    dx = check_positive("dx", dx)
    dt = dx / check_positive("speed", speed)
    a, b = _system()
    st = scipy.linalg.expm(a * dt)
    pr = np.linalg.solve(a, (st - np.eye(4)) @ b)
    return st, pr


@numba.njit(cache=True, nogil=True)
def _relative_slope_kernel(st: np.ndarray, pr: np.ndarray, s0: np.ndarray,
                           u: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out[j] = s_{j+1}[0] - s_{j+1}[2]`` with ``s_{j+1} = ST s_j + PR u_j``."""
    x0, x1, x2, x3 = s0[0], s0[1], s0[2], s0[3]
    for j in range(u.size):
        uj = u[j]
        y0 = st[0, 0] * x0 + st[0, 1] * x1 + st[0, 2] * x2 + st[0, 3] * x3 + pr[0] * uj
        y1 = st[1, 0] * x0 + st[1, 1] * x1 + st[1, 2] * x2 + st[1, 3] * x3 + pr[1] * uj
        y2 = st[2, 0] * x0 + st[2, 1] * x1 + st[2, 2] * x2 + st[2, 3] * x3 + pr[2] * uj
        y3 = st[3, 0] * x0 + st[3, 1] * x1 + st[3, 2] * x2 + st[3, 3] * x3 + pr[3] * uj
        x0, x1, x2, x3 = y0, y1, y2, y3
        out[j] = x0 - x2


def _base_samples(dx: float) -> int:
    """Samples of the moving average: ``nint(0.25/dx)``, 1 when ``dx >= 0.25 m``.

    ``nint`` rounds halves up, as Fortran's NINT in the standard's program
    (``dx = 0.1`` m gives 3 samples; Python's ``round`` would give 2).
    """
    if dx >= BASE_LENGTH:
        return 1
    return max(1, _nint(BASE_LENGTH / dx))


def _nint(v: float) -> int:
    """Nearest integer, halves away from zero (Fortran NINT) for v >= 0."""
    return math.floor(v + 0.5 + 1e-9)


# ----------------------------------------------------------------------------
# Input handling
# ----------------------------------------------------------------------------

def _as_road(road: Any, dx: float | None, x: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """``(x (nx,), z (n_rows, nx), dx)`` on a uniform grid (resampled if needed)."""
    if hasattr(road, "z") and hasattr(road, "x"):
        if x is not None:
            raise ValueError("x must not be given with a Profile/Tracks (it has its own x)")
        x, z = road.x, road.z
    else:
        z = road
    z = check_finite_array("profile", z)
    if z.ndim not in (1, 2) or z.shape[-1] < 2:
        raise ValueError(f"profile must have shape (nx,) or (n_tracks, nx) with nx >= 2; "
                         f"got {z.shape}")
    z2 = z.reshape(-1, z.shape[-1])
    if x is None:
        if dx is None:
            raise ValueError("dx (sample interval, m) is required for an array profile "
                             "without x")
        dx = check_positive("dx", dx)
        return np.arange(z2.shape[1]) * dx, z2, dx
    x = check_finite_array("x", x, ndim=1)
    if x.size != z2.shape[1]:
        raise ValueError(f"x must have one value per sample ({z2.shape[1]}); got {x.size}")
    check_increasing("x", x, unit="m")
    step = (x[-1] - x[0]) / (x.size - 1)
    if uniform_step(x) is not None and (dx is None or abs(dx - step) <= 1e-9 * step):
        return x, z2, float(step)
    dx = step if dx is None else check_positive("dx", dx)
    xu = x[0] + np.arange(math.floor((x[-1] - x[0]) / dx * (1 + 1e-12)) + 1) * dx
    zu = np.vstack([np.interp(xu, x, row) for row in z2])
    return xu, zu, float(dx)


def rectified_slope(road: Any, dx: float | None = None, *,
                    x: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The Golden Car's relative slope ``r_j`` at every step (the IRI integrand).

    Parameters
    ----------
    road : Profile, Tracks or array_like, shape (nx,) or (n_tracks, nx)
        Elevations, m.
    dx : float, optional
        Sample interval, m (required for arrays without ``x``; for non-uniform
        ``x`` the resampling step, default the mean step).
    x : array_like, shape (nx,), optional
        Abscissa of an array profile, m.

    Returns
    -------
    centre : ndarray, shape (nx - k,)
        Centre of each step's slope base, ``x[j] + k dx / 2``, m.
    r : ndarray, shape (n_rows, nx - k)
        Relative slope (dimensionless, m/m); ``IRI = 1000 mean |r|``.

    Raises
    ------
    ValueError
        Non-finite elevations; a profile shorter than the 11 m lead-in;
        missing or non-positive ``dx``.
    """
    xs, z, dx = _as_road(road, dx, x)
    span = xs[-1] - xs[0]
    if span < LEAD_IN * (1 - 1e-9):
        raise ValueError(f"profile must be at least {LEAD_IN:g} m long (the IRI lead-in "
                         f"used to initialise the quarter car); got {span:.6g} m")
    k = _base_samples(dx)
    i11 = min(_nint(LEAD_IN / dx), xs.size - 1)
    st, pr = quarter_car_matrices(dx)
    n_out = xs.size - k
    r = np.empty((z.shape[0], n_out))
    for row, out in zip(z, r):
        s0 = (row[i11] - row[0]) / (xs[i11] - xs[0])
        u = np.ascontiguousarray((row[k:] - row[:-k]) / (k * dx))
        _relative_slope_kernel(st, pr, np.array([s0, 0.0, s0, 0.0]), u, out)
    return xs[:n_out] + 0.5 * k * dx, r


# ----------------------------------------------------------------------------
# Indices
# ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SegmentIRI:
    """IRI per segment (``rs.iri(..., segment=L)``).

    Segments of length ``L`` start at the first sample; the last one may be
    shorter (its ``end`` is the end of the profile).

    Attributes
    ----------
    start, end : ndarray, shape (m,)
        Segment limits, m.
    iri : ndarray, shape (m,) or (n_tracks, m)
        IRI of each segment, m/km (one row per track for Tracks).
    """

    start: np.ndarray
    end: np.ndarray
    iri: np.ndarray

    def __len__(self) -> int:
        return int(self.start.size)

    def rows(self) -> list[tuple[float, ...]]:
        """``(start, end, iri...)`` per segment (one IRI per track)."""
        vals = np.atleast_2d(self.iri)
        return [(float(a), float(b), *map(float, vals[:, i]))
                for i, (a, b) in enumerate(zip(self.start, self.end))]


def _reduce(centre: np.ndarray, r: np.ndarray, x_end: float, x0: float,
            segment: float | None, squeeze: bool) -> Any:
    a = np.abs(r)
    if segment is None:
        out = 1000.0 * a.mean(axis=1)
        return float(out[0]) if squeeze else out
    segment = check_positive("segment", segment)
    n_seg = max(1, math.ceil((x_end - x0) / segment - 1e-9))
    idx = np.minimum(((centre - x0) // segment).astype(int), n_seg - 1)
    counts = np.bincount(idx, minlength=n_seg)
    keep = counts > 0
    sums = np.vstack([np.bincount(idx, weights=row, minlength=n_seg) for row in a])
    vals = 1000.0 * sums[:, keep] / counts[keep]
    start = x0 + segment * np.flatnonzero(keep)
    end = np.minimum(start + segment, x_end)
    return SegmentIRI(start=start, end=end, iri=vals[0] if squeeze else vals)


def iri(road: Any, dx: float | None = None, segment: float | None = None, *,
        x: Any = None) -> Any:
    """International Roughness Index (ASTM E1926), m/km.

    Parameters
    ----------
    road : Profile, Tracks or array_like, shape (nx,) or (n_tracks, nx)
        Longitudinal profile(s), elevations in m (anything with ``x`` and
        ``z`` attributes, or an array).
    dx : float, optional
        Sample interval, m: required for arrays without ``x``. With a
        non-uniform ``x``, the step of the uniform grid the profile is
        linearly resampled onto (default: the mean step).
    segment : float, optional
        Report the IRI per segment of this length, m (e.g. 100.0).
    x : array_like, shape (nx,), optional
        Abscissa of an array profile, m (uniform or not).

    Returns
    -------
    float, ndarray of shape (n_tracks,), or SegmentIRI
        Whole-profile IRI (one value per track for Tracks / 2-D arrays), or
        the per-segment IRI when ``segment`` is given.

    Raises
    ------
    ValueError
        Non-finite elevations; a profile shorter than the 11 m lead-in;
        ``segment`` or ``dx`` not positive.

    Examples
    --------
    >>> import numpy as np, roadsurf as rs
    >>> z = 0.002 * np.sin(2 * np.pi * np.arange(4001) * 0.05 / 5.0)
    >>> round(rs.iri(z, dx=0.05), 2)      # a 5 m sinusoid of 2 mm amplitude
    1.86
    """
    if segment is not None:
        segment = check_positive("segment", segment)
    xs, z, dxu = _as_road(road, dx, x)
    centre, r = rectified_slope(z, dxu)
    squeeze = np.ndim(road.z if hasattr(road, "z") else road) == 1
    return _reduce(centre + xs[0], r, float(xs[-1]), float(xs[0]), segment, squeeze)


def _pair(tracks: Any, pair: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    if not (hasattr(tracks, "z") and hasattr(tracks, "x")) or np.ndim(tracks.z) != 2:
        raise ValueError("tracks must be a roadsurf Tracks (x, y, z[n_tracks, nx]) with at "
                         "least 2 tracks")
    i, j = (int(p) for p in pair)
    n = tracks.z.shape[0]
    if not (0 <= i < n and 0 <= j < n and i != j):
        raise ValueError(f"pair must be two distinct track indices in 0..{n - 1}; got {pair}")
    return np.asarray(tracks.x), np.asarray(tracks.z)[[i, j]]


def hri(tracks: Any, segment: float | None = None, *, pair: tuple[int, int] = (0, 1)) -> Any:
    """Half-car Roughness Index: the IRI of the average of two tracks, m/km.

    Parameters
    ----------
    tracks : Tracks
        Wheel-track profiles (``x`` (nx,), ``z`` (n_tracks, nx)).
    segment : float, optional
        Per-segment report, m (see :func:`iri`).
    pair : (int, int), default (0, 1)
        The left and right track indices.

    Returns
    -------
    float or SegmentIRI
    """
    x, z = _pair(tracks, pair)
    return iri(0.5 * (z[0] + z[1]), segment=segment, x=x)


def mri(tracks: Any, segment: float | None = None, *, pair: tuple[int, int] = (0, 1)) -> Any:
    """Mean Roughness Index: the mean of the IRI of two tracks, m/km.

    Parameters and returns as :func:`hri`.
    """
    x, z = _pair(tracks, pair)
    res = iri(z, segment=segment, x=x)
    if segment is None:
        return float(np.mean(res))
    return SegmentIRI(start=res.start, end=res.end, iri=res.iri.mean(axis=0))


# ----------------------------------------------------------------------------
# IRI <-> spectrum
# ----------------------------------------------------------------------------

def _h_relative(n: np.ndarray, speed: float = SPEED) -> np.ndarray:
    """Continuous ``(zs - zu)/zr`` of the Golden Car at spatial frequency ``n`` (cycles/m)."""
    k1, k2, c, mu = (GOLDEN_CAR[k] for k in ("k1", "k2", "c", "mu"))
    s = 2j * np.pi * n * speed
    p = c * s + k2
    return -k1 * s**2 / ((s**2 + p) * (mu * s**2 + k1) + p * s**2)


def slope_gain(n: Any, dx: float | None = None) -> np.ndarray:
    """``|Hr(n)|^2``: PSD of the IRI integrand ``r`` per unit profile PSD.

    Parameters
    ----------
    n : array_like
        Spatial frequency, cycles/m (> 0).
    dx : float, optional
        Sample interval of the algorithm, m. None: the continuous limit
        ``dx -> 0`` with the 250 mm moving average (the "true IRI"):
        ``(2 pi n sinc(n B))^2 |H(2 pi n V)|^2``. A value: the exact gain of
        the discrete algorithm (difference over ``k`` samples, state-transition
        recursion), ``|D(n)|^2 |C (e^{i theta} I - ST)^{-1} PR|^2`` with
        ``theta = 2 pi n dx`` and ``|D| = 2 |sin(pi n k dx)| / (k dx)``, valid
        up to ``n = 1/(2 dx)``.

    Returns
    -------
    ndarray
        Dimensionless gain (1/m^2 times m^2), same shape as ``n``.
    """
    n = np.abs(np.asarray(n, dtype=float))
    if dx is None:
        return (2 * np.pi * n * np.sinc(n * BASE_LENGTH)) ** 2 * np.abs(_h_relative(n)) ** 2
    dx = check_positive("dx", dx)
    k = _base_samples(dx)
    st, pr = quarter_car_matrices(dx)
    e = np.exp(2j * np.pi * n.ravel() * dx)
    m = e[:, None, None] * np.eye(4) - st
    sol = np.linalg.solve(m, np.broadcast_to(pr.astype(complex), (e.size, 4))[..., None])
    h = (sol[:, 0, 0] - sol[:, 2, 0]) * e
    d = 2 * np.sin(np.pi * n.ravel() * k * dx) / (k * dx)
    return (np.abs(h) ** 2 * d**2).reshape(n.shape)


def _band(spectrum: Any, dx: float | None) -> tuple[float, float]:
    lo, hi = (float(v) for v in getattr(spectrum, "band", (0.0, math.inf)))
    lo = max(lo, 1e-4)
    hi = min(hi, 1e2 if dx is None else 0.5 / dx)
    if not lo < hi:
        raise ValueError(f"spectrum band [{lo:g}, {hi:g}] cycles/m is empty for IRI"
                         + ("" if dx is None else f" at dx = {dx:g} m (n <= 1/(2 dx))"))
    return lo, hi


def _log_grid(lo: float, hi: float, size: int = 8001) -> np.ndarray:
    return np.exp(np.linspace(math.log(lo), math.log(hi), size))


def _slope_variance(gd: Callable[[np.ndarray], np.ndarray], lo: float, hi: float,
                    dx: float | None) -> float:
    """``integral |Hr|^2 Gd dn`` over ``[lo, hi]`` (Simpson in log n), dimensionless."""
    from scipy.integrate import simpson

    n = _log_grid(lo, hi)
    f = slope_gain(n, dx) * np.asarray(gd(n), dtype=float) * n
    return float(simpson(f, x=np.log(n)))


def expected_iri(spectrum: Any, dx: float | None = None, *,
                 coherence: Callable[[np.ndarray], np.ndarray] | None = None) -> float:
    """Ensemble-mean IRI of Gaussian profiles with one-sided PSD ``Gd(n)``, m/km.

    ``E[IRI] = 1000 sqrt(2/pi) sqrt(integral |Hr(n)|^2 Gd(n) dn)`` (see
    :func:`slope_gain`); exact for stationary Gaussian profiles, up to the
    start-up transient of a finite profile (the 11 m initialisation makes it
    small).

    Parameters
    ----------
    spectrum : callable
        ``Gd(n)`` in m^3 (a :class:`~roadsurf.psd.RoadPSD`); its ``band``
        attribute, if any, limits the integral (else ``[1e-4, 100]`` cycles/m).
    dx : float, optional
        Sample interval of the algorithm, m (None: continuous limit).
    coherence : callable, optional
        ``gamma(n)`` between two tracks: returns the expected HRI, the IRI of
        their average, whose PSD is ``Gd (1 + gamma) / 2`` (see :func:`expected_hri`).

    Returns
    -------
    float
    """
    lo, hi = _band(spectrum, dx)
    gd = spectrum if coherence is None else (
        lambda n: np.asarray(spectrum(n)) * 0.5 * (1.0 + np.asarray(coherence(n), float)))
    return 1000.0 * math.sqrt(2.0 / math.pi * _slope_variance(gd, lo, hi, dx))


def expected_hri(spectrum: Any, b: float, coherence: Any, dx: float | None = None) -> float:
    """Ensemble-mean HRI of two tracks at separation ``b`` with coherence ``gamma(n, b)``.

    Parameters
    ----------
    spectrum : callable
        ``Gd(n)`` of each track, m^3.
    b : float
        Track separation, m.
    coherence : callable or {"identical", "independent"}
        ``gamma(n, b)`` (not squared), e.g. ``functools.partial(rs.coherence, psd)``.
    dx : float, optional
        Sample interval, m (None: continuous limit).

    Returns
    -------
    float
        m/km. Identical tracks give :func:`expected_iri`; independent tracks
        ``expected_iri / sqrt(2)``.
    """
    b = check_positive("b", b, allow_zero=True)
    if coherence == "identical":
        return expected_iri(spectrum, dx)
    if coherence == "independent":
        return expected_iri(spectrum, dx, coherence=lambda n: np.zeros_like(n))
    if not callable(coherence):
        raise ValueError("coherence must be a callable gamma(n, b), 'identical' or "
                         f"'independent'; got {coherence!r}")
    return expected_iri(spectrum, dx, coherence=lambda n: coherence(n, b))


def _rectified_g(rho: np.ndarray) -> np.ndarray:
    """``rho asin(rho) + sqrt(1 - rho^2) - 1``: Cov(|X|,|Y|) / (sigma^2 2/pi)."""
    rho = np.clip(rho, -1.0, 1.0)
    return rho * np.arcsin(rho) + np.sqrt(1.0 - rho**2) - 1.0


def iri_std(spectrum: Any, length: float, dx: float | None = None) -> float:
    """Standard deviation of the IRI of one segment of ``length`` m across realisations.

    ``Var[IRI_L] = 1e6 sigma_r^2 (2/pi) / N sum_{|m|<N} (1 - |m|/N) g(rho_m)``,
    ``g(rho) = rho asin(rho) + sqrt(1 - rho^2) - 1``, over the ``N = L / h``
    steps of the segment (``h = dx``, or 0.05 m in the continuous limit), with
    ``rho_m`` the correlation of ``r`` at lag ``m h`` (inverse Fourier
    transform of ``|Hr|^2 Gd``). Exact for Gaussian profiles, approximate in
    that it ignores the start-up transient and assumes the car runs in
    steady state into the segment; profiles generated with deterministic
    amplitudes (random phases only) vary less than Gaussian ones.

    Parameters
    ----------
    spectrum : callable
        ``Gd(n)``, m^3 (with an optional ``band``).
    length : float
        Segment length, m.
    dx : float, optional
        Sample interval, m.

    Returns
    -------
    float
        m/km.
    """
    length = check_positive("length", length)
    h = 0.05 if dx is None else check_positive("dx", dx)
    lo, hi = _band(spectrum, dx)
    hi = min(hi, 0.5 / h)
    var = _slope_variance(spectrum, lo, hi, dx)
    n_steps = max(1, round(length / h))
    m_fft = 1 << max(12, math.ceil(math.log2(max(4 * n_steps, 8.0 / (lo * h)))))
    dn = 1.0 / (m_fft * h)
    nk = np.arange(m_fft // 2 + 1) * dn
    g = np.zeros_like(nk)
    inside = (nk >= lo) & (nk <= hi)
    g[inside] = slope_gain(nk[inside], dx) * np.asarray(spectrum(nk[inside]), float)
    cov = np.fft.irfft(g, n=m_fft)[:n_steps]  # proportional to R(m h); R(0) -> rho(0) = 1
    rho = cov / cov[0]
    lags = np.arange(n_steps)
    w = np.where(lags == 0, 1.0, 2.0) * (1.0 - lags / n_steps)
    v = var * (2.0 / math.pi) * float(np.sum(w * _rectified_g(rho))) / n_steps
    return 1000.0 * math.sqrt(max(v, 0.0))


class ExpectedIRI(float):
    """The ensemble-mean IRI (a float, m/km) carrying the spread of one segment.

    Attributes
    ----------
    std : float or None
        Standard deviation across realisations of the IRI of one segment of
        ``length`` (see :func:`iri_std`), m/km; None without a length.
    length : float or None
        Segment length, m.
    """

    std: float | None
    length: float | None

    def __new__(cls, mean: float, std: float | None = None,
                length: float | None = None) -> ExpectedIRI:
        obj = super().__new__(cls, mean)
        obj.std = std
        obj.length = length
        return obj

    def __repr__(self) -> str:
        if self.std is None:
            return f"ExpectedIRI({float(self)!r})"
        return f"ExpectedIRI({float(self)!r}, std={self.std!r}, length={self.length!r})"


def expected_iri_of(spectrum: Any, length: float | None = None,
                    dx: float | None = None) -> ExpectedIRI:
    """:func:`expected_iri` and, for a ``length``, :func:`iri_std` in one :class:`ExpectedIRI`."""
    mean = expected_iri(spectrum, dx)
    if length is None:
        return ExpectedIRI(mean)
    length = check_positive("length", length)
    return ExpectedIRI(mean, iri_std(spectrum, length, dx), length)


def gd_scale_for_iri(spectrum: Any, target: float, dx: float | None = None) -> float:
    """Factor by which to multiply ``Gd(n)`` so that its expected IRI is ``target``.

    The expected IRI scales with ``sqrt(Gd)``: the factor is
    ``(target / expected_iri(spectrum, dx))**2``.

    Raises
    ------
    ValueError
        ``target`` (the IRI, m/km) not positive and finite.
    """
    target = check_positive("iri", target)
    return (target / expected_iri(spectrum, dx)) ** 2
