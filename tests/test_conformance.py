"""Conformance suite (issue 12): a user-defined spectrum through every public roadsurf path.

The spectrum below is defined HERE, as a user would: a :class:`roadsurf.RoadPSD`
subclass that overrides ONLY ``_shape`` (and sets its band). Every check compares
a result with an independent reference computed in this file (scipy quadrature of
``psd(n)``, a direct quadrature of the isotropic cross-PSD, the FFT draw-order
contract), not just "no exception".

Its band is narrow (0.05 - 1 cycles/m) and the grids small: the isotropic 2D
machinery costs in proportion to the ~1024 pieces of the tabulation of a generic
``_shape`` (docs/profiles.md, "Your own spectrum"); the 2D surface paths are
marked slow for that reason.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy import integrate, special

import roadsurf as rs
from roadsurf.coherence import CoherenceFit
from roadsurf.io import read_tracks
from roadsurf.isotropic import isotropic_spectrum
from roadsurf.profiles import (
    bin_variances,
    fft_grid,
    fft_synthesize,
    harmonic_bins,
    spectral_noise,
)
from roadsurf.tracks import _iso_on_bins

N_MIN, N_MAX = 0.05, 1.0
LENGTH, DX = 40.0, 0.25


class SmoothTwoSlope(rs.RoadPSD):
    """``Gd = gd0 u^-w2 ((1 + u^-2)/2)^((w1 - w2)/2)``, ``u = n/n0``: slope w1 below n0,
    w2 above, with a smooth (not kinked) transition; ``Gd(n0) = gd0``."""

    def __init__(self, gd0: float = 256e-6, n0: float = 0.1, w1: float = 2.5,
                 w2: float = 1.5, n_min: float = N_MIN, n_max: float = N_MAX) -> None:
        self.gd0, self.n0, self.w1, self.w2 = gd0, n0, w1, w2
        self._set_band(n_min, n_max)

    def _shape(self, n: np.ndarray) -> np.ndarray:
        u = n / self.n0
        return self.gd0 * u ** (-self.w2) * ((1.0 + u**-2) / 2.0) ** ((self.w1 - self.w2) / 2)


PSD = SmoothTwoSlope()


def quad_var(psd: rs.RoadPSD, lo: float, hi: float) -> float:
    """Reference variance: adaptive quadrature of psd(n) in n (rel. 1e-12)."""
    return integrate.quad(lambda n: float(psd(n)), lo, hi, epsabs=0, epsrel=1e-12,
                          limit=400)[0]


def direct_s12(psd: rs.RoadPSD, n: float, b: float) -> float:
    """Reference cross-PSD by quadrature of S12 = Gd(n) - 2 pi b int_0^S Gd(sqrt(n^2+s^2))
    J1(2 pi b s) ds, S = sqrt(n_max^2 - n^2) (the isotropic integral after the m-integral
    and one integration by parts; scipy quad, not the library's panels)."""
    big_s = math.sqrt(psd.n_max**2 - n * n)
    val = integrate.quad(lambda s: float(psd(math.hypot(n, s))) * special.j1(2 * math.pi * b * s),
                         0.0, big_s, limit=400, epsabs=0, epsrel=1e-12)[0]
    return float(psd(n)) - 2 * math.pi * b * val


# ----------------------------------------------------------------------------
# The spectrum itself
# ----------------------------------------------------------------------------

def test_variance_and_with_band_match_quadrature():
    assert PSD.variance() == pytest.approx(quad_var(PSD, N_MIN, N_MAX), rel=1e-10)
    assert PSD.variance(0.07, 0.3) == pytest.approx(quad_var(PSD, 0.07, 0.3), rel=1e-10)
    q = PSD.with_band(0.06, 0.8)
    assert type(q) is SmoothTwoSlope and q.band == (0.06, 0.8) and PSD.band == (N_MIN, N_MAX)
    assert q.variance() == pytest.approx(quad_var(PSD, 0.06, 0.8), rel=1e-10)
    assert q == SmoothTwoSlope(n_min=0.06, n_max=0.8) and q != PSD


def test_tabulation_is_built_once_and_is_what_the_2d_spectrum_uses(monkeypatch):
    psd = SmoothTwoSlope(gd0=300e-6)
    calls = []
    shape = SmoothTwoSlope._shape

    def counting(self, n):
        calls.append(np.size(n))
        return shape(self, n)

    monkeypatch.setattr(SmoothTwoSlope, "_shape", counting)
    # the hard band n_outer = n_max: the 2D spectrum is the inverse Abel transform of the
    # tabulation itself (the default outer band adds the last piece's continuation, tested
    # in test_isotropic.py against closed forms)
    iso = isotropic_spectrum(psd, n_outer=N_MAX)
    built = len(calls)
    iso2 = isotropic_spectrum(psd, n_outer=N_MAX)
    # the second 2D spectrum (each rs.surface / coherence builds one) reuses the table:
    # only the edge value Gd(n_max) is evaluated again, no re-tabulation
    assert len(calls) - built <= 1 and sum(calls[built:]) <= 1
    pw = psd.piecewise()
    assert pw is psd.piecewise() and not pw.exact
    np.testing.assert_array_equal(iso._a, pw.knots[:-1])
    np.testing.assert_array_equal(iso2._w, pw.w)
    # 2D (= any line's) variance V2 = int Gd n / sqrt(n^2 - n_min^2) dn; reference by quad
    # in n = n_min cosh t (smooth); tolerance: the tabulation's ~4e-6 error in Gd
    t_max = math.acosh(N_MAX / N_MIN)
    v2 = integrate.quad(lambda t: float(shape(psd, np.array([N_MIN * math.cosh(t)]))[0])
                        * N_MIN * math.cosh(t), 0.0, t_max, epsrel=1e-12, limit=400)[0]
    assert iso.variance == pytest.approx(v2, rel=2e-5)


# ----------------------------------------------------------------------------
# Profiles
# ----------------------------------------------------------------------------

def test_fft_profile_carries_exact_bin_variances():
    grid = fft_grid(PSD, LENGTH, DX)
    e = (grid.k0 + np.arange(grid.nf + 1) - 0.5) * grid.dn
    ref = np.array([quad_var(PSD, max(a, N_MIN), min(b, N_MAX)) for a, b in itertools.pairwise(e)])
    np.testing.assert_allclose(grid.bin_variance, ref, rtol=1e-10)
    assert grid.bin_variance.sum() == pytest.approx(PSD.variance(), rel=1e-10)
    # the draw-order contract: profile = synthesis of sqrt(2 v) xi, xi the first noise draw
    p = rs.profile(PSD, LENGTH, DX, seed=3)
    xi = spectral_noise(np.random.default_rng(np.random.SeedSequence(3)), grid.nf,
                        "deterministic")
    np.testing.assert_allclose(p.z, fft_synthesize(grid, np.sqrt(2 * ref) * xi),
                               rtol=1e-9, atol=1e-9 * np.max(np.abs(p.z)))
    assert p.psd is PSD and p.method == "fft"


def test_harmonic_profile_bins_sum_to_the_variance():
    p = rs.profile(PSD, LENGTH, DX, seed=4, method="harmonic", amplitudes="rayleigh")
    edges = harmonic_bins(PSD, LENGTH)
    v = bin_variances(PSD, edges)
    assert v.sum() == pytest.approx(quad_var(PSD, N_MIN, N_MAX), rel=1e-10)
    for i in (0, v.size // 2, v.size - 1):
        assert v[i] == pytest.approx(quad_var(PSD, edges[i], edges[i + 1]), rel=1e-10)
    assert p.z.shape == (161,) and np.all(np.isfinite(p.z)) and p.method == "harmonic"


def test_estimate_psd_and_classify_see_the_spectrum():
    p = rs.profile(PSD, 40000.0, 0.5, seed=11)
    n, gd = rs.estimate_psd(p.x, p.z, nperseg=4096)
    for lo, hi in [(0.1, 0.2), (0.2, 0.4), (0.4, 0.8)]:
        sel = (n >= lo) & (n < hi)
        ratio = np.mean(gd[sel]) / np.mean(PSD(n[sel]))
        # band mean over >= 200 Welch bins of 19 averages each: relative sd < 2 %;
        # 8 % allows 4 sd plus the Hann window's smoothing of the curved spectrum
        assert ratio == pytest.approx(1.0, abs=0.08), (lo, hi)
    c = rs.classify(p.x, p.z, n_min=0.1, n_max=0.8)
    # the straight-line fit in log-log through a spectrum whose slope runs 2.5 -> 1.5:
    # gd0 near Gd(0.1) = 256e-6 and w between the two slopes
    assert c.gd0 == pytest.approx(256e-6, rel=0.3) and 1.4 < c.w < 2.2
    assert c.road_class == rs.iso_class(c.gd0)


# ----------------------------------------------------------------------------
# Cross-PSD, coherence, fit
# ----------------------------------------------------------------------------

def test_cross_psd_and_coherence_match_the_isotropic_integral():
    n = np.array([0.06, 0.15, 0.4, 0.9])
    for b in (0.5, 1.83):
        # reference: the isotropic integral of the user spectrum up to n_max (hard band,
        # n_outer = n_max: the direct quadrature needs no continuation of the spectrum)
        s12 = rs.cross_psd(PSD, n, b, n_outer=N_MAX)
        ref = np.array([direct_s12(PSD, v, b) for v in n])
        # the J1 route's 16-node panels: ~1e-10 of Gd
        np.testing.assert_allclose(s12, ref, rtol=0, atol=1e-9 * float(PSD(n).max()))
        np.testing.assert_allclose(rs.coherence(PSD, n, b, n_outer=N_MAX), ref / PSD(n),
                                   atol=1e-8)
        # the default outer band on the user spectrum: a coherence in [-1, 1] decaying
        # towards 0 at short wavelengths (no return to 1 at n_max)
        g = rs.coherence(PSD, np.geomspace(N_MIN, N_MAX, 200), b)
        assert np.all(np.abs(g) <= 1.0) and abs(g[-1]) < 0.1 and g[0] > 0.5
    np.testing.assert_array_equal(rs.coherence(PSD, n, 0.0), np.ones(4))


@pytest.fixture(scope="module")
def fit() -> CoherenceFit:
    return rs.fit_coherence(PSD, b=[1.0, 1.83], n=np.geomspace(N_MIN, N_MAX, 40))


def test_fit_coherence_json_round_trip(fit, tmp_path):
    exact = rs.coherence(PSD, fit.n[None, :], fit.b[:, None])
    g = fit(fit.n[None, :], fit.b[:, None])
    assert np.max(np.abs(g - exact)) == pytest.approx(fit.max_error, rel=1e-6)
    assert fit.max_error < 0.05 and np.all(np.abs(g) <= 1.0)
    path = tmp_path / "fit.json"
    path.write_text(fit.to_json())
    back = CoherenceFit.from_json(path)
    np.testing.assert_array_equal(back(fit.n, 1.4), fit(fit.n, 1.4))   # JSON: exact
    src = rs.psd_from_dict(back.source["psd"])  # the spectrum, tabulated (RoadPSD.to_dict)
    nn = np.geomspace(N_MIN, N_MAX, 333)
    np.testing.assert_allclose(src(nn), PSD(nn), rtol=1e-5)


# ----------------------------------------------------------------------------
# Tracks: every coherence option
# ----------------------------------------------------------------------------

OFFSETS = [-0.5, 0.5]


@pytest.fixture(scope="module")
def iso_tracks() -> rs.Tracks:
    return rs.tracks(PSD, OFFSETS, LENGTH, DX, seed=5)  # default: isotropic


def test_tracks_isotropic_default(iso_tracks):
    np.testing.assert_array_equal(iso_tracks.z[0], rs.profile(PSD, LENGTH, DX, seed=5).z)
    assert iso_tracks.coherence == "isotropic" and iso_tracks.psd is PSD
    # the interpolated table used on the FFT bins vs the semi-analytical coherence
    n = np.geomspace(N_MIN, N_MAX, 57)
    np.testing.assert_allclose(_iso_on_bins(PSD, n, 1.0), rs.coherence(PSD, n, 1.0), atol=1e-6)


@pytest.mark.parametrize("option", ["identical", "independent", "fit", "callable"])
def test_tracks_other_options(option, fit):
    coh = {"fit": fit, "callable": lambda n, b: np.exp(-2 * np.pi * n * b)}.get(option, option)
    t = rs.tracks(PSD, OFFSETS, LENGTH, DX, coherence=coh, seed=5)
    np.testing.assert_array_equal(t.z[0], rs.profile(PSD, LENGTH, DX, seed=5).z)
    if option == "identical":
        np.testing.assert_array_equal(t.z[1], t.z[0])
    else:
        assert not np.allclose(t.z[1], t.z[0])
        assert np.std(t.z[1]) > 0


@pytest.mark.slow
def test_tracks_surface_option_and_surfaces():
    """The 2D paths (~1 min each for a generic spectrum: see the module docstring)."""
    t = rs.tracks(PSD, OFFSETS, 10.0, DX, coherence="surface", seed=6, n_modes=300)
    z = rs.surface_at(PSD, t.x, np.asarray(OFFSETS), 6, n_modes=300)
    np.testing.assert_array_equal(t.z, z)
    s = rs.surface(PSD, 10.0, 1.0, DX, seed=7)
    assert s.z.shape == (5, 41) and s.psd is PSD
    # the FFT plan's half-plane modes (k and -k together) carry the whole 2D variance
    # V2 of the tabulated spectrum; tolerance: the cell rule's 1e-6 on smooth cells
    from roadsurf.surface import fft_plan

    plan = fft_plan(PSD, s.nx, DX, 1.0)
    assert plan.half_plane_variance().sum() == pytest.approx(
        isotropic_spectrum(PSD).variance, rel=1e-5)


# ----------------------------------------------------------------------------
# Files: Profile, Tracks, Surface
# ----------------------------------------------------------------------------

def _same_spectrum(back: rs.RoadPSD | None) -> None:
    assert isinstance(back, rs.TabulatedPSD) and back.band == PSD.band
    nn = np.geomspace(N_MIN, N_MAX, 501)
    # log-log table of the 1025 knots: (d ln n)^2 / 8 |d2 ln Gd| ~ 4e-6
    np.testing.assert_allclose(back(nn), PSD(nn), rtol=1e-5)


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_profile_and_tracks_files(tmp_path, suffix, iso_tracks):
    p = rs.profile(PSD, LENGTH, DX, seed=8)
    q = rs.Profile.load(p.save(tmp_path / f"p{suffix}"))
    if suffix == ".npz":
        np.testing.assert_array_equal(q.z, p.z)
    else:
        np.testing.assert_allclose(q.z, p.z, rtol=1e-15, atol=1e-18)
    _same_spectrum(q.psd)
    u = read_tracks(iso_tracks.save(tmp_path / f"t{suffix}"))
    assert u.y.tolist() == OFFSETS and u.coherence == "isotropic"
    np.testing.assert_allclose(u.z, iso_tracks.z, rtol=1e-15, atol=1e-18)
    _same_spectrum(u.psd)


@pytest.mark.parametrize("suffix", [".npz", ".crg"])
def test_surface_files(tmp_path, suffix):
    if suffix == ".crg":
        pytest.importorskip("pyopencrg")
    rng = np.random.default_rng(9)
    s = rs.Surface(x=np.arange(41) * DX, y=np.linspace(-0.5, 0.5, 5),
                   z=rng.normal(0, 1e-3, (5, 41)), psd=PSD, method="fft")
    back = rs.Surface.load(s.save(tmp_path / f"s{suffix}"))
    if suffix == ".npz":
        np.testing.assert_array_equal(back.z, s.z)
    else:  # KRBI: float32 heights
        np.testing.assert_allclose(back.z, s.z, rtol=0, atol=1e-9)
    _same_spectrum(back.psd)


# ----------------------------------------------------------------------------
# CLI paths reachable from files made with the user spectrum
# ----------------------------------------------------------------------------

def test_cli_on_files_from_a_user_spectrum(tmp_path, capsys, fit):
    from roadsurf.cli import main

    prof = rs.profile(PSD, 2000.0, DX, seed=12).save(tmp_path / "p.csv")
    assert main(["psd", str(prof), "--n-min", "0.1", "--n-max", "0.8"]) == 0
    assert main(["plot", str(prof), "-o", str(tmp_path / "p.png")]) == 0
    pair = rs.tracks(PSD, [-0.9, 0.9], 2000.0, DX, coherence=fit, seed=13)
    pair_csv = pair.save(tmp_path / "pair.csv")
    fj = tmp_path / "measured.json"
    assert main(["fit-coherence", "--measured", str(pair_csv), "--model", "exp-power",
                 "-o", str(fj)]) == 0
    assert rs.CoherenceFit.from_json(fj).b.tolist() == [1.8]
    sj = tmp_path / "semi.json"
    sj.write_text(fit.to_json())
    out = tmp_path / "t.npz"
    assert main(["tracks", "--coherence", str(sj), "--length", "50", "--seed", "1",
                 "-o", str(out)]) == 0
    assert read_tracks(out).coherence == f"fit:{fit.model}"
    assert json.loads(sj.read_text())["source"]["psd"]["source"].endswith("SmoothTwoSlope")
    capsys.readouterr()


@pytest.mark.slow
def test_docs_user_spectrum_example_runs():
    """The "Your own spectrum" block of docs/profiles.md runs as written (~30 s: the
    isotropic tracks table and the fit on the full ISO band)."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "profiles.md").read_text()
    block = text.split("## Your own spectrum", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    ns: dict = {}
    exec(compile(block, "docs/profiles.md", "exec"), ns)
    psd = ns["psd"]
    assert psd.variance() == pytest.approx(quad_var(psd, 0.011, 2.83), rel=1e-10)
