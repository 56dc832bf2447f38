"""Tests of roadsurf.psd (the lead's module): class values, closed-form variances vs
quadrature, TabulatedPSD interpolation, estimate_psd scaling, classify, bad input."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest
from scipy import integrate

import roadsurf as rs
from roadsurf.psd import octave_average


def quad_variance(psd: rs.RoadPSD, lo: float, hi: float, points=()) -> float:
    """Independent reference: adaptive quadrature of psd(n) in n (break points given)."""
    pts = sorted(p for p in points if lo < p < hi)
    edges = [lo, *pts, hi]
    return sum(integrate.quad(lambda n: float(psd(n)), a, b, epsabs=0, epsrel=1e-12,
                              limit=200)[0] for a, b in itertools.pairwise(edges))


# ----------------------------------------------------------------------------
# ISO 8608 classes
# ----------------------------------------------------------------------------

def test_class_values_are_geometric_means_of_the_bands():
    bounds = 8e-6 * 4.0 ** np.arange(9)  # 8, 32, 128, ... e-6 m^3
    for k, c in enumerate("ABCDEFGH"):
        assert rs.ISO_CLASSES[c] == pytest.approx(math.sqrt(bounds[k] * bounds[k + 1]),
                                                  rel=1e-15)
        p = rs.ISO8608(c)
        assert p.gd0 == rs.ISO_CLASSES[c] and p.road_class == c and p.w == 2.0
        assert rs.ISO8608(c.lower()).gd0 == p.gd0  # case-insensitive
        # the class band is [bounds[k], bounds[k+1]): boundaries resolve upwards
        assert rs.iso_class(bounds[k + 1] * (1 - 1e-9)) == c
        assert rs.iso_class(bounds[k] * (1 + 1e-9)) == c
    assert rs.ISO_CLASSES["A"] == 16e-6 and rs.ISO_CLASSES["H"] == pytest.approx(262144e-6)
    assert rs.iso_class(1e-9) == "A" and rs.iso_class(1.0) == "H"  # clipped at the ends
    assert rs.ISO_BAND == (0.011, 2.83) and rs.ISO_N0 == 0.1


def test_iso_psd_values_and_band():
    p = rs.ISO8608(gd0=1e-4, w=2.5, n_min=0.02, n_max=2.0)
    n = np.array([0.01, 0.02, 0.1, 0.5, 2.0, 2.1])
    expected = np.where((n >= 0.02) & (n <= 2.0), 1e-4 * (n / 0.1) ** -2.5, 0.0)
    np.testing.assert_allclose(p(n), expected, rtol=1e-15)
    with pytest.raises(ValueError, match="n must be >= 0"):  # one-sided: no even extension
        p(-0.5)
    assert p(0.1) == pytest.approx(1e-4, rel=1e-15)
    assert p.power_law() == pytest.approx((1e-4 * 0.1**2.5, 2.5))
    assert p(np.zeros((2, 3))).shape == (2, 3)


# ----------------------------------------------------------------------------
# Variances: closed forms vs quadrature (quad relative accuracy ~1e-12)
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("psd,breaks", [
    (rs.ISO8608("C"), ()),
    (rs.ISO8608(gd0=3e-5, w=3.1, n_min=0.05, n_max=10.0), ()),
    (rs.TwoSlopePSD(road_class="B", w1=2.5, w2=1.5), (0.1,)),
    (rs.TwoSlopePSD(gd0=1e-4, w1=1.0, w2=3.0, n0=0.3), (0.3,)),  # w = 1: log piece
    (rs.TabulatedPSD([0.02, 0.1, 0.5, 2.0], [1e-3, 2e-4, 1e-5, 1e-6], n_min=0.011,
                     n_max=2.83), (0.02, 0.1, 0.5, 2.0)),
    (rs.TabulatedPSD([0.05, 0.2, 1.0], [1e-4, 5e-6, 5e-6]), (0.2,)),  # flat piece
], ids=["iso-C", "iso-w3.1", "two-slope", "two-slope-w1", "tabulated", "tabulated-flat"])
def test_closed_form_variance_matches_quadrature(psd, breaks):
    lo, hi = psd.band
    tol = 1e-9  # quadrature ~1e-12 plus closed-form rounding
    assert psd.variance() == pytest.approx(quad_variance(psd, lo, hi, breaks), rel=tol)
    # sub-bands, including ones straddling the knots and partly outside the band
    for a, b in [(lo * 1.7, hi / 3.0), (0.0, 0.1), (0.09, 0.31), (hi / 2, 10 * hi)]:
        a2, b2 = max(a, lo), min(b, hi)
        ref = quad_variance(psd, a2, b2, breaks) if a2 < b2 else 0.0
        assert psd.variance(a, b) == pytest.approx(ref, rel=tol, abs=1e-18)
    # the base class's own quadrature agrees (the derivation used for new subclasses)
    assert rs.RoadPSD.variance(psd) == pytest.approx(psd.variance(), rel=1e-9)
    assert psd.rms() == pytest.approx(math.sqrt(psd.variance()))
    with pytest.raises(ValueError, match="n_min must be <= n_max"):  # inverted: a mistake
        psd.variance(hi, lo)


def test_iso_variance_closed_form_value():
    # int_{n1}^{n2} C n^-2 dn = C (1/n1 - 1/n2), C = gd0 n0^2
    p = rs.ISO8608("C")
    assert p.variance() == pytest.approx(256e-6 * 0.01 * (1 / 0.011 - 1 / 2.83), rel=1e-14)
    assert rs.ISO8608("C", n_min=0.0).variance() == math.inf


def test_two_slope_matches_iso_when_slopes_equal():
    a = rs.TwoSlopePSD(gd0=2e-4, w1=2.0, w2=2.0)
    b = rs.ISO8608(gd0=2e-4, w=2.0)
    n = np.geomspace(0.011, 2.83, 50)
    np.testing.assert_allclose(a(n), b(n), rtol=1e-14)
    assert a.variance() == pytest.approx(b.variance(), rel=1e-14)
    assert a.power_law() == pytest.approx(b.power_law())
    two = rs.TwoSlopePSD(gd0=2e-4, w1=3.0, w2=1.5)
    assert two.power_law() is None
    assert two(0.05) == pytest.approx(2e-4 * 0.5**-3.0) and two(0.4) == pytest.approx(
        2e-4 * 4.0**-1.5)


# ----------------------------------------------------------------------------
# TabulatedPSD interpolation
# ----------------------------------------------------------------------------

def test_tabulated_log_log_interpolation():
    n = np.array([0.02, 0.1, 0.5, 2.0])
    g = np.array([1e-3, 2e-4, 1e-5, 1e-6])
    t = rs.TabulatedPSD(n, g, n_min=0.01, n_max=4.0)
    np.testing.assert_allclose(t(n), g, rtol=1e-13)  # exact at the knots
    # geometric midpoint of a segment -> geometric mean of the values (linear in log-log)
    mid = np.sqrt(n[:-1] * n[1:])
    np.testing.assert_allclose(t(mid), np.sqrt(g[:-1] * g[1:]), rtol=1e-13)
    # extrapolation inside the band continues the end segments' slopes
    s0 = math.log(g[1] / g[0]) / math.log(n[1] / n[0])
    assert t(0.01) == pytest.approx(g[0] * (0.01 / 0.02) ** s0, rel=1e-13)
    s1 = math.log(g[-1] / g[-2]) / math.log(n[-1] / n[-2])
    assert t(4.0) == pytest.approx(g[-1] * 2.0**s1, rel=1e-13)
    assert t(4.1) == 0.0 and t(0.009) == 0.0
    # a table sampled from a power law reproduces it everywhere
    iso = rs.ISO8608("D")
    nt = np.geomspace(0.011, 2.83, 7)
    tab = rs.TabulatedPSD(nt, iso(nt))
    nn = np.geomspace(0.011, 2.83, 101)
    np.testing.assert_allclose(tab(nn), iso(nn), rtol=1e-12)
    assert tab.variance() == pytest.approx(iso.variance(), rel=1e-12)


def test_to_dict_round_trip_and_with_band():
    for p in (rs.ISO8608("E", w=2.2), rs.TwoSlopePSD(road_class="A"),
              rs.TabulatedPSD([0.1, 1.0], [1e-5, 1e-7])):
        q = rs.psd_from_dict(p.to_dict())
        assert q == p and type(q) is type(p)
        r = p.with_band(0.2, 0.8)
        assert r.band == (0.2, 0.8)
        assert r(0.5) == pytest.approx(p(0.5)) and r(0.1) == 0.0


# ----------------------------------------------------------------------------
# estimate_psd and classify
# ----------------------------------------------------------------------------

def test_estimate_psd_integrates_to_variance_of_a_sinusoid():
    # a cos(2 pi f x) with an integer number of cycles per Hann segment: the one-sided
    # Welch density integrates exactly to a^2 / 2 (Hann-weighted mean of cos^2 = 1/2)
    dx, nper = 0.05, 1024
    x = np.arange(8 * nper) * dx
    f = 40 / (nper * dx)
    z = 0.003 * np.cos(2 * np.pi * f * x + 0.4)
    n, gd = rs.estimate_psd(x, z, nperseg=nper, detrend=False)
    assert np.sum(gd) * (n[1] - n[0]) == pytest.approx(0.003**2 / 2, rel=1e-9)
    assert n[np.argmax(gd)] == pytest.approx(f)
    # and detrending does not change a zero-mean whole-cycle sinusoid much
    n2, gd2 = rs.estimate_psd(x, z, nperseg=nper)
    assert np.sum(gd2) * (n2[1] - n2[0]) == pytest.approx(0.003**2 / 2, rel=1e-3)


def test_estimate_psd_white_noise_level(rng):
    # white noise of variance s2 sampled at dx: one-sided level 2 s2 dx, integral s2.
    # Welch average of K = 2*64 - 1 = 127 Hann segments, 513 bins: the integral has
    # relative std ~ sqrt(2/N) = 0.4 % (N = 2^17 samples); 5 sigma = 2 %
    dx, s = 0.1, 0.002
    z = rng.normal(0.0, s, 2**17)
    x = np.arange(z.size) * dx
    n, gd = rs.estimate_psd(x, z, nperseg=1024, detrend=False)
    assert np.sum(gd) * (n[1] - n[0]) == pytest.approx(s**2, rel=0.02)
    assert np.median(gd) == pytest.approx(2 * s**2 * dx, rel=0.05)  # median of 512 bins


def test_classify_an_exact_power_law_record():
    # a deterministic record with the exact w = 2.4 spectrum in every bin (unit-modulus
    # random phases on a grid of whole cycles): classify recovers gd0 and w
    gd0, w, dx, nx = 3e-4, 2.4, 0.05, 2**16
    df = 1 / (nx * dx)
    n = np.arange(1, nx // 2) * df
    gd = gd0 * (n / 0.1) ** -w
    rng = np.random.default_rng(4)
    coef = np.sqrt(2 * gd * df) * np.exp(2j * np.pi * rng.random(n.size))
    spec = np.concatenate([[0], coef / 2, [0]])
    z = np.fft.irfft(spec, n=nx, norm="forward")
    c = rs.classify(np.arange(nx) * dx, z)
    assert c.w == pytest.approx(w, abs=0.05)  # Hann leakage of a steep spectrum ~ 1 %
    assert c.gd0 == pytest.approx(gd0, rel=0.05)
    assert c.road_class == rs.iso_class(gd0) == "C"
    assert c.psd().gd0 == c.gd0
    _nb, gb = octave_average(np.array([0.1, 0.1001, 0.2]), np.array([1.0, 3.0, 5.0]))
    np.testing.assert_allclose(gb, [2.0, 5.0])


# ----------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("make,match", [
    (lambda: rs.ISO8608("Z"), "road_class must be one of A, B"),
    (lambda: rs.ISO8608("C", gd0=1e-4), "give exactly one of road_class"),
    (lambda: rs.ISO8608(), "give exactly one of road_class"),
    (lambda: rs.ISO8608("C", w=1.0), "w must be > 1"),
    (lambda: rs.ISO8608("C", w=0.5), "w must be > 1"),
    (lambda: rs.ISO8608(gd0=-1e-4), "gd0 must be > 0"),
    (lambda: rs.ISO8608("C", n_min=0.5, n_max=0.5), "n_min must be < n_max"),
    (lambda: rs.ISO8608("C", n_min=3.0), "n_min must be < n_max"),
    (lambda: rs.ISO8608("C", n_min=-0.1), "n_min must be >= 0"),
    (lambda: rs.ISO8608("C", n_max=math.nan), "n_max must be a finite"),
    (lambda: rs.TwoSlopePSD(), "give exactly one of road_class"),
    (lambda: rs.TwoSlopePSD(road_class="C", n_min=1.0, n_max=0.1), "n_min must be < n_max"),
    (lambda: rs.TabulatedPSD([0.1, 0.05], [1e-5, 1e-6]), "n must be strictly increasing"),
    (lambda: rs.TabulatedPSD([0.1, 0.2], [1e-5, -1e-6]), "gd must be positive"),
    (lambda: rs.TabulatedPSD([0.1], [1e-5]), "same length >= 2"),
    (lambda: rs.psd_from_dict({"type": "Foo"}), "type must be one of"),
])
def test_bad_spectrum_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_estimate_input():
    x = np.arange(100) * 0.1
    z = np.zeros(100)
    with pytest.raises(ValueError, match="x must be strictly increasing"):
        rs.estimate_psd(x[::-1], z)
    xb = x.copy()
    xb[50] += 0.03
    with pytest.raises(ValueError, match="x must be uniformly spaced"):
        rs.estimate_psd(xb, z)
    with pytest.raises(ValueError, match="same shape"):
        rs.estimate_psd(x, z[:-1])
    with pytest.raises(ValueError, match="at least 16 samples"):
        rs.estimate_psd(x[:8], z[:8])
    with pytest.raises(ValueError, match="nperseg must be an integer"):
        rs.estimate_psd(x, z, nperseg=4)
    with pytest.raises(ValueError, match="detrend must be"):
        rs.estimate_psd(x, z, detrend="quadratic")
    with pytest.raises(ValueError, match="finite"):
        rs.estimate_psd(x, np.full(100, np.nan))
    with pytest.raises(ValueError, match="too short or too coarse to classify"):
        rs.classify(np.arange(32) * 0.1, np.sin(np.arange(32.0)))


def test_two_slope_unbounded_variances():
    # int_0 n^-w dn diverges for w >= 1 (w = 1 used to divide by zero); converges for w < 1
    assert rs.TwoSlopePSD(gd0=1e-4, w1=1.0, w2=2.0, n_min=0.0).variance() == math.inf
    assert rs.TwoSlopePSD(gd0=1e-4, w1=2.0, w2=1.0, n_max=math.inf).variance() == math.inf
    p = rs.TwoSlopePSD(gd0=1e-4, w1=0.5, w2=2.0, n_min=0.0, n_max=math.inf)
    # closed form: gd0 n0 [1/(1 - w1) + 1/(w2 - 1)]
    assert p.variance() == pytest.approx(1e-4 * 0.1 * (1 / 0.5 + 1 / 1.0), rel=1e-14)


# ----------------------------------------------------------------------------
# Issue 12, item 4: the spectrum contract (one required method, optional exact pieces)
# ----------------------------------------------------------------------------

class _Smooth(rs.RoadPSD):
    """User spectrum overriding ONLY _shape (von Karman-like, rolls off below nc)."""

    def __init__(self, gd0=256e-6, nc=0.05, n_min=0.011, n_max=2.83):
        self.gd0, self.nc = gd0, nc
        self._set_band(n_min, n_max)

    def _shape(self, n):
        return self.gd0 * (0.1**2 + self.nc**2) / (n**2 + self.nc**2)


def test_user_subclass_needs_only_shape():
    p = _Smooth()
    assert p.segments() is None and p.kinks().size == 0 and p.power_law() is None
    # with_band: a copy with the new band (was: psd_from_dict refused the type)
    q = p.with_band(0.02, 2.0)
    assert type(q) is _Smooth and q.band == (0.02, 2.0) and p.band == (0.011, 2.83)
    assert q(0.5) == p(0.5) and q(0.015) == 0.0
    # equality / hash from type and attributes, no serialisation
    assert p == _Smooth() and hash(p) == hash(_Smooth()) and p != q and p != _Smooth(nc=0.06)
    assert p != rs.ISO8608("C") and len({p, _Smooth(), q}) == 2
    assert "_Smooth(gd0=0.000256, nc=0.05" in repr(p)


def test_user_subclass_to_dict_reads_back_as_tabulated():
    p = _Smooth()
    d = p.to_dict()
    assert d["type"] == "TabulatedPSD" and d["source"].endswith("_Smooth")
    back = rs.psd_from_dict(json.loads(json.dumps(d)))
    assert isinstance(back, rs.TabulatedPSD) and back.band == p.band
    n = np.geomspace(0.011, 2.83, 3001)
    # log-log table of 1025 knots: interpolation error (d ln n)^2 / 8 * |d2 ln Gd| <= 4e-6
    np.testing.assert_allclose(back(n), p(n), rtol=1e-5)
    assert back.variance() == pytest.approx(quad_variance(p, 0.011, 2.83), rel=1e-5)


def test_tabulation_is_built_once_and_follows_mutation():
    p = _Smooth()
    calls = []
    shape = p._shape

    def counting(n):
        calls.append(n.size)
        return shape(n)

    p._shape = counting  # an attribute: part of the state, compared by identity
    t1 = p.piecewise()
    n_calls = len(calls)
    assert p.piecewise() is t1 and len(calls) == n_calls  # cached on the instance
    assert not t1.exact and t1.knots[0] == p.n_min and t1.knots[-1] == p.n_max
    # the pieces reproduce _shape at their knots and between them (rtol TABULATION_RTOL)
    mid = np.sqrt(t1.knots[:-1] * t1.knots[1:])
    np.testing.assert_allclose(t1.c * mid ** -t1.w, shape(mid), rtol=rs.psd.TABULATION_RTOL)
    p.gd0 = 2 * p.gd0  # a changed attribute is a different spectrum: rebuilt
    t2 = p.piecewise()
    assert t2 is not t1
    np.testing.assert_allclose(t2.c, 2 * t1.c, rtol=1e-12)


@dataclasses.dataclass
class _DataSmooth(rs.RoadPSD):
    """_Smooth written as a dataclass (a user's natural form of a parametric spectrum)."""

    gd0: float = 256e-6
    nc: float = 0.05

    def __post_init__(self):
        self._set_band(0.011, 2.83)

    def _shape(self, n):
        return self.gd0 * (0.1**2 + self.nc**2) / (n**2 + self.nc**2)


@dataclasses.dataclass(frozen=True)
class _FrozenSmooth(rs.RoadPSD):
    """The same, frozen: its band is set in __post_init__ too."""

    gd0: float = 256e-6
    nc: float = 0.05

    __post_init__ = _DataSmooth.__post_init__
    _shape = _DataSmooth._shape


def test_dataclass_spectrum_keeps_value_equality_and_runs_every_cached_path():
    # @dataclass drops the hash of a class with an __eq__ of its own making: before, every
    # cache keyed by the spectrum failed with "unhashable type" (tracks, surfaces)
    p, f, ref = _DataSmooth(), _FrozenSmooth(), _Smooth()
    assert p == _DataSmooth() and hash(p) == hash(_DataSmooth()) and p != _DataSmooth(nc=0.06)
    assert p != ref and f.band == (0.011, 2.83) and f.with_band(0.02, 2.0).band == (0.02, 2.0)
    assert len({p, _DataSmooth(), f, ref}) == 3
    # same _shape and band as _Smooth: the same code path gives the same bits (one machine)
    for q, cohs in ((p, ("isotropic", "surface")), (f, ("isotropic",))):
        for coh in cohs:
            a = rs.tracks(q, [-0.9, 0.9], 30.0, 0.05, coherence=coh, seed=3)
            b = rs.tracks(ref, [-0.9, 0.9], 30.0, 0.05, coherence=coh, seed=3)
            np.testing.assert_array_equal(a.z, b.z)
    np.testing.assert_array_equal(
        rs.surface_strip(p, [-0.9, 0.9], 20.0, 0.05, half_width=0.15, seed=3).z,
        rs.surface_strip(ref, [-0.9, 0.9], 20.0, 0.05, half_width=0.15, seed=3).z)
    assert rs.surface(p, 10.0, 1.0, 0.1, seed=3).z.shape == (11, 101)   # cached FFT plans
    # a changed field is another spectrum: nothing cached under the old value is reused
    # (coherence depends on the shape; the strip factors are keyed by psd.state_key())
    g = _DataSmooth()
    rs.surface_strip(g, [-0.9, 0.9], 10.0, 0.05, half_width=0.15, seed=3)
    g.nc = 0.2
    np.testing.assert_array_equal(
        rs.surface_strip(g, [-0.9, 0.9], 10.0, 0.05, half_width=0.15, seed=3).z,
        rs.surface_strip(_DataSmooth(nc=0.2), [-0.9, 0.9], 10.0, 0.05, half_width=0.15,
                         seed=3).z)
    # and the entry taken before the change is evicted like any other (the strip cache
    # holds 4: five more strips push it out; a key holding the spectrum itself changed
    # its hash with the field and raised KeyError here)
    for length in (5.0, 6.0, 7.0, 8.0, 9.0):
        rs.surface_strip(g, [-0.9, 0.9], length, 0.05, half_width=0.15, seed=3)


def test_builtin_segments_are_exact():
    cases = [rs.ISO8608("C"), rs.TwoSlopePSD(road_class="B", w1=2.5, w2=1.6),
             rs.TwoSlopePSD(road_class="B", n0=0.005), rs.TabulatedPSD(
                 [0.02, 0.1, 0.5, 1.0], [1e-3, 2e-5, 1e-6, 4e-7], n_min=0.011, n_max=2.83)]
    for psd in cases:
        seg = psd.segments()
        assert seg.exact and seg.knots[0] == psd.n_min and seg.knots[-1] == psd.n_max
        for a, b, c, w in zip(seg.knots[:-1], seg.knots[1:], seg.c, seg.w):
            n = np.geomspace(a, b, 7)
            np.testing.assert_allclose(psd(n), c * n ** -w, rtol=1e-12)
    assert cases[1].kinks().tolist() == [0.1] and cases[2].kinks().size == 0
    assert cases[2].power_law() is not None  # n0 below the band: one power law
    # the end segments are extrapolated with the same slope: 0.02 and 1.0 are no kinks
    assert cases[3].kinks().tolist() == [0.1, 0.5]
    unb = rs.TwoSlopePSD(road_class="C", n_min=0.0, n_max=math.inf).segments()
    assert unb.knots.tolist() == [0.0, 0.1, math.inf]


def test_bin_variances_of_a_user_spectrum_match_quadrature():
    from roadsurf.profiles import bin_variances

    p = _Smooth()
    edges = np.concatenate([[0.005], np.geomspace(0.011, 2.83, 40), [3.0]])
    v = bin_variances(p, edges)
    ref = [quad_variance(p, max(a, 0.011), min(b, 2.83)) if b > 0.011 and a < 2.83 else 0.0
           for a, b in itertools.pairwise(edges)]
    # Gauss-Legendre in ln n on panels <= 0.05 wide: rounding-level for a smooth Gd
    np.testing.assert_allclose(v, ref, rtol=1e-11, atol=0)


def test_psd_from_dict_bad_keys_are_value_errors():
    with pytest.raises(ValueError, match="invalid keys for type 'ISO8608'"):
        rs.psd_from_dict({"type": "ISO8608", "gd0": 1e-4, "colour": "red"})
    with pytest.raises(ValueError, match="psd must be a dict"):
        rs.psd_from_dict("ISO8608")
    with pytest.raises(ValueError, match="_shape must be finite and > 0"):
        class Bad(_Smooth):
            def _shape(self, n):
                return np.where(n > 1.0, 0.0, 1e-4)
        Bad().piecewise()
