"""Spectral estimators used by the validation cases (independent of roadsurf's own).

The Welch estimates here are written from scratch (numpy FFT) so that the
cases do not validate roadsurf with roadsurf's estimator.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["band_average", "coherence_std", "welch_segments"]


def welch_segments(z: np.ndarray, dx: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """Scaled windowed FFTs of 50 %-overlapping Hann segments of each row.

    Parameters
    ----------
    z : ndarray, shape (rows, nx)
        Profiles, m.
    dx : float
        Spacing, m.
    nperseg : int
        Segment length (samples).

    Returns
    -------
    n : ndarray, shape (nf,)
        Frequencies, cycles/m (DC dropped).
    X : ndarray, shape (rows, n_seg, nf), complex
        Scaled so that ``mean_seg(conj(X_i) X_j)`` is the one-sided (cross-)PSD, m^3.
    """
    z = np.atleast_2d(np.asarray(z, dtype=float))
    step = nperseg // 2
    n_seg = 1 + (z.shape[1] - nperseg) // step
    win = np.hanning(nperseg + 2)[1:-1]  # symmetric Hann without the zero end points
    idx = np.arange(nperseg)[None, :] + step * np.arange(n_seg)[:, None]
    seg = z[:, idx]  # (rows, n_seg, nperseg)
    t = np.arange(nperseg) - 0.5 * (nperseg - 1)
    # linear detrend of every segment (least squares)
    mean = seg.mean(axis=-1, keepdims=True)
    slope = (seg * t).sum(axis=-1, keepdims=True) / (t**2).sum()
    seg = seg - mean - slope * t
    X = np.fft.rfft(seg * win, axis=-1)[..., 1:]
    X *= math.sqrt(2.0 * dx / np.sum(win**2))
    n = np.fft.rfftfreq(nperseg, dx)[1:]
    return n, X


def band_average(n: np.ndarray, values: np.ndarray, lo: float, hi: float, fraction: int = 3,
                 n_ref: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Average ``values[..., k]`` over 1/``fraction``-octave bands inside ``[lo, hi]``.

    Returns the band centres (cycles/m), the band means (shape ``values.shape[:-1] +
    (n_bands,)``) and the number of frequencies per band.
    """
    sel = (n >= lo) & (n <= hi)
    k = np.round(fraction * np.log2(n[sel] / n_ref)).astype(int)
    centres, means, counts = [], [], []
    v = values[..., sel]
    for kk in np.unique(k):
        m = k == kk
        centres.append(n_ref * 2.0 ** (kk / fraction))
        means.append(v[..., m].mean(axis=-1))
        counts.append(int(m.sum()))
    return np.asarray(centres), np.stack(means, axis=-1), np.asarray(counts)


def coherence_std(gamma: np.ndarray, k_eff: float) -> np.ndarray:
    """Standard error of a real coherence estimate with ``k_eff`` independent averages.

    First-order delta method for the real part of the coherency (Bendat & Piersol,
    *Random Data*, ch. 9): ``(1 - gamma^2) / sqrt(2 K)``, floored at ``0.05 / sqrt(2K)``.
    """
    return np.maximum(1.0 - np.asarray(gamma) ** 2, 0.05) / math.sqrt(2.0 * k_eff)
