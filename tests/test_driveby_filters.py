"""The drive-by filters: the memoised Butterworth designs against the closed-form
response of a bilinear-transformed Butterworth filter, and column-wise filtering."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig

from vbi_backends.driveby import signals as sg

SEED = 20261222


def _prewarped(f: np.ndarray, fs: float) -> np.ndarray:
    """The analogue frequency the bilinear transform maps ``f`` to (rad, up to 2 fs)."""
    return np.tan(math.pi * f / fs)


@pytest.mark.parametrize("order", [2, 4])
def test_butterworth_sos_highpass_closed_form(order):
    """|H|^2 = 1 / (1 + (W_c / W)^(2N)), W = tan(pi f / fs): the exact response of the
    digital Butterworth high-pass; a cascade of 2-4 sections evaluated in double precision
    agrees to round-off (1e-10 relative, far above n eps)."""
    fs, fc = 200.0, 0.2
    sos = sg.butterworth_sos(order, fc, "highpass", fs)
    f = np.array([0.05, 0.2, 0.8, 5.0, 40.0])
    _, h = sig.sosfreqz(sos, worN=f, fs=fs)
    exact = 1.0 / (1.0 + (_prewarped(fc, fs) / _prewarped(f, fs)) ** (2 * order))
    np.testing.assert_allclose(np.abs(h) ** 2, exact, rtol=1e-10, atol=1e-14)


def test_butterworth_sos_bandpass_edges_and_copy():
    """Band-pass: half power at both (prewarped) corners, unit gain at their geometric
    centre in the prewarped variable; each call returns its own array (a caller that
    changes it does not change the next design)."""
    fs, lo, hi = 200.0, 3.0, 7.0
    sos = sg.butterworth_sos(4, (lo, hi), "bandpass", fs)
    w0 = math.atan(math.sqrt(_prewarped(lo, fs) * _prewarped(hi, fs))) * fs / math.pi
    _, h = sig.sosfreqz(sos, worN=[lo, hi, w0], fs=fs)
    np.testing.assert_allclose(np.abs(h) ** 2, [0.5, 0.5, 1.0], rtol=1e-9)
    sos[:] = 0.0
    again = sg.butterworth_sos(4, [lo, hi], "bandpass", fs)
    _, h2 = sig.sosfreqz(again, worN=[w0], fs=fs)
    assert abs(abs(h2[0]) - 1.0) < 1e-9


def test_band_pass_filters_columns_apart():
    """A column's band-pass does not depend on the other columns of the call (each
    column its own recursion: equal to round-off, 1e-12 of the signal's scale)."""
    rng = np.random.default_rng(SEED)
    x = rng.standard_normal((2000, 4))
    both = sg.band_pass(x, 0.005, (3.0, 7.0))
    for j in range(x.shape[1]):
        alone = sg.band_pass(x[:, j], 0.005, (3.0, 7.0))
        np.testing.assert_allclose(both[:, j], alone, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="band must be"):
        sg.band_pass(x, 0.005, (7.0, 3.0))
