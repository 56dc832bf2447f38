"""Property-based tests (hypothesis) of the roadsurf chain (issue 12).

Random valid spectra (the built-ins and a user subclass overriding only
``_shape``), lengths, spacings, offsets, separations and seeds go through
profile -> file -> read back and fit -> JSON -> tracks; random invalid inputs
must raise ``ValueError`` naming the parameter (never another exception type).
Examples are few (max_examples 20-25) so that the default run stays fast; every
run is reproducible (``derandomize=True``: hypothesis draws from a fixed seed).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import roadsurf as rs
from roadsurf.coherence import CoherenceFit
from roadsurf.io import read_tracks
from roadsurf.profiles import fft_grid

SETTINGS = settings(max_examples=20, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


class UserPSD(rs.RoadPSD):
    """A user spectrum: overrides only ``_shape`` (rolls off below nc, power law above)."""

    def __init__(self, gd0: float, nc: float, w: float, n_min: float, n_max: float) -> None:
        self.gd0, self.nc, self.w = gd0, nc, w
        self._set_band(n_min, n_max)

    def _shape(self, n: np.ndarray) -> np.ndarray:
        return self.gd0 * ((0.1**2 + self.nc**2) / (n**2 + self.nc**2)) ** (self.w / 2)


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


@st.composite
def spectra(draw: st.DrawFn) -> rs.RoadPSD:
    n_min = draw(_log_uniform(0.005, 0.1))
    n_max = draw(_log_uniform(0.6, 5.0))
    gd0 = draw(_log_uniform(1e-6, 1e-2))
    kind = draw(st.sampled_from(["iso", "two", "tab", "user"]))
    if kind == "iso":
        return rs.ISO8608(gd0=gd0, w=draw(st.floats(1.2, 3.5)), n_min=n_min, n_max=n_max)
    if kind == "two":
        return rs.TwoSlopePSD(gd0, draw(st.floats(1.2, 3.5)), draw(st.floats(1.0, 3.0)),
                              n0=draw(_log_uniform(0.02, 0.5)), n_min=n_min, n_max=n_max)
    if kind == "tab":
        k = draw(st.integers(2, 12))
        n = np.geomspace(n_min, n_max, k)
        slopes = np.asarray(draw(st.lists(st.floats(1.0, 3.0), min_size=k - 1, max_size=k - 1)))
        lg = np.log(gd0) - np.concatenate([[0.0], np.cumsum(slopes * np.diff(np.log(n)))])
        return rs.TabulatedPSD(n, np.exp(lg))
    return UserPSD(gd0, draw(_log_uniform(0.01, 0.3)), draw(st.floats(1.5, 3.0)), n_min, n_max)


def _same_spectrum(back: rs.RoadPSD | None, psd: rs.RoadPSD) -> None:
    if isinstance(psd, UserPSD):  # written tabulated (RoadPSD.to_dict), read as a table
        assert isinstance(back, rs.TabulatedPSD) and back.band == psd.band
        n = np.geomspace(psd.n_min, psd.n_max, 301)
        # 1025-knot log-log table: (d ln n)^2 / 8 |d2 ln Gd| <= 1e-5 for these shapes
        np.testing.assert_allclose(back(n), psd(n), rtol=2e-5)
    else:
        assert back == psd  # the built-ins store their parameters exactly


# ----------------------------------------------------------------------------
# profile -> file -> read back
# ----------------------------------------------------------------------------

@SETTINGS
@given(psd=spectra(), length=_log_uniform(1.0, 300.0), frac=st.floats(0.2, 1.0),
       seed=st.integers(0, 2**32 - 1), suffix=st.sampled_from([".npz", ".csv", ".json"]))
def test_profile_file_round_trip(tmp_path_factory, psd, length, frac, seed, suffix):
    dx = frac / (2.0 * psd.n_max)
    p = rs.profile(psd, length, dx, seed=seed)
    assert p.z.shape == (round(length / dx) + 1,) and np.all(np.isfinite(p.z))
    # every FFT bin carries its exact share: the bins add up to the band variance
    grid = fft_grid(psd, length, dx)
    assert grid.bin_variance.sum() == pytest.approx(psd.variance(), rel=1e-9)
    path = tmp_path_factory.mktemp("p") / f"p{suffix}"
    q = rs.Profile.load(p.save(path))
    if suffix == ".npz":
        np.testing.assert_array_equal(q.z, p.z)  # bit-exact
        np.testing.assert_array_equal(q.x, p.x)
    else:  # text: shortest round-trip repr of each float
        np.testing.assert_allclose(q.z, p.z, rtol=1e-15, atol=1e-300)
    _same_spectrum(q.psd, psd)
    assert q.seed == p.seed
    # the same seed regenerates the same profile from the stored spectrum (built-ins)
    if not isinstance(psd, UserPSD):
        np.testing.assert_array_equal(rs.profile(q.psd, length, dx, seed=seed).z, p.z)


@SETTINGS
@given(psd=spectra(), offsets=st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=4,
                                       unique=True).map(sorted),
       seed=st.integers(0, 2**32 - 1),
       coherence=st.sampled_from(["identical", "independent", "callable"]))
def test_tracks_file_round_trip(tmp_path_factory, psd, offsets, seed, coherence):
    if min(np.diff(offsets)) < 1e-3:
        offsets = list(np.arange(len(offsets)) * 0.5 - 1.0)
    coh = (lambda n, b: np.exp(-2 * np.pi * n * b)) if coherence == "callable" else coherence
    dx = 0.5 / psd.n_max
    t = rs.tracks(psd, offsets, 20.0, dx, coherence=coh, seed=seed)
    np.testing.assert_array_equal(t.z[0], rs.profile(psd, 20.0, dx, seed=seed).z)
    u = read_tracks(t.save(tmp_path_factory.mktemp("t") / "t.npz"))
    np.testing.assert_array_equal(u.z, t.z)
    assert u.y.tolist() == [float(v) for v in offsets]
    _same_spectrum(u.psd, psd)


# ----------------------------------------------------------------------------
# fit -> JSON -> tracks
# ----------------------------------------------------------------------------

@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(gd0=_log_uniform(1e-5, 1e-3), w=st.floats(1.5, 3.0), n_max=_log_uniform(1.0, 4.0),
       b=st.lists(_log_uniform(0.5, 3.0), min_size=1, max_size=2, unique=True),
       model=st.sampled_from(list(rs.coherence_models())),
       b_eval=_log_uniform(0.01, 20.0), seed=st.integers(0, 2**32 - 1))
def test_fit_json_tracks_chain(gd0, w, n_max, b, model, b_eval, seed):
    psd = rs.ISO8608(gd0=gd0, w=w, n_min=0.02, n_max=n_max)
    fit = rs.fit_coherence(psd, b=b, model=model, n=np.geomspace(0.02, n_max, 30))
    back = CoherenceFit.from_json(fit.to_json())
    n = np.geomspace(0.02, n_max, 200)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # far separations: warned clip
            g = back(n, b_eval)
    assert np.all(np.isfinite(g)) and np.all(np.abs(g) <= 1.0)
    off = [0.0, float(b[0])]
    t = rs.tracks(psd, off, 30.0, 0.5 / n_max, coherence=back, seed=seed)
    np.testing.assert_array_equal(t.z[0], rs.profile(psd, 30.0, 0.5 / n_max, seed=seed).z)
    assert t.coherence == f"fit:{model}"


# ----------------------------------------------------------------------------
# Invalid input: ValueError naming the parameter, never another exception
# ----------------------------------------------------------------------------

_BAD_NUMBERS = st.one_of(st.floats(max_value=0.0), st.just(math.nan), st.just(math.inf),
                         st.text(max_size=3), st.none(), st.lists(st.floats(), max_size=2))


@SETTINGS
@given(bad=_BAD_NUMBERS, which=st.sampled_from(["length", "dx"]))
def test_bad_sampling_names_the_parameter(bad, which):
    kw = {"length": 10.0, "dx": 0.1, which: bad}
    with pytest.raises(ValueError, match=which):
        rs.profile(rs.ISO8608("C"), kw["length"], kw["dx"], seed=1)


@SETTINGS
@given(offsets=st.one_of(
    st.lists(st.floats(-5, 5), min_size=2, max_size=5).filter(
        lambda v: any(b <= a for a, b in itertools.pairwise(v))),  # not strictly increasing
    st.lists(st.sampled_from([math.nan, math.inf, -math.inf]), min_size=1, max_size=3),
    st.just([]), st.text(min_size=1, max_size=3),
    st.lists(st.lists(st.floats(-1, 1), min_size=2, max_size=2), min_size=2, max_size=2)))
def test_bad_offsets_name_the_parameter(offsets):
    with pytest.raises(ValueError, match="offsets"):
        rs.tracks(rs.ISO8608("C"), offsets, 10.0, 0.1, seed=1)


@SETTINGS
@given(n=st.one_of(
    st.lists(_log_uniform(0.02, 2.0), min_size=0, max_size=4),       # too few
    st.lists(_log_uniform(0.02, 2.0), min_size=6, max_size=9, unique=True).map(
        lambda v: sorted(v, reverse=True)),                          # reversed
    st.lists(st.sampled_from([math.nan, math.inf, -1.0, 0.0]), min_size=6, max_size=6),
    st.text(min_size=1, max_size=4)))
def test_bad_fit_frequencies_name_the_parameter(n):
    with pytest.raises(ValueError, match=r"^n must"):
        rs.fit_coherence(rs.ISO8608("C"), b=[1.83], n=n)


@SETTINGS
@given(d=st.one_of(
    st.dictionaries(st.sampled_from(["type", "gd0", "w", "n_min", "n_max", "n", "gd", "x"]),
                    st.one_of(st.floats(allow_nan=True), st.text(max_size=3), st.none(),
                              st.sampled_from(["ISO8608", "TwoSlopePSD", "TabulatedPSD"]),
                              st.lists(st.floats(), max_size=3)), max_size=5),
    st.text(max_size=4), st.lists(st.integers(), max_size=2)))
def test_bad_spectrum_dicts_are_value_errors(d):
    try:
        psd = rs.psd_from_dict(d)
    except ValueError:
        return
    # the few random dicts that ARE valid spectra must work
    assert isinstance(psd, rs.RoadPSD) and psd.variance() >= 0
