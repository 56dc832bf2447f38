"""Harmonic superposition of 1D road profiles: cosines with random phases at
frequencies jittered inside log-spaced bins (``method="harmonic"`` of
:func:`roadsurf.profile`). Numba kernel at module level with ``cache=True``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..progress import Progress, chunk_size
from ..psd import RoadPSD
from .fft1d import FFT_PAD_CYCLES

__all__ = ["HARMONICS_PER_OCTAVE", "harmonic_bins", "harmonic_bytes", "harmonic_synthesize"]

#: Log-spaced harmonics per octave of ``method="harmonic"`` (see :func:`harmonic_bins`).
HARMONICS_PER_OCTAVE = 128


@njit(cache=True, nogil=True)
def _harmonic_table(dx: float, w: np.ndarray, b: int, er: np.ndarray,
                    ei: np.ndarray) -> None:  # pragma: no cover - compiled
    """``er[k, j] + 1j ei[k, j] = exp(1j w_k j dx)``: the offsets inside a block."""
    for k in range(w.size):
        for j in range(b):
            a = w[k] * (j * dx)
            er[k, j] = np.cos(a)
            ei[k, j] = np.sin(a)


@njit(cache=True, nogil=True)
def _harmonic_blocks(x0: float, dx: float, w: np.ndarray, cr: np.ndarray, ci: np.ndarray,
                     er: np.ndarray, ei: np.ndarray, s0: int, s1: int,
                     out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Blocks ``s0 <= s < s1`` of ``out[i] = sum_k Re(c_k exp(1j w_k (x0 + i dx)))``.

    ``exp(1j w (x_s + j dx)) = exp(1j w x_s) exp(1j w j dx)``: one (cos, sin) per
    harmonic and block start plus the table ``E[k, j]`` (:func:`_harmonic_table`)
    for the offsets inside a block of ``b = E.shape[1]`` samples, so the inner loop
    over ``j`` is a multiply-add that vectorises. Plain IEEE arithmetic, one
    thread; every sample is computed by the same operations whatever blocks a
    call covers, so the result does not depend on how the blocks are split.
    """
    nx = out.size
    m = w.size
    b = er.shape[1]
    for s in range(s0, s1):
        i0 = s * b
        jmax = min(b, nx - i0)
        xs = x0 + i0 * dx
        for k in range(m):
            a = w[k] * xs
            cs = np.cos(a)
            sn = np.sin(a)
            pr = cr[k] * cs - ci[k] * sn
            pim = cr[k] * sn + ci[k] * cs
            for j in range(jmax):
                out[i0 + j] += pr * er[k, j] - pim * ei[k, j]


def _uniform_sum(x0: float, dx: float, w: np.ndarray, c: np.ndarray, nx: int) -> np.ndarray:
    """The block kernel over ``nx`` uniform samples, in chunks of about
    :data:`roadsurf.progress.CHUNK_SECONDS` (progress and Ctrl-C between chunks)."""
    b = max(1, math.isqrt(nx))
    er = np.empty((w.size, b))
    ei = np.empty((w.size, b))
    wc = np.ascontiguousarray(w)
    _harmonic_table(dx, wc, b, er, ei)
    cr, ci = np.ascontiguousarray(c.real), np.ascontiguousarray(c.imag)
    out = np.zeros(nx)
    nb = (nx + b - 1) // b
    step = chunk_size(4.0 * b * w.size)
    report = Progress("harmonic profile", nb)
    try:
        for s0 in range(0, nb, step):
            _harmonic_blocks(x0, dx, wc, cr, ci, er, ei, s0, min(nb, s0 + step), out)
            report.update(min(nb, s0 + step))
    finally:
        report.close()
    return out


def harmonic_synthesize(x: np.ndarray, freqs: np.ndarray, coefficients: np.ndarray,
                        chunk: int = 4_000_000) -> np.ndarray:
    """``z(x) = sum_k Re(c_k exp(2j pi f_k x))`` by direct summation.

    For uniformly spaced ``x`` (every generated profile) a numba kernel uses
    ``exp(2j pi f (x_s + j dx)) = exp(2j pi f x_s) exp(2j pi f j dx)`` over
    blocks of ``B ~ sqrt(nx)`` samples: ``(nx/B + B) m`` cosines and sines
    instead of ``nx m``, and a vectorised multiply-add inner loop
    (deterministic, single thread), run in chunks of blocks of about 0.2 s
    (:mod:`roadsurf.progress`: progress lines, and Ctrl-C seen between chunks;
    the result does not depend on the chunks). Other ``x`` are summed with numpy in
    chunks of ``cos`` evaluations.

    Parameters
    ----------
    x : ndarray, shape (nx,)
        Positions, m.
    freqs : ndarray, shape (m,)
        Frequencies, cycles/m.
    coefficients : ndarray of complex, shape (m,)
        Complex amplitudes, m.
    chunk : int
        Non-uniform ``x`` only: maximum number of ``cos`` values held at once.

    Returns
    -------
    ndarray, shape (nx,)
    """
    x = np.asarray(x, dtype=float)
    c = np.asarray(coefficients, dtype=complex)
    w = 2.0 * np.pi * np.asarray(freqs, dtype=float)
    nx = x.size
    if nx == 0 or w.size == 0:
        return np.zeros(nx)
    d = np.diff(x)
    dx = float((x[-1] - x[0]) / (nx - 1)) if nx > 1 else 0.0
    if nx > 1 and np.all(np.abs(d - dx) <= 1e-9 * abs(dx)):
        return _uniform_sum(float(x[0]), dx, w, c, nx)
    amp, ph = np.abs(c), np.angle(c)
    out = np.empty(nx)
    rows = max(1, chunk // w.size)
    for s in range(0, nx, rows):
        arg = np.multiply.outer(x[s:s + rows], w)
        arg += ph
        np.cos(arg, out=arg)
        out[s:s + rows] = arg @ amp
    return out


def harmonic_bins(psd: RoadPSD, length: float, n_harmonics: int | None = None) -> np.ndarray:
    """Bin edges of ``method="harmonic"`` over ``[n_min, n_max]``, cycles/m.

    Default (``n_harmonics=None``), "log, then linear": bins of constant
    relative width ``2**(1/HARMONICS_PER_OCTAVE) - 1`` (0.54 %) from ``n_min``
    up to the frequency where that width reaches ``dn = 1 / (length + 8 /
    n_min)`` (the resolution of the FFT method's grid for the same profile),
    then bins of constant width ``dn`` up to ``n_max``. Reasons: log bins
    resolve the low end, where a ``w = 2`` road carries its variance, with few
    harmonics (a linear grid fine enough there would need ~``n_max/n_min``
    times more); the linear cap keeps at least one harmonic per ``1/length``
    at short wavelengths, so a single realisation is not a sparse line
    spectrum (few-tone beats) and its PSD estimates scatter like those of the
    FFT method. About 3 500 harmonics for a 400 m ISO profile.

    With ``n_harmonics`` given: ``n_harmonics`` purely log-spaced bins.

    Returns
    -------
    ndarray, shape (m + 1,)
    """
    lo, hi = psd.band
    if n_harmonics is not None:
        return np.geomspace(lo, hi, int(n_harmonics) + 1)
    r = 2.0 ** (1.0 / HARMONICS_PER_OCTAVE)
    dn = 1.0 / (length + FFT_PAD_CYCLES / lo)
    n_star = min(max(dn / (r - 1.0), lo), hi)
    n_log = max(math.ceil(math.log(n_star / lo) / math.log(r)), 0)
    log_edges = lo * r ** np.arange(n_log + 1)
    top = log_edges[-1]
    if top >= hi:
        return np.append(log_edges[log_edges < hi], hi)
    n_lin = max(math.ceil((hi - top) / dn), 1)
    return np.concatenate([log_edges, np.linspace(top, hi, n_lin + 1)[1:]])


def harmonic_bytes(psd: RoadPSD, length: float, dx: float,
                   n_harmonics: int | None = None) -> tuple[float, float]:
    """Estimated peak bytes and output points of ``profile(..., method="harmonic")``.

    For ``nx = round(length / dx) + 1`` samples and ``m`` harmonics
    (:func:`harmonic_bins`): the kernel's table of ``(cos, sin)`` of the
    offsets inside a block, ``2 m B`` doubles with ``B = isqrt(nx)`` (the
    dominant term for long roads: 6.4 GB for 100 km at 5 cm, m = 2.8e5), the
    positions, the output and the returned copy (``3 nx`` doubles) and the
    per-harmonic arrays (about 10 doubles per harmonic). ``length`` and
    ``dx`` must be valid (checked by the caller).
    """
    nx = round(float(length) / float(dx)) + 1
    m = harmonic_bins(psd, (nx - 1) * float(dx), n_harmonics).size - 1
    b = max(1, math.isqrt(nx))
    return 16.0 * m * b + 24.0 * nx + 80.0 * m, float(nx)
