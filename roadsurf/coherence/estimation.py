"""Coherence of a measured pair of parallel profiles (Welch estimate with
confidence bounds): :func:`estimate_coherence`, :class:`CoherenceEstimate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_uniform_profile

__all__ = ["CoherenceEstimate", "estimate_coherence"]


#: Welch overlap correction for a Hann window at 50 % overlap: the effective
#: number of independent averages is ``n_segments / (1 + 2 c^2)``, c = 0.1667
#: (the squared-window correlation at half a segment; Welch 1967, Harris 1978).
_HANN50_C = 0.1667


@dataclass(frozen=True, eq=False)
class CoherenceEstimate:
    """Welch estimate of the real coherence of two parallel profiles.

    Attributes
    ----------
    n : ndarray, shape (k,)
        Spatial frequencies, cycles/m (zero frequency dropped).
    gamma : ndarray, shape (k,)
        ``Re S12 / sqrt(S11 S22)`` (real, NOT squared).
    sigma : ndarray, shape (k,)
        Standard error of ``gamma``: ``(1 - gamma^2) / sqrt(2 K)`` (first-order
        delta method for the real part of the coherency; Bendat & Piersol,
        Random Data, ch. 9), with ``1 - gamma^2`` floored at 0.05 so that
        near-unit estimates do not get infinite weight.
    lower, upper : ndarray, shape (k,)
        ``gamma -/+ z sigma`` for the requested confidence (normal quantile z).
    n_averages : float
        Effective number of independent Welch averages ``K``.
    confidence : float
        Two-sided confidence level of ``lower``/``upper``.
    s11, s22, s12 : ndarray, shape (k,)
        Auto-PSDs (m^3) and the real part of the cross-PSD (m^3).
    """

    n: np.ndarray
    gamma: np.ndarray
    sigma: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    n_averages: float
    confidence: float
    s11: np.ndarray
    s22: np.ndarray
    s12: np.ndarray


def estimate_coherence(x: Any, z_left: Any, z_right: Any, *, nperseg: int | None = None,
                       window: str = "hann", detrend: str | bool = "linear",
                       confidence: float = 0.95) -> CoherenceEstimate:
    """Welch estimate of the real coherence between two parallel profiles.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Uniformly spaced longitudinal positions, m (shared by both profiles).
    z_left, z_right : array_like, shape (nx,)
        Heights of the two tracks, m.
    nperseg : int, optional
        Welch segment length (default: the largest power of two <= nx / 8,
        so that K >= 15 averages).
    window, detrend
        Passed to :func:`scipy.signal.csd` / :func:`scipy.signal.welch`.
    confidence : float, default 0.95
        Level of the pointwise confidence band.

    Returns
    -------
    CoherenceEstimate

    Raises
    ------
    ValueError
        Profiles of different lengths, non-uniform or non-increasing ``x``,
        fewer than 16 samples, a bad ``nperseg`` or ``confidence``.
    """
    zl = np.asarray(z_left, dtype=float)
    zr = np.asarray(z_right, dtype=float)
    xa = np.asarray(x, dtype=float)
    if zl.shape != zr.shape or zl.shape != xa.shape or zl.ndim != 1:
        raise ValueError(
            f"x, z_left and z_right must be 1-D with the same length (same spacing); got "
            f"shapes {xa.shape}, {zl.shape}, {zr.shape}"
        )
    _, zl, dx = check_uniform_profile(xa, zl)
    _, zr, _ = check_uniform_profile(xa, zr)
    if not (0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1); got {confidence!r}")
    if nperseg is None:
        nperseg = 2 ** math.floor(math.log2(max(zl.size // 8, 8)))
    elif not (isinstance(nperseg, (int, np.integer)) and 8 <= nperseg <= zl.size):
        raise ValueError(f"nperseg must be an integer in [8, {zl.size}]; got {nperseg!r}")
    from scipy import signal  # ~0.7 s to import: only when a coherence is estimated

    kw = dict(fs=1.0 / dx, window=window, nperseg=int(nperseg), detrend=detrend)
    n, s11 = signal.welch(zl, **kw)
    _, s22 = signal.welch(zr, **kw)
    _, s12 = signal.csd(zl, zr, **kw)
    n, s11, s22, s12 = n[1:], s11[1:], s22[1:], s12.real[1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where((s11 > 0) & (s22 > 0), s12 / np.sqrt(s11 * s22), 0.0)
    step = int(nperseg) // 2
    n_seg = 1 + (zl.size - int(nperseg)) // step
    k_eff = n_seg / (1.0 + 2.0 * _HANN50_C**2) if window == "hann" else float(n_seg)
    sigma = np.maximum(1.0 - g**2, 0.05) / math.sqrt(2.0 * k_eff)
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + 0.5 * confidence))
    return CoherenceEstimate(n=n, gamma=g, sigma=sigma, lower=g - z * sigma, upper=g + z * sigma,
                             n_averages=float(k_eff), confidence=float(confidence),
                             s11=s11, s22=s22, s12=s12)
