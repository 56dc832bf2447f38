"""Tests of roadsurf.profiles: variance and ensemble PSD vs theory, classification,
fft vs harmonic equivalence, reproducibility, the public FFT building blocks, bad input.

Statistical references used below (stated once, used with 4-5 sigma margins):

* Ensemble variance. The estimator is ``V = mean over M realisations and nx samples
  of z**2`` (the ensemble mean is zero, so no mean is removed; removing each
  profile's own mean would bias V low by the variance of the spatial mean). For a
  Gaussian process with covariance ``R``, ``var(V) = 2 sum_{i,j} R(x_i - x_j)**2 /
  (M nx**2)``, i.e. ``V`` has relative std ``sqrt(2/M_eff)`` with
  ``M_eff = M nx**2 sigma**4 / sum_ij R_ij**2`` (independent samples per profile ~
  length / correlation length). Random-phase (deterministic-amplitude) profiles
  have no amplitude randomness and a smaller variance, so the Gaussian value is a
  conservative bound for them.
* Ensemble PSD. A Welch estimate with K 50 %-overlapping Hann segments has, per
  frequency bin, relative std ~ sqrt((1 + 2 c**2)/K) with c**2 = 0.028 for the Hann
  window (Welch 1967), i.e. about 1/sqrt(K); averaging M independent realisations
  gives ~ 1.03/sqrt(M K). Its expectation is NOT Gd(n) but the window-smoothed
  (and detrending-projected) spectrum, exactly ``E[P(f)] = 2 dx / sum(h**2) *
  v^H C v`` with ``v = P_detrend (h * exp(-2j pi f x))`` and C the covariance
  matrix of the segment; we compute it from the closed-form correlation function
  of the band-limited w = 2 spectrum (sine integrals), independently of the
  generators, and compare with the ensemble average.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import linalg, signal, special, stats

import roadsurf as rs
from roadsurf.checks import as_generator
from roadsurf.profiles import (
    FFT_PAD_CYCLES,
    Profile,
    bin_variances,
    fft_grid,
    fft_synthesize,
    harmonic_bins,
    harmonic_synthesize,
    profile,
    spectral_noise,
)

PSD_C = rs.ISO8608("C")
LENGTH, DX, NPERSEG = 409.5, 0.1, 512  # nx = 4096; K = (4096 - 512)/256 + 1 = 15 segments
M = {"fft": 80, "harmonic": 80}  # realisations per ensemble


def r_true(psd: rs.ISO8608, tau: np.ndarray) -> np.ndarray:
    """Correlation R(tau) = int_{n_min}^{n_max} C n**-2 cos(2 pi n tau) dn, closed form (w = 2).

    Antiderivative of n**-2 cos(a n): -cos(a n)/n - a Si(a n).
    """
    c, w = psd.power_law()
    assert w == 2.0
    lo, hi = psd.band
    a = 2 * np.pi * np.abs(np.asarray(tau, dtype=float))
    si_hi, si_lo = special.sici(a * hi)[0], special.sici(a * lo)[0]
    r = c * ((np.cos(a * lo) / lo - np.cos(a * hi) / hi) - a * (si_hi - si_lo))
    return np.where(a == 0, psd.variance(), r)


def expected_welch(psd: rs.ISO8608, nperseg: int, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact expectation of estimate_psd (Hann, linear detrend) for a process with PSD ``psd``."""
    h = signal.get_window("hann", nperseg)
    cov = linalg.toeplitz(r_true(psd, np.arange(nperseg) * dx))
    j = np.arange(nperseg)
    f = np.fft.rfftfreq(nperseg, dx)[1:]
    v = h[:, None] * np.exp(-2j * np.pi * np.outer(j * dx, f))
    a = np.stack([np.ones(nperseg), j - j.mean()], axis=1)
    v = v - a @ np.linalg.lstsq(a, v, rcond=None)[0]  # linear detrend = projection
    e = np.real(np.sum(np.conj(v) * (cov @ v), axis=0)) * 2 * dx / np.sum(h**2)
    e[-1] /= 2  # Nyquist bin is not doubled in a one-sided estimate
    return f, e


@pytest.fixture(scope="module")
def ensembles():
    """M seeded realisations per (method, amplitudes); z arrays of shape (M, nx)."""
    out = {}
    for method in ("fft", "harmonic"):
        for amp in ("deterministic", "rayleigh"):
            zs = [profile(PSD_C, LENGTH, DX, seed=1000 + s, method=method, amplitudes=amp).z
                  for s in range(M[method])]
            out[method, amp] = np.array(zs)
    return out


@pytest.fixture(scope="module")
def welch_ref():
    return expected_welch(PSD_C, NPERSEG, DX)


def gaussian_rel_std_of_mean_square(psd: rs.ISO8608, nx: int, dx: float, m: int) -> float:
    """Relative std of mean(z**2) over m Gaussian realisations of nx samples (see module doc)."""
    lags = np.arange(nx)
    r = r_true(psd, lags * dx)
    s = np.sum((nx - lags) * r**2) * 2 - nx * r[0] ** 2  # sum_{i,j} R(x_i - x_j)^2
    return math.sqrt(2 * s / (m * nx**2)) / psd.variance()


# ----------------------------------------------------------------------------
# Exact properties of the grid and the bin variances
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("psd", [
    rs.ISO8608("C"),
    rs.TwoSlopePSD(road_class="D", w1=3.0, w2=1.5),
    rs.TabulatedPSD([0.02, 0.1, 0.5, 2.0], [1e-3, 2e-4, 1e-5, 1e-6], n_min=0.011, n_max=2.83),
], ids=["iso", "two-slope", "tabulated"])
@pytest.mark.parametrize("length,dx", [(10.0, 0.17), (200.0, 0.05), (1000.0, 0.01)])
def test_grid_bin_variances_sum_to_psd_variance(psd, length, dx):
    g = fft_grid(psd, length, dx)
    # exact closed forms summed over <= 1e5 bins: rounding only
    assert g.bin_variance.sum() == pytest.approx(psd.variance(), rel=1e-11)
    assert np.all(g.bin_variance > 0)
    # padding rule (documented): period >= length + K / n_min, n_fft >= nx
    assert g.period >= (g.nx - 1) * dx + FFT_PAD_CYCLES / psd.n_min - 1e-9
    assert g.n_fft >= g.nx == round(length / dx) + 1
    assert g.dn <= psd.n_min / FFT_PAD_CYCLES
    assert np.allclose(g.n, (g.k0 + np.arange(g.nf)) * g.dn, rtol=1e-14, atol=0)


@pytest.mark.parametrize("psd", [
    rs.ISO8608("B", w=2.5),
    rs.TwoSlopePSD(road_class="D", w1=3.0, w2=1.0),  # w2 = 1: the logarithmic piece
    rs.TabulatedPSD([0.02, 0.1, 0.5, 2.0], [1e-3, 1e-4, 1e-4, 1e-6], n_min=0.011, n_max=2.83),
], ids=["iso", "two-slope", "tabulated"])
def test_bin_variances_match_psd_variance(psd, rng):
    edges = np.sort(np.concatenate([rng.uniform(0.005, 3.2, 300), [0.1, 0.5]]))
    ref = np.array([psd.variance(a, b) for a, b in itertools.pairwise(edges)])
    got = bin_variances(psd, edges)
    # both exact; the scalar closed forms suffer cancellation ~ eps * n / dn
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-14 * psd.variance())


def test_bin_variances_generic_subclass_fallback():
    class Exp(rs.RoadPSD):  # not a power law: exercises the psd.variance() fallback
        def __init__(self):
            self._set_band(0.05, 2.0)

        def _shape(self, n):
            return 1e-4 * np.exp(-n)

        def to_dict(self):
            return {"type": "Exp"}

    p = Exp()
    edges = np.linspace(0.0, 2.5, 11)
    exact = 1e-4 * (np.exp(-np.clip(edges[:-1], 0.05, 2)) - np.exp(-np.clip(edges[1:], 0.05, 2)))
    np.testing.assert_allclose(bin_variances(p, edges), exact, rtol=1e-9, atol=1e-20)
    # and generation works with it (variance by the base class quadrature)
    g = fft_grid(p, 50.0, 0.2)
    assert g.bin_variance.sum() == pytest.approx(1e-4 * (math.exp(-0.05) - math.exp(-2)),
                                                 rel=1e-9)


def test_nyquist_bin_when_dx_is_the_bound():
    psd = rs.ISO8608("C", n_max=2.5)
    g = fft_grid(psd, 100.0, 0.2)  # dx = 1/(2 n_max): the top bin is the Nyquist bin
    assert g.n_fft % 2 == 0 and g.k0 + g.nf == g.n_fft // 2 + 1
    assert g.bin_variance.sum() == pytest.approx(psd.variance(), rel=1e-11)
    # Nyquist term = Re(c) cos(pi i): ensemble variance 2 var_k E[cos^2 phi] = var_k.
    # Check the synthesis of a single Nyquist coefficient exactly.
    c = np.zeros(g.nf, complex)
    c[-1] = 2.0 * np.exp(0.3j)
    z = fft_synthesize(g, c)
    np.testing.assert_allclose(z, 2.0 * math.cos(0.3) * (-1.0) ** np.arange(g.nx), atol=1e-12)


def test_fft_synthesize_is_the_cosine_sum(rng):
    g = fft_grid(PSD_C, 20.0, 0.1)
    c = rng.standard_normal(g.nf) + 1j * rng.standard_normal(g.nf)
    x = g.x
    direct = np.real(np.exp(2j * np.pi * np.outer(x, g.n)) @ c)
    # irfft vs direct sum of nf terms: rounding, ~ eps * sum|c| * log(n_fft)
    np.testing.assert_allclose(fft_synthesize(g, c), direct, atol=1e-11 * np.abs(c).sum())
    np.testing.assert_allclose(harmonic_synthesize(x, g.n, c, chunk=1000), direct,
                               atol=1e-11 * np.abs(c).sum())


# ----------------------------------------------------------------------------
# Ensemble statistics vs theory
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("method,m,dx", [("fft", 1000, DX), ("harmonic", 400, 0.17)])
@pytest.mark.parametrize("amp", ["deterministic", "rayleigh"])
def test_ensemble_variance(method, m, dx, amp):
    # its own ensembles: many more realisations than the PSD test, because the
    # variance of a w = 2 road is carried by the longest waves (91 m), so a 409 m
    # profile holds few independent samples (4 sigma = 3.2 % for fft, 5.1 % harmonic)
    z = np.array([profile(PSD_C, LENGTH, dx, seed=5000 + s, method=method, amplitudes=amp).z
                  for s in range(m)])
    v = np.mean(z**2)
    tol = 4 * gaussian_rel_std_of_mean_square(PSD_C, z.shape[1], dx, m)
    assert abs(v / PSD_C.variance() - 1) < tol, (v / PSD_C.variance(), tol)


@pytest.mark.parametrize("method", ["fft", "harmonic"])
@pytest.mark.parametrize("amp", ["deterministic", "rayleigh"])
def test_ensemble_psd_matches_theory(ensembles, welch_ref, method, amp):
    f, expected = welch_ref
    z = ensembles[method, amp]
    x = np.arange(z.shape[1]) * DX
    est = np.mean([rs.estimate_psd(x, zi, nperseg=NPERSEG)[1] for zi in z], axis=0)
    m = z.shape[0]
    k = (z.shape[1] - NPERSEG) // (NPERSEG // 2) + 1
    sigma = 1.03 / math.sqrt(m * k)  # per-bin relative std (module docstring)
    band = (f >= PSD_C.n_min) & (f <= PSD_C.n_max)
    ratio = est[band] / expected[band]
    assert np.max(np.abs(ratio - 1)) < 5 * sigma, np.max(np.abs(ratio - 1)) / sigma
    # band thirds (log): mean of nb bins; adjacent Hann bins are correlated, so count
    # nb/2 independent ones (conservative)
    fb = f[band]
    for lo, hi in [(0.011, 0.07), (0.07, 0.45), (0.45, 2.83)]:
        sel = (fb >= lo) & (fb < hi)
        nb = np.count_nonzero(sel)
        tol = 5 * sigma / math.sqrt(max(nb / 2, 1))
        assert abs(ratio[sel].mean() - 1) < tol, (lo, hi, ratio[sel].mean(), tol)
    # outside the band the expectation is leakage only: the estimate stays far below Gd
    # at the band edge (no power generated above n_max)
    out = f > 1.2 * PSD_C.n_max
    assert np.all(est[out] < 0.05 * PSD_C(PSD_C.n_max))


def test_fft_and_harmonic_statistically_equivalent(ensembles):
    for amp in ("deterministic", "rayleigh"):
        a, b = ensembles["fft", amp], ensembles["harmonic", amp]
        # one-point distribution at x = 0 and mid-length (independent across realisations):
        # two-sample Kolmogorov-Smirnov test; p < 1e-3 would reject equivalence
        for i in (0, a.shape[1] // 2):
            assert stats.ks_2samp(a[:, i], b[:, i]).pvalue > 1e-3
        # per-realisation mean squares: Welch t-test of equal means
        assert stats.ttest_ind(np.mean(a**2, 1), np.mean(b**2, 1),
                               equal_var=False).pvalue > 1e-3
    # deterministic amplitudes: every realisation has (nearly) the target spectrum, so
    # the spread of per-profile mean squares is smaller than with Rayleigh amplitudes
    for method in ("fft", "harmonic"):
        sd = np.std(np.mean(ensembles[method, "deterministic"] ** 2, 1))
        sr = np.std(np.mean(ensembles[method, "rayleigh"] ** 2, 1))
        assert sd < sr


@pytest.mark.parametrize("road_class", list("ABCDEFGH"))
def test_classify_returns_the_class(road_class):
    p = profile(rs.ISO8608(road_class), length=500.0, dx=0.05,
                seed=ord(road_class))
    c = p.classify()
    assert c.road_class == road_class
    # the fitted waviness of a w = 2 road: 500 m gives ~ +-0.1 (1/3-octave fit scatter)
    assert abs(c.w - 2.0) < 0.25


# ----------------------------------------------------------------------------
# Reproducibility and the draw-order contract
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["fft", "harmonic"])
@pytest.mark.parametrize("amp", ["deterministic", "rayleigh"])
def test_same_seed_bit_identical(method, amp):
    kw = dict(method=method, amplitudes=amp)
    a = profile(PSD_C, 100.0, 0.1, seed=7, **kw)
    b = profile(PSD_C, 100.0, 0.1, seed=7, **kw)
    c = profile(PSD_C, 100.0, 0.1, seed=np.random.SeedSequence(7), **kw)
    d = profile(PSD_C, 100.0, 0.1, seed=8, **kw)
    assert np.array_equal(a.z, b.z) and np.array_equal(a.z, c.z)
    assert not np.allclose(a.z, d.z)
    assert a.seed == {"entropy": 7, "spawn_key": []}


def test_seed_none_is_recorded_and_reproducible():
    a = profile(PSD_C, 50.0, 0.1)
    ss = np.random.SeedSequence(a.seed["entropy"], spawn_key=a.seed["spawn_key"])
    assert np.array_equal(profile(PSD_C, 50.0, 0.1, seed=ss).z, a.z)
    g = profile(PSD_C, 50.0, 0.1, seed=np.random.default_rng(3))
    assert g.seed == {"generator": True}
    assert np.array_equal(g.z, profile(PSD_C, 50.0, 0.1, seed=np.random.default_rng(3)).z)


@pytest.mark.parametrize("amp", ["deterministic", "rayleigh"])
def test_draw_order_contract_track0(amp):
    """A multi-track generator drawing track 0's noise first reproduces profile() exactly."""
    seed = 11
    p = profile(PSD_C, 120.0, 0.05, seed=seed, amplitudes=amp)
    g = fft_grid(PSD_C, 120.0, 0.05)
    rng = as_generator(seed)
    xi0 = spectral_noise(rng, g.nf, amp)
    xi1 = spectral_noise(rng, g.nf, amp)
    z = fft_synthesize(g, np.stack([g.amplitude * xi0, g.amplitude * xi1]))
    assert np.array_equal(z[0], p.z)
    assert np.array_equal(p.x, g.x)
    assert not np.allclose(z[1], p.z)


def test_spectral_noise_statistics(rng):
    # |xi| = 1 exactly for deterministic; E|xi|^2 = 1 for rayleigh (rel std 1/sqrt(n))
    xi = spectral_noise(rng, 20000, "deterministic")
    np.testing.assert_allclose(np.abs(xi), 1.0, rtol=1e-14)
    xr = spectral_noise(rng, 20000, "rayleigh")
    assert abs(np.mean(np.abs(xr) ** 2) - 1) < 5 / math.sqrt(20000)
    # uniform phases: mean of exp(i arg) ~ 0 within 5/sqrt(n)
    assert abs(np.mean(xi)) < 5 / math.sqrt(20000)
    assert abs(np.mean(xr / np.abs(xr))) < 5 / math.sqrt(20000)


# ----------------------------------------------------------------------------
# Profile object
# ----------------------------------------------------------------------------

def test_profile_shapes_metadata_and_read_only():
    p = profile(PSD_C, 200.0, 0.05, seed=1)
    assert p.x.shape == p.z.shape == (4001,)
    assert p.x[0] == 0.0 and p.x[-1] == pytest.approx(200.0, rel=1e-14)
    assert p.dx == pytest.approx(0.05) and p.length == pytest.approx(200.0)
    d = p.to_dict()
    assert d["psd"] == PSD_C.to_dict() and d["method"] == "fft" and d["road_class"] == "C"
    with pytest.raises(ValueError):
        p.z[0] = 1.0  # read-only array
    # nx = round(length / dx) + 1 (length need not be a multiple of dx)
    assert profile(PSD_C, 10.04, 0.1, seed=1).nx == 101
    assert profile(PSD_C, 10.06, 0.1, seed=1).nx == 102
    n, gd = p.estimate_psd()
    assert n.shape == gd.shape
    assert "Profile(nx=4001" in repr(p)
    with pytest.raises(ValueError, match="same shape"):
        Profile(x=[0.0, 1.0], z=[0.0])


def test_harmonic_bins():
    # default: log bins (0.54 %) up to where they reach the FFT grid's dn, then linear dn
    for length in (50.0, 409.5, 5000.0):
        e = harmonic_bins(PSD_C, length)
        dn = 1.0 / (length + FFT_PAD_CYCLES / PSD_C.n_min)
        w = np.diff(e)
        assert e[0] == PSD_C.n_min and e[-1] == pytest.approx(PSD_C.n_max, rel=1e-14)
        assert np.all(w > 0) and np.max(w) <= dn * (1 + 1e-9)
        rel = w / e[:-1]
        assert np.max(rel) <= 2 ** (1 / 128) - 1 + 1e-12
    # explicit count: pure log spacing
    e = harmonic_bins(PSD_C, 100.0, 64)
    np.testing.assert_allclose(e, np.geomspace(0.011, 2.83, 65))
    p = profile(PSD_C, 50.0, 0.1, seed=2, method="harmonic", n_harmonics=64)
    assert p.meta["n_harmonics"] == 64
    q = profile(PSD_C, 50.0, 0.1, seed=2, method="harmonic")
    assert q.meta["n_harmonics"] == harmonic_bins(PSD_C, 50.0).size - 1
    assert not np.array_equal(p.z, q.z)


# ----------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs,match", [
    ({"length": 0.0}, "length must be > 0"),
    ({"length": -5.0}, "length must be > 0"),
    ({"length": math.inf}, "length must be finite"),
    ({"length": math.nan}, "length must be a finite"),
    ({"length": "abc"}, "length must be a number"),
    ({"dx": 0.0}, "dx must be > 0"),
    ({"dx": -0.1}, "dx must be > 0"),
    ({"dx": math.inf}, "dx must be finite"),
    ({"dx": math.nan}, "dx must be a finite"),
    ({"dx": 0.2}, r"dx must be <= 1/\(2\*n_max\) = 0.176678"),
    ({"length": 0.01, "dx": 0.05}, "length must be >= dx"),
    ({"method": "spline"}, "method must be one of 'fft', 'harmonic'"),
    ({"amplitudes": "gauss"}, "amplitudes must be one of 'deterministic', 'rayleigh'"),
    ({"method": "harmonic", "n_harmonics": 0}, "n_harmonics must be an integer >= 1"),
    ({"method": "harmonic", "n_harmonics": 2.5}, "n_harmonics must be an integer >= 1"),
    ({"n_harmonics": 10}, "n_harmonics applies to method='harmonic' only"),
    ({"seed": -1}, "seed must be a non-negative integer"),
    ({"seed": "x"}, "seed must be an int"),
])
def test_bad_input(kwargs, match):
    args = {"psd": PSD_C, "length": 100.0, "dx": 0.05} | kwargs
    with pytest.raises(ValueError, match=match):
        profile(**args)


def test_bad_spectrum():
    with pytest.raises(ValueError, match="psd must be band-limited"):
        profile(rs.ISO8608("C", n_min=0.0), 100.0, 0.05)
    with pytest.raises(ValueError, match="psd must be band-limited"):
        profile(rs.ISO8608("C", n_max=math.inf), 100.0, 0.05)
    with pytest.raises(ValueError, match=r"psd must be a roadsurf\.RoadPSD"):
        profile("C", 100.0, 0.05)
    g = fft_grid(PSD_C, 10.0, 0.1)
    with pytest.raises(ValueError, match="coefficients must have shape"):
        fft_synthesize(g, np.zeros(g.nf + 1, complex))
    with pytest.raises(ValueError, match="amplitudes must be one of"):
        spectral_noise(np.random.default_rng(0), 4, "uniform")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["fft", "harmonic"])
def test_classify_many_seeds(method):
    # 20 seeds per class, 500 m: the fitted gd0 must stay inside the class band
    # (a factor 2 either side of the class value) for every one of them
    for road_class in "ABCDEFGH":
        psd = rs.ISO8608(road_class)
        got = [profile(psd, 500.0, 0.05, seed=s, method=method).classify().road_class
               for s in range(20)]
        assert got == [road_class] * 20, (road_class, got)


def test_harmonic_kernel_is_module_level_and_cached_on_disk():
    # was built lazily inside a function (njit applied on first use); now a module-level
    # dispatcher with cache=True, like the surface kernels
    from roadsurf.profiles import harmonic

    for kernel in (harmonic._harmonic_table, harmonic._harmonic_blocks):
        assert type(kernel._cache).__name__ == "FunctionCache"
    x = np.arange(64) * 0.1
    z = harmonic_synthesize(x, np.array([0.3, 1.1]), np.array([1e-3 + 2e-3j, -5e-4j]))
    ref = (np.real((1e-3 + 2e-3j) * np.exp(2j * np.pi * 0.3 * x))
           + np.real(-5e-4j * np.exp(2j * np.pi * 1.1 * x)))
    np.testing.assert_allclose(z, ref, rtol=0, atol=1e-15)   # direct sum, round-off only
