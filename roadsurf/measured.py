"""Statistics of a measured left/right profile pair: spectrum, class, IRI and coherence.

:func:`analyse_measured` turns two measured lines (:class:`roadsurf.Tracks`,
e.g. read by :func:`roadsurf.read_road` from an ERD file) into a
:class:`MeasuredRoad`: the mean 1/3-octave PSD over the band the pair resolves
(:func:`measured_psd`), the ISO 8608 class and IRI of each line, the HRI/MRI of
the pair and a coherence model fitted to the pair's Welch coherence in that
band. A generated pair with the same spectrum and fitted coherence is the
measured road's statistical twin. :func:`detrend_lines` removes each line's
grade and datum before a measured pair is used as a road.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .coherence import CoherenceFit, fit_coherence
from .iri import hri, iri, mri
from .psd import ISO_N0, Classification, TabulatedPSD, classify, estimate_psd
from .tracks import Tracks

__all__ = ["MeasuredRoad", "analyse_measured", "detrend_lines", "measured_psd"]

#: A drop of the 1/3-octave PSD by more than this factor from one band to the next
#: ends the measured content band (a road spectrum falls by ~1.6 per band for
#: w = 2; a synthesised pair's empty band above its n_max sits >= 1e6 lower).
_CLIFF = 1e-3
#: Below the largest band, a band more than 10 times BELOW the band above it ends the
#: content band (towards low n a road spectrum rises; a synthesised pair below its
#: n_min holds only window leakage, and a profiler's high-pass cut is not road either).
_CLIFF_LOW = 0.1


@dataclasses.dataclass(frozen=True, eq=False)
class MeasuredRoad:
    """A measured left/right profile pair and its statistics (:func:`analyse_measured`).

    Attributes
    ----------
    tracks : roadsurf.Tracks
        The pair as read (2 lines; ``y`` the file's offsets, m).
    psd : roadsurf.TabulatedPSD
        Mean of the two lines' Welch PSDs, 1/3-octave averaged, over the content
        band (``psd.band``), m^3.
    classification : tuple of roadsurf.Classification
        ISO 8608 class of each line (:func:`roadsurf.classify`).
    iri : ndarray, shape (2,)
        IRI of each line, m/km (:func:`roadsurf.iri`).
    hri, mri : float
        Half-car and mean roughness index of the pair, m/km.
    coherence : roadsurf.CoherenceFit
        Coherence model fitted to the pair's Welch coherence over ``psd.band``
        with weights from the model (:func:`_fit_measured_coherence`).
    separation : float
        Lateral distance between the lines, m.
    nperseg : int
        Welch segment length (samples) of the PSD and coherence estimates.
    """

    tracks: Tracks
    psd: TabulatedPSD
    classification: tuple[Classification, ...]
    iri: np.ndarray
    hri: float
    mri: float
    coherence: CoherenceFit
    separation: float
    nperseg: int


def _band_average(n: np.ndarray, gd: np.ndarray) -> tuple[np.ndarray, ...]:
    """1/3-octave band means: (effective n = geometric mean of the bins, mean gd,
    lowest bin, highest bin) per band holding at least one bin."""
    k = np.round(3.0 * np.log2(n / ISO_N0)).astype(int)
    out = [[], [], [], []]
    for band in np.unique(k):
        sel = k == band
        for lst, v in zip(out, (np.exp(np.mean(np.log(n[sel]))), np.mean(gd[sel]),
                                n[sel][0], n[sel][-1])):
            lst.append(v)
    return tuple(np.asarray(v) for v in out)


def measured_psd(x: Any, z: Any, nperseg: int) -> TabulatedPSD:
    """The spectrum of measured lines as a :class:`roadsurf.TabulatedPSD` over their content band.

    The Welch PSDs of the lines (:func:`roadsurf.estimate_psd`, segments of
    ``nperseg`` samples) are averaged, then averaged in 1/3-octave bands (the
    ISO 8608 practice; the table point of a band is the geometric mean of its
    bins). The content band starts at 4 frequency bins (below, the Hann main
    lobe and the per-segment detrend bias the estimate), or higher, at the
    lowest band below the largest one that is not 10 times below the band
    above it; it ends at 0.8 Nyquist or at the first band whose level drops
    below ``1e-3`` times the band before it (no road falls that fast: the pair
    has no content there, as above the ``n_max`` of a synthesised pair),
    whichever comes first.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Uniform positions, m.
    z : array_like, shape (n_lines, nx)
        Heights, m.
    nperseg : int
        Welch segment length, samples.

    Returns
    -------
    roadsurf.TabulatedPSD
        Band from the lowest bin of the first band kept to the last bin of the
        last band whose estimate is at least ``1e-3`` times that band's mean.

    Raises
    ------
    ValueError
        Fewer than 2 bands with content.
    """
    xa = np.asarray(x, dtype=float)
    zz = np.atleast_2d(np.asarray(z, dtype=float))
    ests = [estimate_psd(xa, zi, nperseg=nperseg) for zi in zz]
    n, gd = ests[0][0], np.mean([g for _, g in ests], axis=0)
    dx = (xa[-1] - xa[0]) / (xa.size - 1)
    keep = (n >= 4.0 / (nperseg * dx)) & (n <= 0.8 * 0.5 / dx) & (gd > 0)
    if np.count_nonzero(keep) < 2:
        keep[:] = False          # nothing resolved: refused below
    nb, gb, lo, hi = _band_average(n[keep], gd[keep])
    drop = np.flatnonzero(gb[1:] < _CLIFF * gb[:-1])
    last = int(drop[0]) if drop.size else nb.size - 1
    first = int(np.argmax(gb[:last + 1])) if nb.size else 0
    while first > 0 and gb[first - 1] >= _CLIFF_LOW * gb[first]:
        first -= 1
    if nb.size == 0 or last - first < 1:
        raise ValueError(f"the measured pair has fewer than 2 resolved 1/3-octave bands "
                         f"(length {xa[-1] - xa[0]:g} m, dx {dx:g} m): use a longer pair")
    # the band ends at the last bin of the last band still above the cliff
    nk, gk = n[keep], gd[keep]
    top = nk[(nk >= lo[last]) & (nk <= hi[last]) & (gk >= _CLIFF * gb[last])]
    return TabulatedPSD(nb[first:last + 1], gb[first:last + 1], n_min=float(lo[first]),
                           n_max=float(max(top[-1], nb[last])))


def analyse_measured(road: Tracks, *, model: str = "bessel") -> MeasuredRoad:
    """PSD, ISO class, IRI/HRI/MRI and fitted coherence of a measured pair.

    Parameters
    ----------
    road : roadsurf.Tracks
        Two lines (left/right profiles) at distinct offsets ``y``, m.
    model : str
        Coherence model fitted (:func:`roadsurf.coherence_models`).

    Notes
    -----
    Both Welch estimates use segments of the largest power of two <= nx/8
    samples (>= 15 averages). The coherence is fitted only over the content
    band of :func:`measured_psd`: where a pair has no power (above the
    ``n_max`` of a synthesised pair) the Welch coherence is that of the window
    leakage (~0.6 for an isotropic pair whose true coherence there is 0), and
    ``fit_coherence``'s default range (to 0.8 Nyquist) then reports
    max/rms errors near 0.9/0.6 for every model. Even in band, the fit's
    ``max_error``/``rms_error`` measure the Welch scatter (sigma ~
    ``1/sqrt(2 K)``), not the model error.

    Raises
    ------
    ValueError
        Not a two-line Tracks, coincident lines, or too short a pair.
    """
    if not isinstance(road, Tracks) or road.n_tracks != 2:
        got = f"{road.n_tracks} lines" if isinstance(road, Tracks) else type(road).__name__
        raise ValueError(f"road must be a measured left/right pair (Tracks with 2 lines); "
                         f"got {got}")
    sep = float(abs(road.y[1] - road.y[0]))
    if sep <= 0:
        raise ValueError(f"road: the two lines must be at different offsets; got {road.y}")
    nperseg = 2 ** math.floor(math.log2(max(road.nx // 8, 8)))
    psd = measured_psd(road.x, road.z, nperseg)
    fit = _fit_measured_coherence(road, sep, psd.band, nperseg, model)
    return MeasuredRoad(
        tracks=road, psd=psd,
        classification=tuple(classify(road.x, zi) for zi in road.z),
        iri=np.asarray(iri(road), dtype=float), hri=float(hri(road)),
        mri=float(mri(road)), coherence=fit, separation=sep, nperseg=nperseg)


def _fit_measured_coherence(road: Tracks, sep: float, band: tuple[float, float],
                            nperseg: int, model: str) -> CoherenceFit:
    """The coherence model fitted to a pair's Welch coherence over ``band``
    (:func:`roadsurf.fit_coherence` with ``measured=``: content bins only, weights
    from the model's coherence)."""
    return fit_coherence(b=sep, model=model, measured=(road.x, road.z[0], road.z[1]),
                            n=list(band), nperseg=nperseg)


def detrend_lines(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Each line of ``z`` minus its least-squares straight line in ``x``.

    The grade, datum and cross-fall of a measured file are not roughness: what
    is left is the road's profile about its trend (the Welch estimate of
    :func:`measured_psd` detrends each segment likewise).

    Parameters
    ----------
    x : ndarray, shape (nx,)
        Positions, m (at least two distinct values).
    z : ndarray, shape (n_lines, nx)
        Heights, m.

    Returns
    -------
    ndarray, shape (n_lines, nx)
        Heights about each line's trend, m.
    """
    xc = x - x.mean()
    slope = (z @ xc) / (xc @ xc)
    return z - z.mean(axis=1, keepdims=True) - slope[:, None] * xc[None, :]
