"""Isotropic 2D spectrum of a road whose every straight line has a given 1D PSD.

For a homogeneous isotropic surface with two-sided 2D spectrum ``S2r(|k|)``
(m^4, wavenumbers in cycles/m) every straight line has the one-sided PSD
``Gd(n) = 2 * integral S2r(sqrt(n^2 + m^2)) dm`` (``Gd / 2`` is the Abel
transform of ``S2r``); the inverse Abel transform gives ``S2r`` from ``Gd``.

ISO 8608's ``[n_min, n_max]`` is the band where profiles are REPORTED, not a
property of the pavement: the 2D spectrum is built from ``Gd`` continued past
``n_max`` with its own last slope to ``n_outer`` (default
``DEFAULT_OUTER_FACTOR * n_max = 8 n_max``), zero above, and ``S2r = 0`` below
``n_min``. Every line then has exactly ``Gd`` on the reporting band, plus a
leakage below ``n_min`` (:attr:`IsotropicSpectrum.leakage_variance`).
Generated surfaces (:mod:`roadsurf.surface`) and wheel tracks
(:mod:`roadsurf.tracks`) are band-limited along x only (``|k1| <= n_max``).

Piecewise power laws use closed forms per segment (incomplete beta
functions); spectra with more than :data:`CLOSED_FORM_PIECES` pieces use
Gauss-Legendre panels in ``t = acosh(n / k)`` split at the kinks
(:data:`KINK_SPLIT`). See docs/coherence.md (section 1: derivation, the outer
band's choice, the jumps at the band edges, closed forms and their accuracy).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import integrate, special

from .checks import check_increasing
from .psd import RoadPSD

__all__ = ["CLOSED_FORM_PIECES", "DEFAULT_OUTER_FACTOR", "KINK_SPLIT", "IsotropicSpectrum",
           "check_edges", "isotropic_spectrum", "outer_band", "surface_spectrum"]

#: Default outer wavenumber of the 2D spectrum, in units of ``n_max`` (module docstring).
DEFAULT_OUTER_FACTOR = 8.0

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)

#: Above this many power-law pieces the integrals over ``Gd_ext`` are done by quadrature
#: in ``t = acosh(n / k)`` instead of one closed form per piece (module docstring).
CLOSED_FORM_PIECES = 16
#: Slope changes ``|w[i+1] - w[i]|`` at least this large end a quadrature panel; smaller
#: ones (the tabulation of a smooth ``_shape``, a finely tabulated spectrum) lie inside.
KINK_SPLIT = 0.02
_PANEL_T = 0.25                 # widest panel in t (the integrands vary like exp(-w t))
_QX, _QW = np.polynomial.legendre.leggauss(12)
_CHUNK = 2048                  # radii per vectorised quadrature batch


def _u_int(q: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """``integral_{u1}^{u2} u^-q / sqrt(u^2 - 1) du`` for ``1 <= u1 <= u2 <= inf``.

    Broadcasts. Uses the incomplete beta function for ``q > 0`` and
    Gauss-Legendre in ``s = acosh(u)`` for ``q <= 0`` (then ``u2`` must be finite).
    """
    q, u1, u2 = np.broadcast_arrays(np.asarray(q, float), np.asarray(u1, float),
                                    np.asarray(u2, float))
    out = np.zeros(q.shape)
    pos = q > 0
    if np.any(pos):
        a = 0.5 * q[pos]
        t_hi = 1.0 / u1[pos] ** 2  # u1 -> t_hi (u and t run in opposite directions)
        with np.errstate(divide="ignore"):
            t_lo = np.where(np.isinf(u2[pos]), 0.0, 1.0 / u2[pos] ** 2)
        b = special.beta(a, 0.5)
        # betaincc near t = 1 (where the singular sqrt(1-t) lives) keeps relative accuracy
        upper = t_lo >= 0.5
        d = np.where(upper,
                     special.betaincc(a, 0.5, t_lo) - special.betaincc(a, 0.5, t_hi),
                     special.betainc(a, 0.5, t_hi) - special.betainc(a, 0.5, t_lo))
        out[pos] = 0.5 * b * d
    neg = ~pos
    if np.any(neg):
        if np.any(np.isinf(u2[neg])):
            raise ValueError("a segment rising faster than n^1 cannot extend to n_max = inf")
        s1 = np.arccosh(u1[neg])[..., None]
        s2 = np.arccosh(u2[neg])[..., None]
        s = 0.5 * (s2 + s1) + 0.5 * (s2 - s1) * _GL_X
        f = np.cosh(s) ** (-q[neg][..., None])
        out[neg] = 0.5 * (s2[..., 0] - s1[..., 0]) * (f @ _GL_W)
    return out


def _segments(psd: RoadPSD) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Piecewise power law ``Gd = c n^-w`` on ``[a, b]`` covering the band.

    From the spectrum's public contract, :meth:`~roadsurf.psd.RoadPSD.piecewise`:
    its exact ``segments()`` or the cached tabulation of a generic ``_shape``.
    """
    pw = psd.piecewise()
    return pw.knots[:-1], pw.knots[1:], pw.c, pw.w


@dataclass(frozen=True, eq=False)
class IsotropicSpectrum:
    """Isotropic two-sided 2D spectrum ``S2r(|k|)`` (m^4) of a road spectrum.

    Build it with :func:`isotropic_spectrum`. Calling it, ``S2r(kappa)``,
    returns the spectral density at ``kappa = |k|`` (cycles/m), zero for
    ``kappa < n_min`` and ``kappa >= n_outer`` (see the module docstring for the
    band-limit treatment and the integrable singularity at ``n_outer``).

    Attributes
    ----------
    psd : RoadPSD
        The 1D spectrum every straight line reproduces on its band.
    n_min, n_max : float
        Reporting band of ``psd``, cycles/m.
    edge : float
        ``Gd_ext(n_outer-)`` (m^3), the weight of the edge singularity
        ``edge / (2 pi sqrt(n_outer^2 - k^2))``; 0 when ``n_outer = inf``.
    n_outer : float
        Outer wavenumber of the 2D spectrum, cycles/m (``>= n_max``).
    """

    psd: RoadPSD
    n_min: float
    n_max: float
    edge: float
    _a: np.ndarray = field(repr=False)
    _b: np.ndarray = field(repr=False)
    _c: np.ndarray = field(repr=False)
    _w: np.ndarray = field(repr=False)
    n_outer: float = math.nan

    def __post_init__(self) -> None:
        if math.isnan(self.n_outer):
            object.__setattr__(self, "n_outer", float(self.n_max))

    def gd_ext(self, n: Any) -> np.ndarray:
        """The continued line spectrum ``Gd_ext(n)``, m^3 (one-sided, ``|n|`` used).

        ``Gd`` on ``[n_min, n_max]``, the last power-law piece continued on
        ``(n_max, n_outer)``, 0 outside ``[n_min, n_outer]`` (no leakage term:
        see :meth:`line_psd`).
        """
        na = np.abs(np.asarray(n, dtype=float))
        out = np.array(self.psd(na), dtype=float)
        above = (na > self.n_max) & (na < self.n_outer)
        if np.any(above):
            out[above] = self._c[-1] * na[above] ** (-self._w[-1])
        return out

    @property
    def slopes(self) -> np.ndarray:
        """Exponents ``w`` of the power-law pieces of ``Gd_ext``, shape (k,) (read-only)."""
        return self._w

    def kink_rings(self, min_jump: float = KINK_SPLIT) -> np.ndarray:
        """Radii (cycles/m) where ``S2r`` has a cusp: knots of ``Gd_ext`` where the slope
        changes by at least ``min_jump``; increasing, shape (m,).

        The knots of a tabulated smooth ``_shape`` (slope steps ~1e-3) are not
        kinks of the spectrum and stay below the default :data:`KINK_SPLIT`;
        ``min_jump=0`` gives every interior knot.
        """
        return self._a[1:][np.abs(np.diff(self._w)) >= min_jump]

    # ------------------------------------------------------------------ density
    def __call__(self, kappa: Any) -> np.ndarray:
        """``S2r(kappa)``, m^4 (two-sided over the plane).

        Parameters
        ----------
        kappa : array_like
            Radial wavenumber ``|k|``, cycles/m (any shape, ``>= 0``).

        Returns
        -------
        ndarray, same shape as ``kappa``
        """
        k = np.asarray(kappa, dtype=float)
        if np.any(np.isnan(k)) or np.any(k < 0):
            raise ValueError("kappa must be >= 0 and not NaN (radial wavenumber, cycles/m)")
        out = np.zeros(k.shape)
        inside = (k >= self.n_min) & (k < self.n_outer) & (k > 0)
        if np.any(inside):
            out[inside] = self._density(k[inside])
        return out

    def _density(self, k: np.ndarray) -> np.ndarray:
        """Density for ``n_min <= k < n_outer``, ``k > 0`` (1-D array)."""
        if self._w.size > CLOSED_FORM_PIECES and math.isfinite(self.n_outer):
            s = self._t_quadrature(k, slope=True) / (2.0 * math.pi)
            if self.edge > 0:
                s = s + self.edge / (2.0 * math.pi
                                     * np.sqrt((self.n_outer - k) * (self.n_outer + k)))
            return s
        kk = k[:, None]
        a, b, c, w = self._a, self._b, self._c, self._w
        active = b > kk
        u1 = np.maximum(a, kk) / kk
        with np.errstate(divide="ignore", invalid="ignore"):
            u2 = np.where(np.isinf(b), np.inf, b / kk)
        u1 = np.where(active, u1, 1.0)
        u2 = np.where(active, u2, 1.0)
        seg = _u_int(w + 1.0, u1, u2) * np.where(active, w * c * kk ** (-(w + 1.0)), 0.0)
        s = seg.sum(axis=1) / (2.0 * math.pi)
        if self.edge > 0:
            s = s + self.edge / (2.0 * math.pi * np.sqrt((self.n_outer - k) * (self.n_outer + k)))
        return s

    s2r = __call__

    def radial_density(self, kappa: Any) -> np.ndarray:
        """Variance per unit radial wavenumber ``2 pi kappa S2r(kappa)``, m^2 / (cycles/m).

        Integrable singularity ``~ edge / sqrt(2 (n_outer - kappa) / n_outer)`` at ``n_outer``.
        """
        k = np.asarray(kappa, dtype=float)
        return 2.0 * math.pi * k * self(k)

    # ------------------------------------------------------------------ variance
    def _a_int(self, kk: np.ndarray) -> np.ndarray:
        """``A(K) = integral_K^{n_outer} Gd_ext(n) n / sqrt(n^2 - K^2) dn``, K in the band."""
        if self._w.size > CLOSED_FORM_PIECES and math.isfinite(self.n_outer):
            kk = np.asarray(kk, dtype=float)
            return self._t_quadrature(kk.ravel(), slope=False).reshape(kk.shape)
        kk = np.asarray(kk, dtype=float)[..., None]
        a, b, c, w = self._a, self._b, self._c, self._w
        active = b > kk
        u1 = np.where(active, np.maximum(a, kk) / kk, 1.0)
        u2 = np.where(active, b / kk, 1.0)
        seg = _u_int(w - 1.0, u1, u2) * np.where(active, c * kk ** (1.0 - w), 0.0)
        return seg.sum(axis=-1)

    def _t_quadrature(self, k: np.ndarray, *, slope: bool) -> np.ndarray:
        """``A(k)`` (``slope=False``) or ``2 pi S2r(k)`` without the edge term (``slope=True``).

        ``n = k cosh t`` turns ``A(k)`` into ``integral_0^T Gd_ext(k cosh t) k cosh t dt``
        and the inverse Abel transform into ``integral_0^T -Gd_ext'(k cosh t) dt``,
        ``T = acosh(n_outer / k)``: smooth integrands without end singularities. The
        pieces' own ``c n^-w`` (``-Gd_ext' = w c n^-(w+1)``) are evaluated, so this is the
        sum of the per-piece closed forms up to the quadrature error. Panels end at the
        kinks where the slope changes by at least :data:`KINK_SPLIT` and are at most
        0.5 wide in ``t``; 12-point Gauss-Legendre on each. Vectorised over ``k`` (1-D,
        ``n_min <= k < n_outer``); cost independent of the number of pieces.
        """
        out = np.empty(k.size)
        sig = self.kink_rings()
        lc = np.log(self._c)
        for c0 in range(0, k.size, _CHUNK):
            kc = k[c0:c0 + _CHUNK, None]
            ends = np.concatenate([np.zeros(kc.shape),
                                   np.arccosh(np.maximum(sig[None, :] / kc, 1.0)),
                                   np.arccosh(np.maximum(self.n_outer / kc, 1.0))], axis=1)
            lo_l, hi_l = [], []
            for j in range(ends.shape[1] - 1):
                ta, tb = ends[:, j:j + 1], ends[:, j + 1:j + 2]
                m = max(1, math.ceil(float(np.max(tb - ta)) / _PANEL_T))
                f = np.arange(m + 1) / m
                e = ta + (tb - ta) * f[None, :]
                lo_l.append(e[:, :-1])
                hi_l.append(e[:, 1:])
            lo = np.concatenate(lo_l, axis=1)[:, :, None]
            hi = np.concatenate(hi_l, axis=1)[:, :, None]
            t = (0.5 * (lo + hi) + 0.5 * (hi - lo) * _QX).reshape(kc.size, -1)
            wt = (0.5 * (hi - lo) * _QW).reshape(kc.size, -1)
            n = kc * np.cosh(t)
            ln = np.log(n)
            i = np.clip(np.searchsorted(self._a, n, side="right") - 1, 0, self._w.size - 1)
            w = self._w[i]
            if slope:
                val = w * np.exp(lc[i] - (w + 1.0) * ln)
            else:
                val = np.exp(lc[i] + (1.0 - w) * ln)
            out[c0:c0 + _CHUNK] = np.sum(val * wt, axis=1)
        return out

    def _require_bounded(self, what: str) -> None:
        if not (self.n_min > 0 and math.isfinite(self.n_outer)):
            raise ValueError(
                f"{what} needs a band-limited spectrum (0 < n_min, n_max < inf); "
                f"got band [{self.n_min}, {self.n_max}] cycles/m, n_outer={self.n_outer}"
            )

    @property
    def variance(self) -> float:
        """Total 2D variance ``double integral S2 dk1 dk2``, m^2.

        ``= integral_{n_min}^{n_outer} Gd_ext(n) n / sqrt(n^2 - n_min^2) dn``: the
        band variance of ``Gd`` plus :attr:`outer_variance` plus
        :attr:`leakage_variance`. Also the variance of every unrestricted
        straight line of the isotropic surface (the lines of a surface
        band-limited along x have :attr:`line_variance`).
        """
        self._require_bounded("variance")
        return float(self._a_int(np.array(self.n_min)))

    @property
    def band_variance(self) -> float:
        """``integral_{n_min}^{n_max} Gd dn``, m^2 (the 1D spectrum's variance)."""
        return float(self.psd.variance())

    @property
    def outer_variance(self) -> float:
        """``integral_{n_max}^{n_outer} Gd_ext dn``, m^2: the continuation past the band."""
        self._require_bounded("outer_variance")
        c, w, hi, top = float(self._c[-1]), float(self._w[-1]), self.n_max, self.n_outer
        if abs(w - 1.0) < 1e-12:
            return c * math.log(top / hi)
        return c * (hi ** (1.0 - w) - top ** (1.0 - w)) / (w - 1.0)

    @property
    def leakage_variance(self) -> float:
        """Extra line variance below ``n_min`` caused by the cut, m^2 (>= 0)."""
        return self.variance - self.band_variance - self.outer_variance

    @property
    def line_variance(self) -> float:
        """Variance of a line along x when the surface is band-limited to ``|k1| <= n_max``, m^2.

        ``band_variance + leakage_variance``: what the lines of
        :func:`roadsurf.surface` and the wheel tracks carry.
        """
        return self.variance - self.outer_variance

    def radial_cdf(self, kappa: Any) -> np.ndarray:
        """Cumulative 2D variance inside radius ``kappa``, m^2.

        ``P(K) = integral_0^K 2 pi k S2r(k) dk = A(n_min) - A(K)`` with
        ``A(K) = integral_K^{n_outer} Gd_ext(n) n / sqrt(n^2 - K^2) dn`` (derived by
        swapping the integration order and integrating by parts; the edge
        singularity cancels exactly, so ``P`` is computed in closed form per
        power-law segment, no singular quadrature). ``P = 0`` below ``n_min``,
        ``P = variance`` above ``n_outer``.
        """
        self._require_bounded("radial_cdf")
        k = np.asarray(kappa, dtype=float)
        if np.any(np.isnan(k)):
            raise ValueError("kappa must not contain NaN (cycles/m)")
        out = np.where(k >= self.n_outer, self.variance, 0.0)
        inside = (k > self.n_min) & (k < self.n_outer)
        if np.any(inside):
            out = np.array(out, dtype=float)
            out[inside] = self.variance - self._a_int(k[inside])
        return out

    def radial_ppf(self, q: Any) -> np.ndarray:
        """Inverse of the normalised radial CDF: radius ``kappa`` (cycles/m) with
        ``radial_cdf(kappa) / variance = q``.

        For sampling wavenumber magnitudes in the randomization method
        (``kappa = radial_ppf(U)``, ``U ~ uniform(0, 1)``; draw the direction
        uniformly). Monotone piecewise-linear interpolation on a 12000-point
        table graded towards both band ends (where ``P`` behaves like
        ``(k - n_min)`` and ``sqrt(n_outer - k)``: in the ``q`` variable the
        inverse is smooth); ``|P(ppf(q)) / variance - q|`` is about 2e-6
        (checked in the tests).

        Parameters
        ----------
        q : array_like
            Probabilities in ``[0, 1]``.
        """
        qa = np.asarray(q, dtype=float)
        if np.any(~np.isfinite(qa)) or np.any(qa < 0) or np.any(qa > 1):
            raise ValueError("q must contain probabilities in [0, 1]")
        qt, kt = self._ppf_table()
        return np.interp(qa, qt, kt)

    def _ppf_table(self) -> tuple[np.ndarray, np.ndarray]:
        cached = self.__dict__.get("_ppf_cache")
        if cached is not None:
            return cached
        self._require_bounded("radial_ppf")
        lo, hi = self.n_min, self.n_outer
        s = np.linspace(0.0, 1.0, 2001)
        k = np.concatenate([
            np.geomspace(lo, hi, 8001),   # dense: the band runs to n_outer (default 8 n_max)
            lo + (hi - lo) * 0.5 * s**2,                     # graded at n_min
            hi - (hi - lo) * 0.5 * s**2,                     # graded at n_outer (sqrt law)
            self._a[1:], [self.n_max],
        ])
        k = np.unique(np.clip(k, lo, hi))
        p = self.radial_cdf(k) / self.variance
        p[0], p[-1] = 0.0, 1.0
        p = np.maximum.accumulate(p)
        object.__setattr__(self, "_ppf_cache", (p, k))
        return p, k

    # ------------------------------------------------------------------ lines
    def line_psd(self, n: Any) -> np.ndarray:
        """One-sided PSD of any straight line of the surface, m^3.

        Equal to ``Gd(n)`` on ``[n_min, n_max]`` (exactly, by construction), to
        the continuation :meth:`gd_ext` on ``(n_max, n_outer)``, 0 above
        ``n_outer``, and the leakage
        ``(2/pi) sqrt(n_min^2-n^2) integral Gd_ext(n') n' / ((n'^2-n^2) sqrt(n'^2-n_min^2)) dn'``
        below ``n_min`` (adaptive quadrature in ``n' = n_min cosh t``, relative
        accuracy ~1e-10). A line along x of a surface band-limited to
        ``|k1| <= n_max`` has this PSD up to ``n_max`` and 0 above.

        Parameters
        ----------
        n : array_like
            Spatial frequency, cycles/m (``|n|`` is used).
        """
        na = np.abs(np.asarray(n, dtype=float))
        out = self.gd_ext(na)
        below = na < self.n_min
        if np.any(below):
            self._require_bounded("line_psd below n_min")
            vals = [self._leak(float(v)) for v in na[below]]
            out[below] = vals
        return out

    def _leak(self, n: float) -> float:
        nm = self.n_min
        t_max = math.acosh(self.n_outer / nm)
        pts = [math.acosh(ai / nm) for ai in [*self._a[1:], self.n_max] if ai < self.n_outer]

        def f(t: float) -> float:
            x = min(nm * math.cosh(t), self.n_outer * (1.0 - 1e-15))
            den = nm * nm * math.sinh(t) ** 2 + (nm * nm - n * n)
            return float(self.gd_ext(np.array([max(x, nm)]))[0]) * x / den

        val, _ = integrate.quad(f, 0.0, t_max, points=pts or None, limit=400,
                                epsabs=0.0, epsrel=1e-11)
        return 2.0 / math.pi * math.sqrt(nm * nm - n * n) * val

    # ------------------------------------------------------------------ grids
    def cell_integral(self, k1_edges: Any, k2_edges: Any, *, nodes: int = 8) -> np.ndarray:
        """Integral of ``S2r(|k|)`` over each rectangle of a wavenumber grid, m^2.

        For grid (FFT) synthesis: the variance carried by each cell, with the
        cut at ``n_min`` and the singular ring at ``n_outer`` INTEGRATED rather
        than point-sampled. In polar form the cell integral is
        ``integral frac(k) dP(k)``, where ``P`` is :meth:`radial_cdf` and
        ``frac(k)`` the fraction of the circle of radius ``k`` inside the cell
        (closed form by inclusion-exclusion of quadrant arcs). The integral is
        done in the variable ``u = P(k)`` (which absorbs the singularity and the
        jump) by ``nodes``-point Gauss-Legendre on the pieces between the
        cell's corner and tangent radii, with ``u = u_a + (u_b - u_a) s^2`` at
        each piece's lower end (where ``frac`` has its square-root behaviour).

        Parameters
        ----------
        k1_edges : array_like, shape (n1 + 1,)
            Increasing cell edges along ``k1`` (longitudinal), cycles/m.
        k2_edges : array_like, shape (n2 + 1,)
            Increasing cell edges along ``k2`` (lateral), cycles/m.
        nodes : int, default 8
            Gauss-Legendre nodes per piece.

        Returns
        -------
        ndarray, shape (n2, n1)
            ``integral_cell S2 dk1 dk2``, m^2. The sum over a grid covering the
            disc ``|k| <= n_outer`` equals :attr:`variance`.
        """
        self._require_bounded("cell_integral")
        e1, e2 = check_edges(k1_edges, k2_edges)
        if not (isinstance(nodes, (int, np.integer)) and nodes >= 1):
            raise ValueError(f"nodes must be a positive integer; got {nodes!r}")
        x0, y0 = np.meshgrid(e1[:-1], e2[:-1])
        x1, y1 = np.meshgrid(e1[1:], e2[1:])
        x0, x1, y0, y1 = (v.ravel() for v in (x0, x1, y0, y1))
        # radial range of each cell
        dxn = np.where((x0 <= 0) & (x1 >= 0), 0.0, np.minimum(np.abs(x0), np.abs(x1)))
        dyn = np.where((y0 <= 0) & (y1 >= 0), 0.0, np.minimum(np.abs(y0), np.abs(y1)))
        r_lo = np.hypot(dxn, dyn)
        r_hi = np.hypot(np.maximum(np.abs(x0), np.abs(x1)), np.maximum(np.abs(y0), np.abs(y1)))
        lo = np.maximum(r_lo, self.n_min)
        hi = np.minimum(r_hi, self.n_outer)
        out = np.zeros(x0.size)
        act = np.flatnonzero(hi > lo)
        if act.size == 0:
            return out.reshape(e2.size - 1, e1.size - 1)
        x0, x1, y0, y1, lo, hi = (v[act] for v in (x0, x1, y0, y1, lo, hi))
        # break radii: corners and tangent points on the axes
        inf = np.full(act.size, np.inf)
        sx = (y0 <= 0) & (y1 >= 0)
        sy = (x0 <= 0) & (x1 >= 0)
        br = np.stack([
            np.hypot(x0, y0), np.hypot(x0, y1), np.hypot(x1, y0), np.hypot(x1, y1),
            np.where(sx, np.abs(x0), inf), np.where(sx, np.abs(x1), inf),
            np.where(sy, np.abs(y0), inf), np.where(sy, np.abs(y1), inf),
        ], axis=1)
        br = np.clip(br, lo[:, None], hi[:, None])
        br = np.sort(np.concatenate([lo[:, None], br, hi[:, None]], axis=1), axis=1)
        ub = self.radial_cdf(br)  # (m, 10)
        # only the non-empty pieces (most break radii coincide after clipping)
        cell, piece = np.nonzero(ub[:, 1:] > ub[:, :-1])
        ua, ue = ub[cell, piece], ub[cell, piece + 1]
        gx, gw = np.polynomial.legendre.leggauss(int(nodes))
        s = 0.5 * (gx + 1.0)
        ws = 0.5 * gw
        du = (ue - ua)[:, None]
        u = ua[:, None] + du * s**2
        wts = du * 2.0 * s * ws
        k = self._ppf_abs(u)
        fr = _arc_fraction(k, x0[cell, None], x1[cell, None], y0[cell, None], y1[cell, None])
        out[act] = np.bincount(cell, weights=np.sum(fr * wts, axis=1), minlength=act.size)
        return out.reshape(e2.size - 1, e1.size - 1)

    def cell_average(self, k1_edges: Any, k2_edges: Any, *, nodes: int = 8) -> np.ndarray:
        """Mean of ``S2r`` over each grid cell, m^4: :meth:`cell_integral` / cell area.

        Returns
        -------
        ndarray, shape (len(k2_edges) - 1, len(k1_edges) - 1)
        """
        ci = self.cell_integral(k1_edges, k2_edges, nodes=nodes)
        area = np.outer(np.diff(np.asarray(k2_edges, float)), np.diff(np.asarray(k1_edges, float)))
        return ci / area

    def _ppf_abs(self, u: np.ndarray) -> np.ndarray:
        qt, kt = self._ppf_table()
        return np.interp(u / self.variance, qt, kt)


def check_edges(k1_edges: Any, k2_edges: Any) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges of a wavenumber grid validated: 1-D, finite, strictly increasing, >= 2
    each (cycles/m); returned as float arrays ``(k1_edges, k2_edges)``."""
    out = []
    for name, edges in (("k1_edges", k1_edges), ("k2_edges", k2_edges)):
        e = np.asarray(edges, dtype=float)
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)):
            raise ValueError(f"{name} must be a 1-D strictly increasing finite array "
                             f"of >= 2 edges (cycles/m)")
        out.append(check_increasing(name, e, unit="cycles/m"))
    return out[0], out[1]


def _arc_fraction(k: np.ndarray, x0: np.ndarray, x1: np.ndarray, y0: np.ndarray,
                  y1: np.ndarray) -> np.ndarray:
    """Fraction of the circle of radius ``k`` inside ``[x0, x1] x [y0, y1]`` (broadcasts)."""

    def quad_arc(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # measure of {theta: k cos(theta) <= x, k sin(theta) <= y}
        cx = np.clip(x / k, -1.0, 1.0)
        sy = np.clip(y / k, -1.0, 1.0)
        a1 = np.arccos(cx)
        b1 = 2.0 * math.pi - a1
        a2 = math.pi - np.arcsin(sy)
        b2 = 2.0 * math.pi + np.arcsin(sy)
        o1 = np.maximum(0.0, np.minimum(b1, b2) - np.maximum(a1, a2))
        o2 = np.maximum(0.0, np.minimum(b1, b2 - 2 * math.pi) - np.maximum(a1, a2 - 2 * math.pi))
        return o1 + o2

    m = quad_arc(x1, y1) - quad_arc(x0, y1) - quad_arc(x1, y0) + quad_arc(x0, y0)
    return np.clip(m, 0.0, None) / (2.0 * math.pi)


def outer_band(psd: RoadPSD, n_outer: float | None = None) -> float:
    """The outer wavenumber of the 2D spectrum of ``psd``, cycles/m.

    Parameters
    ----------
    psd : RoadPSD
        The line spectrum (its reporting band ``[n_min, n_max]``).
    n_outer : float, optional
        Requested outer wavenumber, cycles/m, ``>= n_max`` (``n_max`` itself gives
        the hard band-limited 2D spectrum). Default
        ``DEFAULT_OUTER_FACTOR * n_max`` (``inf`` when ``n_max = inf``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        ``n_outer`` not a number, NaN, or below ``n_max``.
    """
    hi = float(psd.n_max)
    if n_outer is None:
        return DEFAULT_OUTER_FACTOR * hi
    try:
        v = float(n_outer)
    except (TypeError, ValueError):
        raise ValueError(f"n_outer must be a wavenumber in cycles/m (a number >= n_max = {hi}); "
                         f"got {n_outer!r}") from None
    if math.isnan(v) or v < hi * (1.0 - 1e-12):
        raise ValueError(f"n_outer must be >= n_max = {hi} cycles/m (the outer wavenumber of "
                         f"the 2D spectrum; n_outer = n_max is the hard band limit); "
                         f"got {n_outer!r}")
    return max(v, hi)


@functools.lru_cache(maxsize=64)
def _cached(psd: RoadPSD, n_outer: float) -> IsotropicSpectrum:
    a, b, c, w = _segments(psd)
    b = b.copy()
    b[-1] = n_outer                     # the last power-law piece continued to n_outer
    edge = 0.0 if math.isinf(n_outer) else float(c[-1] * n_outer ** (-w[-1]))
    iso = IsotropicSpectrum(psd=psd, n_min=psd.n_min, n_max=psd.n_max, edge=edge,
                            _a=a, _b=b, _c=c, _w=w, n_outer=n_outer)
    for arr in (a, b, c, w):
        arr.setflags(write=False)
    return iso


def isotropic_spectrum(psd: RoadPSD, n_outer: float | None = None) -> IsotropicSpectrum:
    """Isotropic 2D spectrum whose straight lines reproduce ``psd`` on its band.

    Parameters
    ----------
    psd : RoadPSD
        One-sided 1D spectrum (ISO 8608, two-slope, tabulated or any
        band-limited subclass). Unbounded bands (``n_min = 0`` and/or
        ``n_max = inf``) are allowed for power laws and two-slope spectra.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (``>= n_max``): ``Gd``'s
        last power-law piece is continued from ``n_max`` to ``n_outer`` (module
        docstring). Default ``8 n_max`` (:data:`DEFAULT_OUTER_FACTOR`);
        ``n_outer = psd.n_max`` gives the hard band-limited spectrum.

    Returns
    -------
    IsotropicSpectrum
        Callable ``S2r(kappa)`` (m^4) with radial CDF / inverse CDF, grid-cell
        integrals, the line PSD and the leakage variance. Cached per
        ``(psd, n_outer)`` (the object is immutable).

    Warns
    -----
    RuntimeWarning
        If the spectrum rises faster than ``n^0`` somewhere and ``S2r`` comes out
        negative on a check grid (such a ``Gd`` is not the line spectrum of any
        isotropic surface; the negative values are kept, not clipped).

    Examples
    --------
    >>> import roadsurf as rs
    >>> s2 = rs.isotropic_spectrum(rs.ISO8608("C", n_min=0.0, n_max=float("inf")))
    >>> round(float(s2(0.1)) / (256e-6 * 0.01 * 0.1**-3 / 4), 6)  # w=2: C/(4 k^3)
    1.0
    >>> rs.isotropic_spectrum(rs.ISO8608("C")).n_outer  # 8 x 2.83 cycles/m
    22.64
    """
    if not isinstance(psd, RoadPSD):
        raise ValueError(f"psd must be a roadsurf RoadPSD; got {type(psd).__name__}")
    top = outer_band(psd, n_outer)
    try:
        iso = _cached(psd, top)
    except TypeError:                    # an unhashable RoadPSD subclass: no cache
        iso = _cached.__wrapped__(psd, top)
    w = iso._w
    if np.any(w < 0) and psd.bounded:
        kk = np.geomspace(psd.n_min, top, 400)[:-1]
        smin = float(np.min(iso(kk)))
        if smin < 0:
            warnings.warn(f"psd rises with n somewhere: S2r is negative (min {smin:.3g} m^4); "
                          "it is not the line spectrum of an isotropic surface",
                          RuntimeWarning, stacklevel=2)
    return iso


def _generator_base(psd: Any) -> IsotropicSpectrum:
    if isinstance(psd, IsotropicSpectrum):
        psd = psd.psd
    if not isinstance(psd, RoadPSD):
        raise ValueError(f"psd must be a roadsurf.RoadPSD spectrum; got {type(psd).__name__}")
    if not psd.bounded:
        raise ValueError(
            f"psd must be band-limited (0 < n_min < n_max < inf) to generate a surface; "
            f"got n_min={psd.n_min}, n_max={psd.n_max} cycles/m"
        )
    return isotropic_spectrum(psd)


def surface_spectrum(psd: Any, n_outer: float | None = None) -> IsotropicSpectrum:
    """The 2D spectrum of the surface generators: validated ``psd`` with its outer band.

    Parameters
    ----------
    psd : RoadPSD or IsotropicSpectrum
        A band-limited spectrum; an :class:`IsotropicSpectrum` is used as it is
        when ``n_outer`` is None.
    n_outer : float, optional
        Outer wavenumber, cycles/m (:func:`outer_band`).

    Raises
    ------
    ValueError
        ``psd`` not a spectrum, or not band-limited (``0 < n_min < n_max < inf``).
    """
    base = _generator_base(psd)
    if isinstance(psd, IsotropicSpectrum) and n_outer is None:
        return psd
    return isotropic_spectrum(base.psd, n_outer=n_outer)

