"""Semi-analytical cross-PSD and coherence of parallel lines of an isotropic road
surface (:func:`cross_psd`, :func:`coherence`, the Matern closed form).

See docs/coherence.md for the derivation and the accuracy.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from scipy import integrate, special

from ..isotropic import IsotropicSpectrum, isotropic_spectrum
from ..psd import RoadPSD

__all__ = ["as_frequencies", "as_separations", "coherence", "cross_psd", "matern_coherence"]

_GL16 = np.polynomial.legendre.leggauss(16)
_GL10 = np.polynomial.legendre.leggauss(10)


def matern_coherence(x: Any, w: float) -> np.ndarray:
    """Exact coherence of an unbounded power law ``C n^-w`` on an isotropic surface.

    ``gamma = 2**(1 - w/2) / Gamma(w/2) * x**(w/2) * K_{w/2}(x)``, ``x = 2 pi n |b|``;
    ``gamma(0) = 1`` (limit). Valid for ``w > 0``.

    Parameters
    ----------
    x : array_like
        ``2 pi n b`` (dimensionless, >= 0).
    w : float
        Waviness.
    """
    x = np.abs(np.asarray(x, dtype=float))
    nu = 0.5 * w
    out = np.ones(x.shape)
    pos = x > 0
    if np.any(pos):
        xp = x[pos]
        # log form avoids overflow of x**nu and underflow of K for large x
        with np.errstate(under="ignore"):
            lk = np.log(special.kve(nu, xp)) - xp
            out[pos] = np.exp((1.0 - nu) * math.log(2.0) - special.gammaln(nu)
                              + nu * np.log(xp) + lk)
    return out


def as_separations(b: Any) -> np.ndarray:
    """Lateral separations ``b`` (m) validated: finite and >= 0; ndarray of float."""
    try:
        a = np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"b must be lateral separations in m (numbers); got {b!r}") from None
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"b must be finite lateral separations >= 0 (m), e.g. |y_i - y_j|; "
                         f"got {b!r}")
    return a


def as_frequencies(n: Any) -> np.ndarray:
    """Spatial frequencies ``n`` (cycles/m) validated: finite and > 0; ndarray of float."""
    a = np.asarray(n, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError("n must contain finite spatial frequencies > 0 (cycles/m)")
    return a


def _closed_form_w(psd: RoadPSD) -> float | None:
    pl = psd.power_law()
    if pl is not None and math.isinf(psd.n_max):
        return pl[1]
    return None


def _panels(nn: np.ndarray, kn: np.ndarray, n_outer: float,
            bmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Panel ends ``(lo, hi)``, each (k, panels, 1), in ``t`` (``m = n sinh t``) for the
    frequencies ``nn`` (k,) that share the kinks ``kn`` above them: per segment between
    kinks (and 0, the outer edge), the panel count is the largest any of them needs
    (half an oscillation of J1 at ``bmax``, 0.5 wide in ``t``); uniform panels in each
    frequency's own segment. Vectorised over the segments (hundreds for a tabulated
    spectrum of many points)."""
    bounds = np.concatenate([np.zeros((nn.size, 1)),
                             np.arccosh(np.maximum(kn[None, :] / nn[:, None], 1.0)),
                             np.arccosh(np.maximum(n_outer / nn, 1.0))[:, None]], axis=1)
    ta, tb = bounds[:, :-1], bounds[:, 1:]                               # (k, segments)
    phase = 2 * math.pi * bmax * nn[:, None] * (np.sinh(tb) - np.sinh(ta))
    m = np.maximum(np.maximum(np.ceil(phase / math.pi).max(axis=0),
                              np.ceil((tb - ta) / 0.5).max(axis=0)), 1).astype(int)
    seg = np.repeat(np.arange(m.size), m)                                # panel -> segment
    j = np.arange(seg.size) - np.repeat(np.cumsum(m) - m, m)            # panel in segment
    d = (tb - ta)[:, seg]
    lo = ta[:, seg] + d * (j / m[seg])[None, :]
    hi = ta[:, seg] + d * ((j + 1) / m[seg])[None, :]
    return lo[:, :, None], hi[:, :, None]


def _j1_batch(iso: IsotropicSpectrum, n: np.ndarray, b: np.ndarray,
              full: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``S12(n_i, b_j)`` for in-band ``n`` (k,) and separations ``b`` (nb,) -> (k, nb).

    Vectorised over ``n``: frequencies with the same kinks above them share a
    panel layout (per segment between kinks, the panel count is the largest any
    of them needs: at most half an oscillation of J1 and 0.5 wide in ``t``);
    each frequency's panels are uniform in its own segment.
    """
    n = np.asarray(n, dtype=float)
    b = np.abs(np.asarray(b, dtype=float))
    out = np.empty((n.size, b.size))
    err = np.zeros((n.size, b.size))
    if n.size == 0 or b.size == 0:
        return out, err
    gd = iso.psd(n)
    # panels split where S2r bends: the spectrum's slope jumps (psd.kinks(); a tabulated
    # user _shape has hundreds of pieces but no kink, and needs none)
    kinks = np.asarray(iso.psd.kinks(), dtype=float)
    knots = kinks[(kinks > iso.n_min) & (kinks < iso.n_outer)]
    group = np.searchsorted(knots, n, side="right")  # kinks above n: knots[group:]
    bmax = float(np.max(b))
    for gi in np.unique(group):
        idx = np.flatnonzero(group == gi)
        kn = knots[gi:]
        # chunk so that the J1 array stays below ~4e6 entries
        for c0 in range(0, idx.size, 64):
            sel = idx[c0:c0 + 64]
            nn = n[sel]
            lo, hi = _panels(nn, kn, iso.n_outer, bmax)

            def rule(gl: tuple[np.ndarray, np.ndarray], lo=lo, hi=hi, nn=nn) -> np.ndarray:
                x, w = gl
                t = (0.5 * (lo + hi) + 0.5 * (hi - lo) * x).reshape(nn.size, -1)
                wt = (0.5 * (hi - lo) * w).reshape(nn.size, -1)
                ch = np.cosh(t)
                g = iso.gd_ext(nn[:, None] * ch) * nn[:, None] * ch * wt   # (kc, nodes)
                sh = nn[:, None] * np.sinh(t)                               # (kc, nodes)
                arg = (2 * math.pi) * b[None, :, None] * sh[:, None, :]     # (kc, nb, nodes)
                return np.einsum("kbq,kq->kb", special.j1(arg), g)

            i16 = rule(_GL16)
            out[sel] = gd[sel, None] - 2 * math.pi * b[None, :] * i16
            if full:
                err[sel] = np.abs(2 * math.pi * b[None, :] * (rule(_GL10) - i16))
    return out, err


def _m_route(iso: IsotropicSpectrum, n: float, b: float) -> float:
    """``4 int S2r(sqrt(n^2+m^2)) cos(2 pi m b) dm`` by QUADPACK (reference route).

    QUADPACK's IntegrationWarnings (round-off limits near 1e-11) are silenced here:
    the route's accuracy is measured in the tests against the closed forms.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        return _m_route_impl(iso, n, b)


def _m_route_impl(iso: IsotropicSpectrum, n: float, b: float) -> float:
    b = abs(b)
    lo_m = math.sqrt(max(iso.n_min**2 - n * n, 0.0))

    def f(m: float) -> float:
        return float(iso(np.array([math.hypot(n, m)]))[0])

    if math.isinf(iso.n_outer):
        if b == 0:
            v, _ = integrate.quad(f, lo_m, np.inf, limit=500, epsabs=0.0, epsrel=1e-10)
        else:
            scale = abs(f(max(lo_m, 1e-300) + 0.0)) if lo_m > 0 else f(0.0)
            v, _ = integrate.quad(f, lo_m, np.inf, weight="cos", wvar=2 * math.pi * b,
                                  limlst=200, limit=500, epsabs=1e-13 * scale / max(n, 1e-300))
        return 4.0 * v
    big_m = math.sqrt(max(iso.n_outer**2 - n * n, 0.0))
    if big_m <= lo_m:
        return 0.0
    # m = lo + (M - lo) sin(theta)-type map removes the edge's 1/sqrt(M - m)
    th0 = math.asin(lo_m / big_m)

    def g(th: float) -> float:
        m = big_m * math.sin(th)
        return f(m) * math.cos(2 * math.pi * b * m) * big_m * math.cos(th)

    pts = [math.asin(min(math.sqrt(max(a * a - n * n, 0.0)) / big_m, 1.0))
           for a in iso.kink_rings(0.0) if a > n]
    v, _ = integrate.quad(g, th0, math.pi / 2, points=[p for p in pts if th0 < p] or None,
                          limit=2000, epsabs=0.0, epsrel=1e-11)
    return 4.0 * v


def cross_psd(psd: RoadPSD, n: Any, b: Any, *, method: str = "auto",
              full_output: bool = False, n_outer: float | None = None
              ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Semi-analytical cross-PSD of two parallel lines ``b`` apart, m^3.

    Parameters
    ----------
    psd : RoadPSD
        Spectrum of every line of the isotropic surface on its reporting band
        (see :func:`roadsurf.isotropic_spectrum` for the band-limit treatment).
    n : array_like
        Spatial frequencies, cycles/m, > 0. Broadcast against ``b``.
    b : array_like
        Lateral separations ``|y_i - y_j|``, m (finite, >= 0; a negative value
        is rejected rather than silently folded: the physics is even in ``b``).
    method : {"auto", "j1", "quad"}
        ``"auto"``: the exact Matern form when ``n_max = inf`` and ``Gd`` is a
        power law, otherwise the J1 route (module docstring).
        ``"j1"``: the J1 route (finite ``n_max`` only). ``"quad"``: QUADPACK on
        the defining integral (slow; reference; also what ``"auto"`` uses for a
        non-power-law spectrum with ``n_max = inf``).
    full_output : bool
        Also return an error estimate (m^3; zero for the closed form, the
        16- vs 10-node difference for the J1 route, QUADPACK's for ``quad``
        is not propagated and reported as NaN).
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``;
        ``n_max`` gives the hard-band result); see
        :func:`roadsurf.isotropic_spectrum`.

    Returns
    -------
    S12 : ndarray, broadcast shape of ``n`` and ``b``
        Cross-PSD, m^3; ``S12(n, 0) = Gd(n)``; 0 above ``n_max``. Below
        ``n_min`` it is the cross-PSD of the surface's leakage (computed by
        the ``quad`` route).
    err : ndarray, same shape (only with ``full_output``)
    """
    if not isinstance(psd, RoadPSD):
        raise ValueError(f"psd must be a roadsurf RoadPSD; got {type(psd).__name__}")
    if method not in ("auto", "j1", "quad"):
        raise ValueError(f"method must be one of 'auto', 'j1', 'quad'; got {method!r}")
    nn, bb = np.broadcast_arrays(as_frequencies(n), as_separations(b))
    out = np.zeros(nn.shape)
    err = np.zeros(nn.shape)
    w_cf = _closed_form_w(psd)
    iso = isotropic_spectrum(psd, n_outer=n_outer)
    use_cf = method == "auto" and w_cf is not None
    if method == "j1" and math.isinf(psd.n_max):
        raise ValueError("method='j1' needs a finite n_max; use 'auto' or 'quad'")
    flat_n, flat_b = nn.ravel(), np.abs(bb.ravel())
    res, res_e = out.ravel(), err.ravel()
    in_band = (flat_n >= psd.n_min) & (flat_n <= psd.n_max)
    if use_cf:
        sel = in_band
        res[sel] = psd(flat_n[sel]) * matern_coherence(2 * math.pi * flat_n[sel] * flat_b[sel],
                                                       w_cf)
    elif method in ("auto", "j1") and math.isfinite(psd.n_max):
        sel = np.flatnonzero(in_band)
        un, inv_n = np.unique(flat_n[sel], return_inverse=True)
        ub, inv_b = np.unique(flat_b[sel], return_inverse=True)
        if un.size * ub.size <= 4 * sel.size + 4096:   # a grid: one batch
            s, e = _j1_batch(iso, un, ub, full=full_output)
            res[sel], res_e[sel] = s[inv_n, inv_b], e[inv_n, inv_b]
        else:                                          # scattered pairs: per separation
            for j, bv in enumerate(ub):
                pick = sel[inv_b == j]
                s, e = _j1_batch(iso, flat_n[pick], np.array([bv]), full=full_output)
                res[pick], res_e[pick] = s[:, 0], e[:, 0]
    by_quad = (method == "quad" or math.isinf(psd.n_max)) and not use_cf
    quad_sel = np.flatnonzero((flat_n < psd.n_min) | (by_quad & in_band))
    for i in quad_sel:
        nv, bv = float(flat_n[i]), float(flat_b[i])
        res[i] = float(iso.line_psd(nv)) if bv == 0 else _m_route(iso, nv, bv)
        res_e[i] = np.nan
    out = res.reshape(nn.shape)
    if full_output:
        return out, res_e.reshape(nn.shape)
    return out


def coherence(psd: RoadPSD, n: Any, b: Any, *, method: str = "auto",
              n_outer: float | None = None) -> np.ndarray:
    """Coherence ``gamma(n, b) = S12(n, b) / Gd(n)`` of parallel lines (real, NOT squared).

    Parameters
    ----------
    psd : RoadPSD
        Line spectrum of the isotropic surface.
    n : array_like
        Spatial frequencies, cycles/m (> 0), broadcast against ``b``.
    b : array_like
        Lateral separations, m (finite, >= 0).
    method : {"auto", "j1", "quad"}
        See :func:`cross_psd`.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``);
        see :func:`cross_psd`.

    Returns
    -------
    ndarray, broadcast shape
        ``gamma`` in ``[-1, 1]``; ``gamma(n, 0) = 1``. Below ``n_min`` it is the
        coherence of the leakage (denominator :meth:`IsotropicSpectrum.line_psd`);
        NaN above ``n_max`` (no power).

    Examples
    --------
    >>> import roadsurf as rs
    >>> psd = rs.ISO8608("C", n_min=0.0, n_max=float("inf"))
    >>> round(float(rs.coherence(psd, 0.1, 1.83)), 3)  # x K1(x), x = 2 pi 0.1 1.83
    0.541
    """
    s12 = cross_psd(psd, n, b, method=method, n_outer=n_outer)
    nn = np.broadcast_to(as_frequencies(n), s12.shape)
    iso = isotropic_spectrum(psd, n_outer=n_outer)
    den = iso.line_psd(nn) if np.any(nn < psd.n_min) else psd(nn)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, s12 / np.where(den > 0, den, 1.0), np.nan)
