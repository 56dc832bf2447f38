"""2D isotropic road surfaces: padding rule, ensemble statistics (variance, line
PSD, isotropy, coherence against the Bessel-K closed form), chunking, memory,
bad input and the ``roadsurf surface`` command.

Statistical tolerances: every ensemble check compares the ensemble mean with
its target within ``Z = 4`` standard errors, the standard error being
estimated from the spread of the realisations (batch means for ratios), plus,
where stated, a deterministic bias computed in the test (Welch window
smoothing). With ~10 such checks, a false failure at 4 sigma has probability
~6e-4 per check; the seeds are fixed, so the outcome is reproducible.
"""

from __future__ import annotations

import functools
import itertools
import math
import tracemalloc

import numpy as np
import pytest
from scipy import signal, special

import roadsurf as rs
from roadsurf.isotropic import isotropic_spectrum
from roadsurf.surface import (
    Surface,
    cell_variances,
    evaluate_modes,
    fft_plan,
    fft_surface,
    random_modes,
    surface,
    surface_at,
)

Z = 4.0  # standard errors allowed in the ensemble checks (see module docstring)
B = 1.83  # track gauge of the coherence check, m
DX = 0.1
#: Wide-band power law (almost two decades) for the ensemble checks, sampled at dx = 0.1.
WIDE = rs.ISO8608(gd0=256e-6, w=2.0, n_min=0.05, n_max=4.0)
#: The generators' mechanics (padding, variance, isotropy, Bessel-K coherence) are checked
#: against the closed forms of an ISOTROPIC spectrum: the hard band n_outer = n_max, where
#: the band limit along x is vacuous. The default outer band is checked separately below.
HARD = WIDE.n_max
METHODS = ("fft", "randomization")


# ----------------------------------------------------------------------------
# Independent references
# ----------------------------------------------------------------------------

def exact_cov(iso, rho):
    """2D covariance ``C2(rho) = integral J0(2 pi k rho) dP(k)`` (Hankel transform).

    Stieltjes midpoint sum on the exact radial CDF ``P`` (which absorbs the
    ``n_max`` singularity), 20000 log-spaced radii plus 4000 graded at
    ``n_max``: the J0 phase step is < 0.06 rad at rho = 60 m, error ~1e-5 V.
    """
    lo, hi = iso.n_min, iso.n_max
    s = np.linspace(0.0, 1.0, 4001)
    k = np.unique(np.concatenate([np.geomspace(lo, hi, 20000), hi - (hi - lo) * 0.01 * s**2]))
    p = iso.radial_cdf(k)
    km = 0.5 * (k[1:] + k[:-1])
    dp = np.diff(p)
    rho = np.asarray(rho, float)
    flat = rho.ravel()
    out = np.empty(flat.size)
    for i in range(0, flat.size, 64):
        out[i:i + 64] = special.j0(2 * np.pi * np.outer(flat[i:i + 64], km)) @ dp
    return out.reshape(rho.shape)


@functools.lru_cache(maxsize=4)
def wide_cov(nlag, b):
    """Exact covariance of WIDE between points ``b`` apart laterally and ``tau dx``
    longitudinally, tau = 0..nlag-1 (cached: shared by several tests)."""
    c = exact_cov(isotropic_spectrum(WIDE, HARD), np.hypot(np.arange(nlag) * DX, b))
    c.setflags(write=False)
    return c


def expected_welch(c_abs, nperseg, dx):
    """Expected one-sided Welch estimate (Hann, no detrending) of a stationary
    (cross-)covariance even in the lag, given at lags ``tau dx``, tau = 0..nperseg-1
    (``c_abs``), m^3: the exact transform of the covariance times the window
    autocorrelation."""
    w = signal.get_window("hann", nperseg)
    tau = np.arange(-(nperseg - 1), nperseg)
    rw = np.correlate(w, w, mode="full")
    c = np.asarray(c_abs)[np.abs(tau)]
    f = np.fft.rfftfreq(nperseg, dx)
    e = np.exp(-2j * np.pi * np.outer(f, tau * dx))
    est = 2.0 * dx * np.real(e @ (c * rw)) / np.sum(w**2)
    return f[1:], est[1:]


def bessel_k_coherence(w, n, b):
    """Closed-form coherence of an isotropic power law ``C n^-w`` (DESIGN.md)."""
    x = 2 * np.pi * n * b
    return 2 ** (1 - w / 2) / special.gamma(w / 2) * x ** (w / 2) * special.kv(w / 2, x)


def welch(z, nperseg, axis=-1):
    return signal.welch(z, fs=1.0 / DX, window="hann", nperseg=nperseg, detrend=False,
                        axis=axis)


def log_bins(f, lo, hi, nbins):
    edges = np.geomspace(lo, hi, nbins + 1)
    idx = np.digitize(f, edges) - 1
    return [np.flatnonzero(idx == i) for i in range(nbins) if np.any(idx == i)]


@functools.lru_cache(maxsize=2)
def tracks_ensemble(method, n_real=96, nx=2048, b=B, seed0=100):
    """``n_real`` realisations of the two lines ``b`` apart, shape (n_real, 2, nx)
    (cached: the variance / PSD and the coherence checks share the ensemble)."""
    y = np.array([-0.5 * b, 0.5 * b])
    out = np.empty((n_real, len(y), nx))
    if method == "fft":
        plan = fft_plan(WIDE, nx, DX, float(y[-1] - y[0]), n_outer=HARD)
        for r in range(n_real):
            out[r] = fft_surface(plan, y, np.random.default_rng(seed0 + r))
    else:
        x = np.arange(nx) * DX
        for r in range(n_real):
            out[r] = surface_at(WIDE, x, y, seed=seed0 + r, n_outer=HARD)
    out.setflags(write=False)
    return out


# ----------------------------------------------------------------------------
# FFT grid machinery
# ----------------------------------------------------------------------------

class _UserRoad(rs.RoadPSD):
    """A user spectrum overriding only ``_shape`` (1024 tabulated pieces, no kink)."""

    def __init__(self) -> None:
        self._set_band(0.011, 2.83)

    def _shape(self, n):
        return 64e-6 * (n / 0.1) ** -2 / np.sqrt(1.0 + n**2)


_NT = np.geomspace(0.011, 2.83, 300)


# the last two: many pieces whose slope steps (~1e-3) are below KINK_SPLIT, so their
# knots are not kink rings and lie inside smooth cells
@pytest.mark.parametrize("psd", [rs.ISO8608("C"), rs.TwoSlopePSD(gd0=1e-4),
                                 rs.TabulatedPSD([0.01, 0.05, 0.3, 3.0],
                                                 [1e-2, 1e-3, 1e-5, 1e-8]),
                                 _UserRoad(), rs.TabulatedPSD(_NT, _UserRoad()(_NT))])
def test_cell_variances_match_exact_cell_integrals(psd):
    iso = isotropic_spectrum(psd)
    lx, ly = 291.0, 99.0
    e2 = (np.arange(-60, 62) - 0.5) / ly
    i_top = int(psd.n_max * lx)
    # two sub-grids: the origin, the n_min cut and the kink rings (n0 = 0.1, 0.05,
    # 0.3 cycles/m: columns < 100), and the singular ring at n_max
    for cols in (np.arange(0, 100), np.arange(i_top - 30, i_top + 2)):
        e1 = (np.append(cols, cols[-1] + 1) - 0.5) / lx
        fast = cell_variances(iso, e1, e2)
        ref = iso.cell_integral(e1, e2)
        m = ref > 0
        assert np.array_equal(fast > 0, m)
        # 4x4 Gauss-Legendre on smooth cells (>= 3 cells from the n_max ring, >= 6 from
        # the origin, off kink rings): measured <= 3e-4 per cell, ~3e-7 on the sum
        assert np.max(np.abs(fast - ref)[m] / ref[m]) < 5e-4
        assert abs(fast.sum() / ref.sum() - 1) < 1e-6


def test_fft_plan_carries_the_exact_variance():
    psd = rs.ISO8608("C")
    iso = isotropic_spectrum(psd)
    plan = fft_plan(psd, 1001, 0.05, 4.0)
    # the grid covers |k1| <= n_max, |k2| <= n_outer: the line variance of the x-band-
    # limited surface (band + leakage); cell quadrature error ~3e-7 (see above)
    assert plan.n_outer == iso.n_outer and plan.j_max == math.ceil(iso.n_outer * plan.ly - 0.5)
    assert abs(plan.half_plane_variance().sum() / iso.line_variance - 1) < 1e-6
    hard = fft_plan(psd, 1001, 0.05, 4.0, n_outer=psd.n_max)
    iso_h = isotropic_spectrum(psd, psd.n_max)
    assert abs(hard.half_plane_variance().sum() / iso_h.variance - 1) < 1e-6
    assert plan.lx >= 50.0 + 2.0 / 0.011 and plan.ly == pytest.approx(4.0 + 2.0 / 0.011)
    assert plan.i_max < plan.n_fft // 2


def test_fft_synthesis_equals_direct_sum_of_its_modes():
    """The irfft / lateral-DFT pipeline against a brute-force sum of the same
    coefficients ``2 Re sum c exp(2 pi i k.p)`` (draw order of the docstring),
    on a plan whose last column is the Nyquist frequency (dx = 1/(2 n_max))."""
    psd = rs.ISO8608("C", n_min=0.5, n_max=5.0)
    plan = fft_plan(psd, 21, 0.1, 1.0)
    assert 2 * plan.i_max == plan.n_fft  # the Nyquist branch is exercised
    y = np.array([-0.5, 0.1, 0.5])
    z = fft_surface(plan, y, np.random.default_rng(5))
    xi = np.random.default_rng(5).standard_normal((2, 2 * plan.j_max + 1, plan.i_max + 1))
    c = np.sqrt(0.5 * plan.var) * (xi[0] + 1j * xi[1])
    c[: plan.j_max + 1, 0] = 0.0
    x = np.arange(21) * 0.1
    ph = np.exp(2j * np.pi * (plan.k1[None, None, :, None] * x[None, None, None, :]
                              + plan.k2[None, :, None, None] * y[:, None, None, None]))
    direct = 2.0 * np.real(np.einsum("ji,qjix->qx", c, ph))
    np.testing.assert_allclose(z, direct, rtol=0, atol=1e-12 * np.abs(direct).max())


@pytest.mark.parametrize("pad", [1.0, 2.0])
def test_fft_padding_rule_bounds_the_covariance_error(pad):
    """Expected covariance of the synthesis, ``sum 2 var cos(2 pi k . r)`` (exact for
    the generator), against the exact isotropic covariance at all lags between two
    points of the returned surface. The padding rule says the error is at most
    ``max_{rho >= pad / n_min} |C2(rho)|`` (the nearest periodic image)."""
    psd = rs.ISO8608("C")
    iso = isotropic_spectrum(psd, psd.n_max)
    v = iso.variance
    length, width = 60.0, 4.0
    plan = fft_plan(psd, int(length / DX) + 1, DX, width, pad, n_outer=psd.n_max)
    hv = plan.half_plane_variance()
    lags_x = np.linspace(0.0, length, 31)
    ca = np.cos(2 * np.pi * np.outer(plan.k1, lags_x))
    sa = np.sin(2 * np.pi * np.outer(plan.k1, lags_x))
    err = 0.0
    for ly in (0.0, 1.83, width):
        cy, sy = np.cos(2 * np.pi * plan.k2 * ly), np.sin(2 * np.pi * plan.k2 * ly)
        cov = cy @ hv @ ca - sy @ hv @ sa
        err = max(err, np.max(np.abs(cov - exact_cov(iso, np.hypot(lags_x, ly)))) / v)
    rho = np.linspace(pad / psd.n_min, pad / psd.n_min + 300.0, 151)
    bound = np.max(np.abs(exact_cov(iso, rho))) / v
    assert err <= bound  # measured: pad 1: 0.024 <= 0.041; pad 2: 0.0075 <= 0.0143
    assert bound < {1.0: 0.05, 2.0: 0.015}[pad]  # the figures quoted in the docs


# ----------------------------------------------------------------------------
# Ensemble statistics
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_variance_and_line_psd_along_x(method):
    iso = isotropic_spectrum(WIDE, HARD)
    nper = 512
    z = tracks_ensemble(method)
    n_real = z.shape[0]
    # variance: per-realisation spatial mean of z^2, mean over realisations
    v_r = np.mean(z**2, axis=(1, 2))
    se = v_r.std(ddof=1) / math.sqrt(n_real)
    assert abs(v_r.mean() - iso.variance) < Z * se
    assert se < 0.1 * iso.variance  # the check has power
    # line PSD along x (Welch of every line) vs the expected Welch estimate of
    # the exact line covariance (window smoothing included: no bias term)
    f, g = welch(z, nper)                        # (n_real, 2, nf)
    g_r = g.mean(axis=1)[:, 1:]
    f = f[1:]
    f_e, g_e = expected_welch(wide_cov(nper, 0.0), nper, DX)
    np.testing.assert_allclose(f_e, f)
    # and that expectation is Gd itself where the window bias is small (n >= 0.3)
    sel = (f >= 0.3) & (f <= 2.5)
    assert np.max(np.abs(g_e[sel] / WIDE(f[sel]) - 1)) < 0.02
    for idx in log_bins(f, 2 * WIDE.n_min, WIDE.n_max / 2, 10):
        per = g_r[:, idx].mean(axis=1)
        se = per.std(ddof=1) / math.sqrt(n_real)
        assert abs(per.mean() - g_e[idx].mean()) < Z * se, (f[idx[0]], per.mean(),
                                                            g_e[idx].mean(), se)


@pytest.mark.parametrize("method", METHODS)
def test_isotropy_psd_along_y_equals_along_x(method):
    """On a square patch, the PSD of the columns (along y) equals that of the
    rows (along x), and both equal the expected Welch estimate."""
    side, nper, n_real = 25.6, 128, 12
    pv = []
    for r in range(n_real):
        kw = {"n_modes": 1000} if method == "randomization" else {}
        s = surface(WIDE, side, side, DX, seed=500 + r, method=method, n_outer=HARD, **kw)
        f, gx = welch(s.z, nper, axis=1)
        _, gy = welch(s.z.T, nper, axis=1)         # columns: lines along y
        pv.append((gx.mean(axis=0)[1:], gy.mean(axis=0)[1:]))
    f = f[1:]
    gx = np.array([p[0] for p in pv])
    gy = np.array([p[1] for p in pv])
    _, g_e = expected_welch(wide_cov(512, 0.0)[:nper], nper, DX)
    for idx in log_bins(f, 0.2, 2.5, 6):
        ax, ay = gx[:, idx].mean(axis=1), gy[:, idx].mean(axis=1)
        d = ay / ax - 1                          # paired: same realisations
        se_d = d.std(ddof=1) / math.sqrt(n_real)
        assert abs(d.mean()) < Z * se_d + 0.01, (f[idx[0]], d.mean(), se_d)
        for a in (ax, ay):
            se = a.std(ddof=1) / math.sqrt(n_real)
            assert abs(a.mean() - g_e[idx].mean()) < Z * se


@pytest.mark.parametrize("method", METHODS)
def test_coherence_between_tracks_matches_bessel_k(method):
    """Empirical coherence Re S12 / sqrt(S11 S22) of lines 1.83 m apart against
    ``2^(1-w/2)/Gamma(w/2) x^(w/2) K_(w/2)(x)``, x = 2 pi n b (w = 2: x K1(x))."""
    nper, n_batch = 512, 12
    z = tracks_ensemble(method)                  # 96 realisations of 205 m
    f, s11 = welch(z[:, 0], nper)
    _, s22 = welch(z[:, 1], nper)
    _, s12 = signal.csd(z[:, 0], z[:, 1], fs=1.0 / DX, window="hann", nperseg=nper,
                        detrend=False)
    f, s11, s22, s12 = f[1:], s11[:, 1:], s22[:, 1:], s12.real[:, 1:]

    def coh(rows):
        return s12[rows].mean(0) / np.sqrt(s11[rows].mean(0) * s22[rows].mean(0))

    gam = coh(slice(None))
    batches = np.array([coh(slice(i, None, n_batch)) for i in range(n_batch)])
    closed = bessel_k_coherence(2.0, f, B)
    # deterministic bias of the estimator: ratio of the expected Welch cross- and
    # auto-spectra of the exact covariance, minus the closed form
    _, e12 = expected_welch(wide_cov(nper, B), nper, DX)
    _, e11 = expected_welch(wide_cov(nper, 0.0), nper, DX)
    bias = e12 / e11 - closed
    checked = 0
    for idx in log_bins(f, 2 * WIDE.n_min, WIDE.n_max / 4, 8):
        se = batches[:, idx].mean(axis=1).std(ddof=1) / math.sqrt(n_batch)
        err = gam[idx].mean() - closed[idx].mean()
        assert abs(err) < Z * se + abs(bias[idx].mean()) + 1e-3, (f[idx[0]], err, se)
        checked += 1
    assert checked >= 6
    # the DESIGN.md reference value: w = 2, b = 1.83, n = 0.1 -> 0.541
    assert bessel_k_coherence(2.0, 0.1, B) == pytest.approx(0.541, abs=5e-4)


# ----------------------------------------------------------------------------
# The default outer band (issue 13.1): lines along x keep Gd, coherence decays
# ----------------------------------------------------------------------------

def test_fft_plan_default_outer_band_line_psd_and_coherence():
    """Deterministic: the plan's per-column line PSD is Gd on the band and its lateral
    cross-spectrum gives the semi-analytical coherence, which is the Bessel-K form."""
    psd = rs.ISO8608("C")
    plan = fft_plan(psd, 2001, 0.05, 4.0)
    hv = plan.half_plane_variance()
    col = hv.sum(axis=0)                                 # variance per k1 column, m^2
    k1 = plan.k1
    inner = np.flatnonzero((k1 > 4 * psd.n_min) & (k1 < psd.n_max - 1.0 / plan.lx))
    # the column integral int Gd dk1 in closed form (psd.variance on the column); the cell
    # quadrature is ~3e-7 (test above)
    exact = np.array([psd.variance(n_min=v - 0.5 / plan.lx, n_max=v + 0.5 / plan.lx)
                      for v in k1[inner]])
    np.testing.assert_allclose(col[inner], exact, rtol=1e-5)
    assert hv[:, -1].sum() * plan.lx < psd(psd.n_max)    # the n_max column: in-band part only
    for b in (0.5, 1.83, 3.0):
        g = np.cos(2 * np.pi * plan.k2 * b) @ hv[:, inner] / col[inner]
        # cell-centre phase: relative error ~ (2 pi b / Ly)^2 / 24 < 2e-4; images ~1e-5
        np.testing.assert_allclose(g, rs.coherence(psd, k1[inner], b), atol=2e-3)
        assert np.max(np.abs(g - bessel_k_coherence(2.0, k1[inner], b))) < 0.005
    assert abs(g[-1]) < 0.02                                # no return to 1 at n_max


def test_random_modes_default_outer_band_line_psd_and_coherence():
    """Seeded ensemble of mode sets: binned in k1, the modes' variance is Gd dk1 and their
    lateral phase gives the semi-analytical coherence (ratio of sums over draws)."""
    psd = rs.ISO8608("C")
    edges = np.geomspace(0.05, psd.n_max, 9)
    b = 1.83
    num, den = [], []
    for seed in range(60):
        m = random_modes(psd, 2000, seed=seed)
        v = 0.5 * (m.a**2 + m.b**2)
        idx = np.digitize(np.abs(m.k1), edges) - 1
        ok = (idx >= 0) & (idx < edges.size - 1)
        den.append(np.bincount(idx[ok], v[ok], minlength=edges.size - 1))
        num.append(np.bincount(idx[ok], (v * np.cos(2 * np.pi * m.k2 * b))[ok],
                               minlength=edges.size - 1))
    num, den = np.array(num), np.array(den)
    expect_var = np.array([integrate_gd(psd, a, c) for a, c in itertools.pairwise(edges)])
    target = np.array([integrate_gd(psd, a, c, b) for a, c in itertools.pairwise(edges)])
    se_v = den.std(axis=0, ddof=1) / math.sqrt(den.shape[0])
    assert np.all(np.abs(den.mean(axis=0) - expect_var) < Z * se_v)
    gam = num.sum(0) / den.sum(0)
    # batch-means standard error of the ratio (6 batches of 10 draws)
    bat = np.array([num[i::6].sum(0) / den[i::6].sum(0) for i in range(6)])
    se_g = bat.std(axis=0, ddof=1) / math.sqrt(6)
    assert np.all(np.abs(gam - target / expect_var) < Z * se_g + 1e-3)


def integrate_gd(psd, a, c, b=None):
    """int_a^c Gd(n) dn (b None) or int_a^c Gd(n) gamma(n, b) dn (semi-analytical)."""
    n = np.geomspace(a, c, 201)
    f = psd(n) if b is None else rs.cross_psd(psd, n, b)
    return float(np.trapezoid(f, n))


# ----------------------------------------------------------------------------
# Randomization specifics
# ----------------------------------------------------------------------------

def test_random_modes_cover_the_band_and_carry_the_variance():
    iso = isotropic_spectrum(rs.ISO8608("C"))
    m = random_modes(rs.ISO8608("C"), 2000, seed=3)
    kappa = np.hypot(m.k1, m.k2)
    assert np.all((kappa >= iso.n_min) & (kappa <= iso.n_outer))
    assert np.all(np.abs(m.k1) <= iso.n_max * (1 + 1e-12))     # band-limited along x
    assert np.count_nonzero(kappa > 2 * iso.n_max) > 100        # the outer band is used
    # half of the strata are log-uniform: the top decade [0.283, 2.83] gets about
    # 0.5 * 2000 * log(10)/log(257) = 207 modes plus its variance share
    assert np.count_nonzero(kappa > 0.283) > 200
    # E[a^2 + b^2] / 2 summed = line variance of the x-band-limited surface; the sample
    # sum has relative std sqrt(sum w^2)/sum w <= sqrt(max w) ~ 0.04 here
    assert 0.5 * np.sum(m.a**2 + m.b**2) / iso.line_variance == pytest.approx(1.0, abs=0.15)
    assert np.all(m.k2 >= 0)  # directions in [0, pi): the sine term covers the rest


def test_randomization_chunks_are_seamless_and_kernels_agree():
    psd = rs.ISO8608("C")
    x = np.arange(4000) * 0.05
    y = np.array([-0.915, 0.915])
    whole = surface_at(psd, x, y, seed=7)
    parts = np.hstack([surface_at(psd, x[:1500], y, seed=7),
                       surface_at(psd, x[1500:], y, seed=7)])
    scale = np.abs(whole).max()
    # the phase recurrence is re-anchored every 256 samples: ~1e-13 relative
    assert np.max(np.abs(parts - whole)) < 1e-10 * scale
    pts = surface_at(psd, x[None, :], y[:, None], seed=7, grid=False)
    assert pts.shape == (2, 4000)
    assert np.max(np.abs(pts - whole)) < 1e-10 * scale
    irregular = np.sort(np.random.default_rng(0).uniform(0, 200, 300))
    zi = surface_at(psd, irregular, y, seed=7)          # non-uniform x: direct kernel
    zp = surface_at(psd, irregular, y[:, None], seed=7, grid=False)
    assert np.max(np.abs(zi - zp)) < 1e-12 * scale
    assert np.array_equal(surface_at(psd, x, y, seed=7), whole)     # bit-identical
    assert not np.allclose(surface_at(psd, x, y, seed=8), whole)
    s = surface(psd, 199.95, 1.83, 0.05, dy=1.83 / 12, seed=7, method="randomization",
                n_modes=2000)
    np.testing.assert_array_equal(s.z[[0, 12]], whole)


def test_randomization_is_bit_identical_whatever_the_number_of_threads():
    import numba

    psd = rs.ISO8608("C")
    x = np.arange(3000) * 0.05
    y = np.array([-0.915, 0.915])
    xp, yp = np.random.default_rng(1).uniform([0, -2], [150, 2], (777, 2)).T
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = (surface_at(psd, x, y, seed=9), surface_at(psd, xp, yp, seed=9, grid=False))
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = (surface_at(psd, x, y, seed=9), surface_at(psd, xp, yp, seed=9, grid=False))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(one[0], many[0]) and np.array_equal(one[1], many[1])


def test_point_kernel_accuracy_far_from_the_origin():
    """The point kernel (exact period reduction + degree-19 sine polynomial) against
    the row kernel (libm sin/cos anchors) 50 km down the road: agreement to the
    rounding of the phase itself (|k x| ~ 1.4e5 cycles: ~1e-11 cycles per mode)."""
    psd = rs.ISO8608("C")
    x = 50_000.0 + np.arange(600) * 0.05
    y = np.array([-0.915, 0.3])
    rows = surface_at(psd, x, y, seed=3)
    pts = surface_at(psd, x[None, :], y[:, None], seed=3, grid=False)
    assert np.max(np.abs(pts - rows)) < 1e-8 * np.abs(rows).max()


def test_long_pair_of_tracks_in_bounded_memory():
    """5 km pair of wheel tracks by randomization: the peak traced allocation is
    the output (2 rows) plus O(n_modes), not a grid (ny x nx) nor a
    (points x modes) matrix."""
    psd = rs.ISO8608("C")
    x = np.arange(100_001) * 0.05
    y = np.array([-0.915, 0.915])
    surface_at(psd, x[:10], y, seed=1)                  # compile / warm caches first
    out_bytes = 2 * x.size * 8
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        z = surface_at(psd, x, y, seed=1)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert z.shape == (2, x.size)
    # a grid 1.83 m wide at dy = 0.05 would be 38 rows = 19 x out_bytes
    assert peak < 1.5 * out_bytes + 8e6, peak


@pytest.mark.slow
def test_fifty_km_pair_of_tracks():
    psd = rs.ISO8608("C")
    x = np.arange(1_000_001) * 0.05
    surface_at(psd, x[:10], [0.0], seed=2)             # compile / warm caches first
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        z = surface_at(psd, x, [-0.915, 0.915], seed=2)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert peak < 1.5 * z.nbytes + 8e6  # a 1.83 m grid at dy = 0.05 would be 300 MB
    iso = isotropic_spectrum(psd)
    # 50 km holds ~550 of the longest (91 m) waves: sample variance within ~10 %
    assert np.var(z) == pytest.approx(iso.line_variance, rel=0.2)


# ----------------------------------------------------------------------------
# Surface object, reproducibility, bad input
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_surface_layout_and_reproducibility(method):
    s = surface(rs.ISO8608("C"), 20.0, 4.0, 0.1, seed=1, method=method)
    assert s.z.shape == (41, 201) and s.x[0] == 0.0 and s.x[-1] == pytest.approx(20.0)
    np.testing.assert_allclose(s.y, np.linspace(-2.0, 2.0, 41), atol=1e-12)
    t = surface(rs.ISO8608("C"), 20.0, 4.0, 0.1, seed=1, method=method)
    assert np.array_equal(s.z, t.z)
    assert not np.allclose(surface(rs.ISO8608("C"), 20.0, 4.0, 0.1, seed=2, method=method).z,
                           s.z)
    assert s.seed == {"entropy": 1, "spawn_key": []} and s.method == method
    with pytest.raises(ValueError):
        s.z[0, 0] = 1.0


def test_track_rows_interpolation_and_bounds():
    s = surface(rs.ISO8608("C"), 10.0, 2.0, 0.1, seed=4)
    p = s.track(s.y[3])
    assert isinstance(p, rs.Profile) and np.array_equal(p.z, s.z[3])
    mid = 0.5 * (s.y[3] + s.y[4])
    np.testing.assert_allclose(s.track(mid).z, 0.5 * (s.z[3] + s.z[4]), rtol=1e-12)
    assert s.track(mid).meta["y_m"] == pytest.approx(mid)
    for bad in (1.01, -1.2, float("nan"), "left"):
        with pytest.raises(ValueError, match="y"):
            s.track(bad)


@pytest.mark.parametrize("kwargs, match", [
    ({"length": 0.0}, "length"),
    ({"length": -5.0}, "length"),
    ({"width": 0.0}, "width"),
    ({"width": float("inf")}, "width"),
    ({"dx": 0.0}, "dx"),
    ({"dx": 0.2}, "dx must be <= 1/\\(2\\*n_max\\)"),
    ({"dy": 0.2}, "dy must be <= 1/\\(2\\*n_max\\)"),
    ({"dy": -0.1}, "dy"),
    ({"width": 0.05}, "width must be >= dy"),
    ({"method": "spectral"}, "method"),
    ({"n_modes": 100}, "n_modes applies"),
    ({"pad": 0.5}, "pad"),
    ({"method": "randomization", "pad": 2.0}, "pad applies"),
    ({"method": "randomization", "n_modes": 0}, "n_modes"),
    ({"psd": rs.ISO8608("C", n_max=math.inf)}, "band-limited"),
])
def test_bad_input(kwargs, match):
    args = {"psd": rs.ISO8608("C"), "length": 10.0, "width": 2.0, "dx": 0.1}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        surface(**args)


def test_surface_at_and_surface_validation():
    psd = rs.ISO8608("C")
    with pytest.raises(ValueError, match="broadcast"):
        surface_at(psd, np.zeros(3), np.zeros(4), seed=1, grid=False)
    with pytest.raises(ValueError, match="x"):
        surface_at(psd, np.zeros((2, 2)), np.zeros(2), seed=1)
    with pytest.raises(ValueError, match="n_modes"):
        surface_at(psd, np.zeros(3), np.zeros(2), seed=1, n_modes=1.5)
    with pytest.raises(ValueError, match="shape"):
        Surface(x=np.arange(3.0), y=np.arange(2.0), z=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="increasing"):
        Surface(x=np.array([0.0, 2.0, 1.0]), y=np.arange(2.0), z=np.zeros((2, 3)))
    plan = fft_plan(psd, 11, 0.1, 1.0)
    with pytest.raises(ValueError, match="width"):
        fft_surface(plan, np.linspace(-1, 1, 3), np.random.default_rng(0))
    m = random_modes(psd, 10, seed=0)
    assert evaluate_modes(m, np.empty(0), np.zeros(2)).shape == (2, 0)


# ----------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------

def test_cli_surface_writes_crg_and_plot(tmp_path, capsys):
    pytest.importorskip("pyopencrg")
    import pyopencrg

    from roadsurf.cli import main

    out, fig = tmp_path / "road.crg", tmp_path / "road.png"
    rc = main(["surface", "--class", "C", "--length", "30", "--width", "4", "--dx", "0.1",
               "--seed", "1", "-o", str(out), "--plot", str(fig)])
    assert rc == 0, capsys.readouterr().err
    assert fig.stat().st_size > 10_000
    road = pyopencrg.read(str(out))
    s = surface(rs.ISO8608("C"), 30.0, 4.0, 0.1, seed=1)
    # KRBI stores float32: relative rounding 2^-24
    np.testing.assert_allclose(road.z.T, s.z, rtol=0, atol=np.abs(s.z).max() * 2.0**-23)
    assert "rms" in capsys.readouterr().out


@pytest.mark.parametrize("argv, match", [
    (["--width", "0"], "width"),
    (["--dx", "0.5"], "dx"),
    (["--offsets", "-3", "0.9"], "offsets"),
    (["-o", "/nonexistent-folder/road.crg"], "does not exist"),
    (["-o", "road.txt"], "-o/--output"),
])
def test_cli_surface_bad_input(tmp_path, capsys, monkeypatch, argv, match):
    from roadsurf.cli import main

    monkeypatch.chdir(tmp_path)
    rc = main(["surface", "--length", "10", "--width", "2", "--dx", "0.1", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and match in err and "Traceback" not in err
    assert err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []  # no partial file


def test_numba_kernels_are_module_level_and_cached_on_disk():
    """Regression (issue 12): the kernels were a closure compiled anew in every process
    (1.3-2.4 s per first call). Now module-level dispatchers with cache=True: a fresh
    process loads them from the on-disk cache (numba's cache-hit counter)."""
    import importlib
    import subprocess
    import sys

    mod = importlib.import_module("roadsurf.surface.randomization")   # where the kernels live

    for k in (mod._sum_points, mod._sum_rows, mod._sum_grid):
        assert type(k._cache).__name__ == "FunctionCache"     # NullCache without cache=True
    m = random_modes(rs.ISO8608("C"), 8, seed=1)
    evaluate_modes(m, np.arange(4) * 0.1, [0.0, 1.0])          # compiled + saved here
    evaluate_modes(m, np.arange(4) * 0.1, np.arange(4) * 0.1, grid=False)
    code = ("import importlib, numpy as np, roadsurf as rs\n"
            "mod = importlib.import_module('roadsurf.surface.randomization')\n"
            "m = mod.random_modes(rs.ISO8608('C'), 8, seed=1)\n"
            "mod.evaluate_modes(m, np.arange(4) * 0.1, [0.0, 1.0])\n"
            "mod.evaluate_modes(m, np.arange(4) * 0.1, np.arange(4) * 0.1, grid=False)\n"
            "print(sum(mod._sum_rows.stats.cache_hits.values()),"
            " sum(mod._sum_points.stats.cache_hits.values()),"
            " sum(mod._sum_rows.stats.cache_misses.values()))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=300).stdout.split()
    hits_rows, hits_points, misses = (int(v) for v in out)
    assert hits_rows >= 1 and hits_points >= 1 and misses == 0
