"""Coherent wheel tracks: pairing with profile(), ensemble coherence and PSD vs target."""

from __future__ import annotations

import importlib
import math
import warnings

import numpy as np
import pytest
from scipy import signal

import roadsurf as rs
from roadsurf.coherence import coherence, fit_coherence
from roadsurf.io import read_tracks, write_tracks
from roadsurf.isotropic import outer_band
from roadsurf.profiles import fft_grid
from roadsurf.tracks import Tracks, _iso_on_bins, tracks

PSD = rs.ISO8608("C")
OFF = [-0.915, 0.915]
B = 1.83
LENGTH, DX, NPERSEG = 2000.0, 0.05, 2048


def _hann_kernel(f: np.ndarray, n: np.ndarray) -> np.ndarray:
    """|W(f - n)|^2 of scipy's periodic Hann window (length NPERSEG, spacing DX).

    Exact DTFT: w_m = 1/2 - 1/4 e^{2 pi i m/N} - 1/4 e^{-2 pi i m/N}, so W is a sum of
    three Dirichlet kernels D(t) = sum_m e^{-i m t} = (1 - e^{-i N t}) / (1 - e^{-i t}).
    """
    big_n = NPERSEG
    t = 2 * np.pi * np.subtract.outer(f, n) * DX

    def dirichlet(u: np.ndarray) -> np.ndarray:
        den = 1 - np.exp(-1j * u)
        small = np.abs(den) < 1e-12
        return np.where(small, big_n, (1 - np.exp(-1j * big_n * u)) / np.where(small, 1, den))

    d = 2 * np.pi / big_n
    w = 0.5 * dirichlet(t) - 0.25 * dirichlet(t + d) - 0.25 * dirichlet(t - d)
    return np.abs(w) ** 2


def expected_welch(gamma_bins_fn, f: np.ndarray, length: float) -> tuple[np.ndarray, ...]:
    """Exact expectation of the Welch auto- and cross-PSD (detrend=False) of tracks whose
    FFT bins carry variance ``var_j`` and coherence ``gamma_j``: the spectral-window
    convolution (no statistical or resolution approximation)."""
    g = fft_grid(PSD, length, DX)
    sel = (g.n > f.min() - 0.2) & (g.n < f.max() + 0.2)  # Hann |W|^2 ~ 1e-12 beyond
    # one-sided density scaling of scipy.signal.welch: 2 |DTFT|^2 / (fs sum w^2), and a
    # cosine of variance v contributes (v/2) |W(f - n)|^2 (the image at f + n is ~1e-12)
    m = np.arange(NPERSEG)
    norm = DX / np.sum((0.5 - 0.5 * np.cos(2 * np.pi * m / NPERSEG)) ** 2)
    k = _hann_kernel(f, g.n[sel]) * norm
    gam = gamma_bins_fn(g.n[sel])
    return k @ g.bin_variance[sel], k @ (g.bin_variance[sel] * gam)


def ensemble(gen, seeds, pair=(0, 1)):
    """Welch spectra of each realisation: n, S11, S22, Re S12 (M, nf) and the averages."""
    rows = []
    for s in seeds:
        t = gen(s)
        kw = dict(fs=1 / DX, window="hann", nperseg=NPERSEG, detrend=False)
        i, j = pair
        n, a = signal.welch(t.z[i], **kw)
        _, b = signal.welch(t.z[j], **kw)
        _, c = signal.csd(t.z[i], t.z[j], **kw)
        rows.append((a, b, c.real))
    s11, s22, s12 = (np.array(v) for v in zip(*rows))
    n_seg = 1 + (t.nx - NPERSEG) // (NPERSEG // 2)
    k_tot = len(seeds) * n_seg / (1 + 2 * 0.1667**2)  # Hann 50 % overlap (Welch 1967)
    return n, s11, s22, s12, k_tot


def _jackknife_se(fn, *arrays):
    """Jackknife standard error over realisations (axis 0) of fn(sums...)."""
    m = arrays[0].shape[0]
    tot = [a.sum(axis=0) for a in arrays]
    loo = np.array([fn(*[t - a[i] for t, a in zip(tot, arrays)]) for i in range(m)])
    return np.sqrt((m - 1) / m * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))


def check_against_target(gen, gamma_fn, seeds, length=LENGTH, jackknife=False, pair=(0, 1)):
    n, s11, s22, s12, k_tot = ensemble(gen, seeds, pair)
    m = len(seeds)
    if jackknife:
        # a randomization surface has few modes per Welch bin: per-bin estimates are
        # heavy-tailed, so compare sums over 12 log bands (sums of expectations are exact)
        idx = np.flatnonzero((n >= 0.05) & (n <= 2.5))
        f = n[idx]
        e11, e12 = expected_welch(gamma_fn, f, length)
        band = np.minimum((np.log(f / 0.05) / np.log(2.5 / 0.05) * 12).astype(int), 11)
        agg = np.zeros((12, f.size))
        agg[band, np.arange(f.size)] = 1.0
        e11, e12 = agg @ e11, agg @ e12
        a, b, c = s11[:, idx] @ agg.T, s22[:, idx] @ agg.T, s12[:, idx] @ agg.T
    else:
        idx = np.flatnonzero((n >= 0.05) & (n <= 2.5))[::4]
        f = n[idx]
        e11, e12 = expected_welch(gamma_fn, f, length)
        a, b, c = s11[:, idx], s22[:, idx], s12[:, idx]

    def coh(x, y, z):
        return z / np.sqrt(x * y)

    est_gamma = coh(a.sum(0), b.sum(0), c.sum(0))
    target = e12 / e11
    if jackknife:
        # realisations are the independent samples (segments of one line share the
        # surface's modes, so they are not independent); 5 jackknife standard errors
        # (the SE itself is uncertain by ~1/sqrt(2M))
        sd = _jackknife_se(coh, a, b, c)
        psd_sd = [_jackknife_se(lambda x: x / m, v) / e11 for v in (a, b)]
        k = 5.0
    else:
        # Gaussian estimator statistics: sd(Re gamma) = (1 - gamma^2)/sqrt(2K) (delta
        # method, Bendat & Piersol ch. 9) + O(1/K) ratio bias; 4.5 sd per point, ~30
        # points -> false alarm ~2e-4
        sd = (1 - target**2) / np.sqrt(2 * k_tot) + 1.0 / k_tot
        psd_sd = [np.full(f.shape, 1.0 / np.sqrt(k_tot))] * 2  # Welch: relative 1/sqrt(K)
        k = 4.5
    assert np.all(np.abs(est_gamma - target) < k * sd), np.max(np.abs(est_gamma - target) / sd)
    # each track's PSD vs the exact expectation of the estimator
    for v, sdv in zip((a, b), psd_sd):
        ratio = v.sum(0) / m / e11
        assert np.all(np.abs(ratio - 1) < k * sdv), np.max(np.abs(ratio - 1) / sdv)
    return est_gamma, target


def _gen(coh, amplitudes="rayleigh"):
    return lambda s: tracks(PSD, OFF, LENGTH, DX, coherence=coh, seed=s, amplitudes=amplitudes)


# ----------------------------------------------------------------------------


@pytest.mark.parametrize("amplitudes", ["deterministic", "rayleigh"])
def test_track0_is_the_profile_for_every_option(amplitudes):
    p = rs.profile(PSD, 200.0, DX, seed=11, amplitudes=amplitudes)
    fit = fit_coherence(PSD, [1.0, 2.0], model="exp-power")
    for coh in ("isotropic", "identical", "independent", fit,
                lambda n, b: np.full(n.shape, 0.3)):
        with warnings.catch_warnings():  # exp-power is not positive definite for 3 tracks
            warnings.simplefilter("ignore", RuntimeWarning)
            t = tracks(PSD, [0.0, 1.0, 2.5], 200.0, DX, coherence=coh, seed=11,
                       amplitudes=amplitudes)
        np.testing.assert_array_equal(t.z[0], p.z)
        np.testing.assert_array_equal(t.x, p.x)
        assert t.z.shape == (3, p.nx) and t.y.tolist() == [0.0, 1.0, 2.5]


def test_identical_and_seeded_reproducibility():
    t = tracks(PSD, OFF, 500.0, DX, coherence="identical", seed=3)
    np.testing.assert_array_equal(t.z[0], t.z[1])
    a = tracks(PSD, OFF, 500.0, DX, seed=3)
    b = tracks(PSD, OFF, 500.0, DX, seed=3)
    np.testing.assert_array_equal(a.z, b.z)
    assert not np.array_equal(a.z[1], tracks(PSD, OFF, 500.0, DX, seed=4).z[1])


def test_ensemble_isotropic():
    _, target = check_against_target(
        _gen("isotropic"), lambda n: _iso_on_bins(PSD, n, B), range(48))
    assert target.max() > 0.7 and target.min() < 0.05  # a real test of the shape


def test_ensemble_independent():
    _, target = check_against_target(_gen("independent"), np.zeros_like, range(48))
    np.testing.assert_array_equal(target, 0.0)


def test_ensemble_fit_and_callable():
    fit = fit_coherence(PSD, [1.0, 1.83, 2.5], model="rational")
    check_against_target(_gen(fit), lambda n: fit(n, B), range(32))
    check_against_target(_gen(lambda n, b: -0.5 * np.exp(-n * b)),
                         lambda n: -0.5 * np.exp(-n * B), range(32))


def test_ensemble_three_tracks_every_pair():
    """N = 3 (Schur-complement factorisation): every pair has its own target coherence."""
    y = [-0.915, 0.0, 1.5]

    cache: dict[int, Tracks] = {}

    def gen(s):  # each realisation generated once, reused for the three pairs
        if s not in cache:
            cache[s] = tracks(PSD, y, LENGTH, DX, seed=s, amplitudes="rayleigh")
        return cache[s]

    for i, j in ((0, 1), (0, 2), (1, 2)):
        b = abs(y[i] - y[j])
        check_against_target(gen, lambda n, b=b: _iso_on_bins(PSD, n, b), range(24),
                             pair=(i, j))


def test_surface_option_is_paired_with_isotropic():
    """Regression (issue 13.4): 'surface' was an independent sample (another generator).

    Now its tracks are the wheel-path rows of surface_strip, i.e. 'isotropic' bit for bit,
    so paired differences between descriptions are differences of one road sample.
    """
    for off in (OFF, [-0.915, 0.0, 0.915], [0.3]):
        for amplitudes in ("deterministic", "rayleigh"):
            t = tracks(PSD, off, 100.0, DX, coherence="surface", seed=5, amplitudes=amplitudes)
            iso = tracks(PSD, off, 100.0, DX, coherence="isotropic", seed=5,
                         amplitudes=amplitudes)
            np.testing.assert_array_equal(t.z, iso.z)
            assert t.coherence == "surface" and t.meta["paired_with"] == "isotropic"
    np.testing.assert_array_equal(t.z[0], rs.profile(PSD, 100.0, DX, seed=5,
                                                     amplitudes="rayleigh").z)


@pytest.mark.parametrize("off", [OFF, [-0.915, 0.0, 0.915], [0.2]], ids=["2", "3", "1"])
def test_surface_strip_wheel_rows_are_the_isotropic_tracks(off):
    strip = rs.surface_strip(PSD, off, 100.0, DX, seed=7, amplitudes="rayleigh")
    iso = tracks(PSD, off, 100.0, DX, coherence="isotropic", seed=7, amplitudes="rayleigh")
    rows = strip.meta["wheel_rows"]
    np.testing.assert_array_equal(strip.z[rows], iso.z)       # bit-identical (the contract)
    np.testing.assert_array_equal(strip.y[rows], iso.y)
    assert np.all(np.diff(strip.y) > 0)
    # offsets +- j dy, j = 1..3 (half_width 0.15, dy 0.05); shared where strips overlap
    expect = np.unique(np.round(np.concatenate(
        [np.asarray(off)[:, None] + np.arange(-3, 4) * 0.05]).ravel(), 12))
    np.testing.assert_allclose(strip.y, expect, atol=1e-12)
    zero = rs.surface_strip(PSD, off, 100.0, DX, half_width=0.0, seed=7, amplitudes="rayleigh")
    np.testing.assert_array_equal(zero.z, iso.z)
    assert zero.meta["wheel_rows"] == list(range(len(off)))


def test_surface_strip_overlapping_patches_share_lines():
    strip = rs.surface_strip(PSD, [0.0, 0.1], 50.0, DX, seed=1)
    np.testing.assert_allclose(strip.y, np.arange(-3, 6) * 0.05, atol=1e-12)
    assert strip.meta["wheel_rows"] == [3, 5]
    with pytest.raises(ValueError, match="half_width"):
        rs.surface_strip(PSD, OFF, 50.0, DX, half_width=-0.1)
    with pytest.raises(ValueError, match="dy"):
        rs.surface_strip(PSD, OFF, 50.0, DX, dy=0.0)
    with pytest.raises(ValueError, match="distinct"):
        rs.surface_strip(PSD, [0.5, 0.5], 50.0, DX)


_STRIP: dict[int, Tracks] = {}


def _strip(s: int) -> Tracks:
    if s not in _STRIP:
        _STRIP[s] = rs.surface_strip(PSD, OFF, 1000.0, DX, seed=s, amplitudes="rayleigh")
    return _STRIP[s]


def test_surface_strip_ensemble_coherence_and_line_psd():
    """Seeded ensemble: every kind of pair has the semi-analytical coherence, every line Gd."""
    y = _strip(0).y
    row = {round(float(v), 6): i for i, v in enumerate(y)}
    pairs = [(-1.065, 0.915), (-1.065, -0.765), (-0.765, 0.765), (-0.965, -0.915)]
    for a, b in pairs:
        i, j = row[a], row[b]
        sep = abs(a - b)
        # Gaussian estimator statistics (4.5 sd, see check_against_target); the target is
        # the semi-analytical isotropic coherence on the bins, computed independently of
        # the strip's block factorisation
        check_against_target(_strip, lambda n, sep=sep: coherence(PSD, n, sep), range(24),
                             length=1000.0, pair=(i, j))


def test_surface_strip_has_no_lateral_seam():
    """Adjacent lines (dy apart) differ as the isotropic surface says, wheel row or not.

    E[mean_x (z_{i+1} - z_i)^2] = sum_bins var_k 2 (1 - gamma(n_k, dy)) exactly (stationary);
    a seam (extra lines not conditioned on the wheel line) would double it at the wheel row.
    """
    g = fft_grid(PSD, 1000.0, DX)
    gam = coherence(PSD, np.clip(g.n, PSD.n_min, PSD.n_max), 0.05)
    expect = float(np.sum(g.bin_variance * 2 * (1 - gam)))
    ms = np.array([np.mean(np.diff(_strip(s).z, axis=0) ** 2, axis=1) for s in range(24)])
    steps = np.diff(_strip(0).y)
    inside = np.abs(steps - 0.05) < 1e-9                # within a patch (not across lanes)
    assert np.count_nonzero(inside) == 12
    mean = ms[:, inside].mean(axis=0)
    se = ms[:, inside].std(axis=0, ddof=1) / np.sqrt(ms.shape[0])
    # 4.5 standard errors of the seeded ensemble mean (24 realisations)
    assert np.all(np.abs(mean - expect) < 4.5 * se), (mean / expect, se / expect)
    assert np.all(se < 0.05 * expect)                   # the check has power


def test_isotropic_interpolation_accuracy():
    psd2 = rs.TwoSlopePSD(road_class="C")
    rng = np.random.default_rng(0)
    for psd in (PSD, psd2):
        n = np.sort(rng.uniform(psd.n_min, psd.n_max, 80))
        for b in (0.5, 1.83, 3.0, 8.0):
            # documented accuracy of the cubic-spline tables: 1e-6
            assert np.max(np.abs(_iso_on_bins(psd, n, b) - coherence(psd, n, b))) < 1e-6


def test_many_kink_spectrum_coherence_at_the_bins_agrees_with_the_tables(monkeypatch):
    # a TabulatedPSD of many points (a user spectrum saved by to_dict has 1025) has a kink
    # at every point: its spline tables cost ~120 coherence nodes a piece (minutes a
    # separation at 1024 pieces), so beyond DIRECT_KINKS the coherence is evaluated at
    # the bins themselves. Both routes approximate the same gamma: the tables within
    # their documented 1e-6 (measured 5e-12; it was 1.4e-5 right below a kink, where a
    # node an ulp from the kink set the spline's slope), the direct route exactly
    rt = importlib.import_module("roadsurf.tracks")   # the module (rs.tracks is the function)
    knots = np.geomspace(0.011, 2.83, 48)
    psd = rs.TabulatedPSD(knots, 256e-6 * (0.1**2 + 0.05**2) / (knots**2 + 0.05**2),
                          n_min=0.011, n_max=2.83)
    assert psd.kinks().size > rt.DIRECT_KINKS
    n = np.clip(fft_grid(psd, 120.0, DX).n, psd.n_min, psd.n_max)
    nodes = []
    real = rt._coherence

    def counting(p, f, b, **kw):
        nodes.append(np.size(f))
        return real(p, f, b, **kw)

    monkeypatch.setattr(rt, "_coherence", counting)
    rt._iso_direct.cache_clear()
    direct = _iso_on_bins(psd, n, B)
    assert sum(nodes) == np.unique(n).size                 # one evaluation per distinct bin
    np.testing.assert_array_equal(direct, real(psd, np.unique(n), B)[np.searchsorted(
        np.unique(n), n)])
    monkeypatch.setattr(rt, "DIRECT_KINKS", 10**9)          # the table route
    nodes.clear()
    table = _iso_on_bins(psd, n, B)
    assert sum(nodes) > 100 * (psd.kinks().size + 1) > np.unique(n).size
    assert np.max(np.abs(table - direct)) < 1e-6
    # a spectrum of few kinks keeps its tables (the built-in spectra)
    nodes.clear()
    monkeypatch.setattr(rt, "DIRECT_KINKS", 32)
    rt._iso_table.cache_clear()
    two = rs.TwoSlopePSD(road_class="C")
    _iso_on_bins(two, n, 0.77)
    assert sum(nodes) == sum(x.size for x in rt._iso_nodes(two, 0.77, outer_band(two, None)))


def test_three_tracks_isotropic_matrix_is_valid():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t = tracks(PSD, [-1.0, 0.0, 1.0, 2.0], 300.0, DX, seed=1)
    assert t.z.shape == (4, 6001) and "coherence_repair" not in t.meta


def test_indefinite_closed_form_is_repaired_with_warning():
    # gamma = 0.95 at b = 1 and 2 but -0.9 at b = 3 is not a valid correlation matrix
    def bad(n, b):
        return np.full(n.shape, -0.9 if b > 2.5 else 0.95)

    with pytest.warns(RuntimeWarning, match="repaired.*largest change"):
        t = tracks(PSD, [0.0, 1.0, 2.0, 3.0], 200.0, DX, coherence=bad, seed=1)
    assert 0 < t.meta["coherence_repair"] < 2
    np.testing.assert_array_equal(t.z[0], rs.profile(PSD, 200.0, DX, seed=1).z)


def test_csv_round_trip(tmp_path):
    t = tracks(PSD, OFF, 50.0, DX, seed=2)
    p = write_tracks(tmp_path / "t.csv", t)
    head = p.read_text().splitlines()
    assert any(line.startswith("# offsets_m: [-0.915, 0.915]") for line in head)
    assert "x_m,z0_m,z1_m" in head
    u = read_tracks(p)
    np.testing.assert_array_equal(u.z, t.z)
    np.testing.assert_array_equal(u.y, t.y)
    assert u.psd == PSD and u.coherence == "isotropic"
    assert isinstance(Tracks.load(p), Tracks)


def test_bad_input():
    with pytest.raises(ValueError, match="distinct"):
        tracks(PSD, [0.5, 0.5], 50.0, DX)
    with pytest.raises(ValueError, match="finite"):
        tracks(PSD, [0.0, math.nan], 50.0, DX)
    with pytest.raises(ValueError, match="coherence must be one of"):
        tracks(PSD, OFF, 50.0, DX, coherence="gauss")
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        tracks(PSD, OFF, 50.0, DX, coherence=lambda n, b: np.full(n.shape, 1.5))
    with pytest.raises(ValueError, match="shape"):
        tracks(PSD, OFF, 50.0, DX, coherence=lambda n, b: np.ones(3))
    with pytest.raises(ValueError, match="dx"):
        tracks(PSD, OFF, 50.0, 0.5)
    with pytest.raises(ValueError, match="n_modes"):
        tracks(PSD, OFF, 50.0, DX, n_modes=10)
    with pytest.raises(ValueError, match="n_modes"):
        tracks(PSD, OFF, 50.0, DX, coherence="surface", n_modes=10)
    with pytest.raises(ValueError, match="n_outer"):
        tracks(PSD, OFF, 50.0, DX, coherence="independent", n_outer=30.0)
    with pytest.raises(ValueError, match="n_outer"):
        tracks(PSD, OFF, 50.0, DX, n_outer=1.0)


# ----------------------------------------------------------------------------
# CLI end to end
# ----------------------------------------------------------------------------

def test_cli_tracks_and_fit_end_to_end(tmp_path, capsys):
    from roadsurf.cli import main

    csv, png = tmp_path / "tracks.csv", tmp_path / "tracks.png"
    rc = main(["tracks", "--class", "C", "--offsets", "-0.915,0.915", "--coherence",
               "isotropic", "--length", "200", "--dx", "0.05", "--seed", "1", "-o", str(csv),
               "--plot", str(png)])
    assert rc == 0 and csv.is_file() and png.stat().st_size > 1000
    t = read_tracks(csv)
    np.testing.assert_array_equal(t.z[0], rs.profile(PSD, 200.0, 0.05, seed=1).z)
    assert t.y.tolist() == [-0.915, 0.915]
    fit_json, fit_png = tmp_path / "fit.json", tmp_path / "fit.png"
    rc = main(["fit-coherence", "--class", "C", "--b", "0.5,1.83,3", "--model", "edge-matern",
               "-o", str(fit_json), "--plot", str(fit_png)])
    assert rc == 0 and fit_png.is_file()
    fit = rs.CoherenceFit.from_json(fit_json)
    assert fit.max_error <= 0.01 and fit.b.tolist() == [0.5, 1.83, 3.0]
    out2 = tmp_path / "t2.npz"
    assert main(["tracks", "--coherence", str(fit_json), "--seed", "2", "-o", str(out2)]) == 0
    t2 = read_tracks(out2)
    assert t2.coherence == "fit:edge-matern"
    # measured pair (b from the file's offsets), fitted inside the recorded band
    mj = tmp_path / "measured.json"
    long_csv = tmp_path / "long.csv"
    assert main(["tracks", "--length", "4000", "--dx", "0.1", "--seed", "3", "--amplitudes",
                 "rayleigh", "-o", str(long_csv)]) == 0
    assert main(["fit-coherence", "--measured", str(long_csv), "--model", "bessel",
                 "-o", str(mj)]) == 0
    mf = rs.CoherenceFit.from_json(mj)
    assert mf.source["kind"] == "measured" and mf.b.tolist() == [1.83]
    # isotropic tracks: the fitted Matern w is near the spectrum's w = 2; tolerance: 5
    # standard errors + 0.3 for the band-edge oscillation an x-only model cannot follow
    assert abs(mf.values["w"] - 2.0) < 5 * mf.params["w"].stderr + 0.3
    capsys.readouterr()


@pytest.mark.parametrize("argv, match", [
    (["tracks", "--offsets", "1,1"], "distinct"),
    (["tracks", "--offsets", "0,nan"], "finite"),
    (["tracks", "--offsets", "0.915,-0.915"], "strictly increasing"),
    (["tracks", "--coherence", "gaussian"], "--coherence must be one of"),
    (["fit-coherence", "--b", "1.0", "--model", "nope"], "model must be one of"),
    (["fit-coherence", "--b", "-1.0"], "finite positive"),
    (["fit-coherence", "--b", "inf"], "finite positive"),
])
def test_cli_bad_input_exit_2_no_file(tmp_path, capsys, argv, match):
    from roadsurf.cli import main

    out = tmp_path / ("o.json" if argv[0] == "fit-coherence" else "o.csv")
    png = tmp_path / "o.png"
    assert main([*argv, "-o", str(out), "--plot", str(png)]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_measured_pair_bad_files(tmp_path, capsys):
    from roadsurf.cli import main

    ragged = tmp_path / "ragged.csv"
    ragged.write_text("x_m,z0_m,z1_m\n" + "".join(
        f"{i * 0.1},{math.sin(i)},{math.cos(i)}\n" for i in range(100)) + "10.0,0.1\n")
    nonuni = tmp_path / "nonuniform.csv"
    nonuni.write_text("x_m,z0_m,z1_m\n" + "".join(
        f"{(i * 0.1) ** 1.1},{math.sin(i)},{math.cos(i)}\n" for i in range(100)))
    for f in (ragged, nonuni):
        out = tmp_path / "fit.json"
        assert main(["fit-coherence", "--measured", str(f), "--b", "1.8", "-o", str(out)]) == 2
        assert not out.exists()
    assert "error" in capsys.readouterr().err


# ----------------------------------------------------------------------------
# Issue 12, item 7: one rule for track offsets (rs.tracks and vbi.Scenario)
# ----------------------------------------------------------------------------

def test_offsets_must_be_one_dimensional():
    with pytest.raises(ValueError, match="offsets must be a 1-D sequence"):
        tracks(PSD, [[-1.0, 0.0], [0.5, 1.0]], 50.0, 0.05, seed=1)  # was flattened to 4 tracks


@pytest.mark.parametrize("offsets", [[0.915, -0.915], [0.0, 1.0, 0.5], [1.0, -1.0, -2.0]])
def test_offsets_must_be_strictly_increasing(offsets):
    with pytest.raises(ValueError, match=r"offsets must be strictly increasing .*right to left"):
        tracks(PSD, offsets, 50.0, 0.05, seed=1)
    with pytest.raises(ValueError, match="offsets must be strictly increasing"):
        tracks(PSD, offsets, 50.0, 0.05, coherence="surface", seed=1)


def test_increasing_offsets_are_accepted_by_the_scenario():
    """What rs.tracks accepts, vbi.Scenario(road=...) accepts (it needs increasing y)."""
    import vbi_backends as vbi

    t = tracks(PSD, [-0.915, 0.915], 60.0, 0.05, seed=1)
    br = vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0, n_elements=10)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0, road=t)
    assert sc.road is t


def test_isotropic_table_accurate_next_to_n_min():
    """Regression: gamma bends sharply just above the cut at n_min; the spline nodes (log
    spaced only) missed it by 1.7e-5 (ISO C) to 5e-4 (band 0.05-1) there."""
    for psd in (PSD, rs.ISO8608("C", n_min=0.05, n_max=1.0)):
        n = psd.n_min * (1.0 + np.geomspace(1e-4, 0.3, 60))
        for b in (0.5, 1.83):
            # documented accuracy of the cubic-spline tables: 1e-6
            assert np.max(np.abs(_iso_on_bins(psd, n, b) - coherence(psd, n, b))) < 1e-6


def test_surface_strip_reuses_its_conditional_factor_bit_for_bit():
    # every sample of a strip shares M and S (same spectrum, geometry, outer band): the
    # second seed is drawn with the cached factors, and equals a draw with the cache empty
    import importlib

    tr = importlib.import_module("roadsurf.tracks")   # rs.tracks is the function

    kw = dict(half_width=0.2, seed=2)
    tr._STRIP_FACTORS.clear()
    first = tr.surface_strip(PSD, [-0.9, 0.9], 60.0, 0.05, half_width=0.2, seed=1)
    assert len(tr._STRIP_FACTORS) == 1
    cached = tr.surface_strip(PSD, [-0.9, 0.9], 60.0, 0.05, **kw)
    assert len(tr._STRIP_FACTORS) == 1
    tr._STRIP_FACTORS.clear()
    fresh = tr.surface_strip(PSD, [-0.9, 0.9], 60.0, 0.05, **kw)
    np.testing.assert_array_equal(cached.z, fresh.z)
    assert not np.array_equal(first.z, fresh.z)
    m, sq = next(iter(tr._STRIP_FACTORS.values()))
    assert not (m.flags.writeable or sq.flags.writeable)
    for length in (40.0, 41.0, 42.0, 43.0, 44.0):      # at most 4 strips are kept
        tr.surface_strip(PSD, [-0.9, 0.9], length, 0.05, half_width=0.1, seed=1)
    assert len(tr._STRIP_FACTORS) == tr._STRIP_CACHE_ITEMS
