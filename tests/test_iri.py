"""IRI (ASTM E1926), HRI/MRI and IRI <-> spectrum, against references built here.

References are independent of roadsurf.iri: the quarter car's steady-state
response written from its equations of motion (a 2x2 complex solve), and a
time-domain integration with scipy's solve_ivp of the position-form equations
on a cubic-spline profile.
"""

from __future__ import annotations

import functools
import importlib
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import roadsurf as rs

iri_mod = importlib.import_module("roadsurf.iri")  # rs.iri is the function

K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15  # Golden Car (ASTM E1926), per unit sprung mass
V = 80.0 / 3.6


def _relative_amplitude(n: float) -> float:
    """|zs - zu| / |zr| of the Golden Car at spatial frequency n (steady state).

    From  -w^2 Zs + (i w c + k2)(Zs - Zu) = 0  and
          -mu w^2 Zu - (i w c + k2)(Zs - Zu) + k1 (Zu - Zr) = 0.
    """
    w = 2 * np.pi * n * V
    p = 1j * w * C + K2
    m = np.array([[-w**2 + p, -p], [-p, -MU * w**2 + p + K1]])
    zs, zu = np.linalg.solve(m, np.array([0.0, K1]))
    return abs(zs - zu)


# ----------------------------------------------------------------------------
# Closed forms
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("wavelength", [1.0, 2.5, 5.0, 10.0, 20.0])
def test_sinusoid_matches_closed_form(wavelength: float) -> None:
    # z = a sin(2 pi x / lam): the 0.25 m moving-average slope has amplitude
    # a 2 pi n sinc(n B) and the relative slope r a sinusoid of amplitude
    # A = that x |zs - zu|/|zr|; mean |r| = 2 A / pi. Segments after the first
    # 100 m are free of the start-up transient and hold whole periods.
    a, dx = 0.002, 0.05
    x = np.arange(round(1000.0 / dx) + 1) * dx
    z = a * np.sin(2 * np.pi * x / wavelength)
    n = 1.0 / wavelength
    expected = 1000 * 2 / np.pi * a * 2 * np.pi * n * abs(np.sinc(n * 0.25)) \
        * _relative_amplitude(n)
    seg = rs.iri(z, dx=dx, segment=100.0)
    # Tolerance: the mean of |sin| over 20..1000 samples per period differs from
    # 2/pi by <= (pi/N)^2/3 (3e-4 at lam = 1 m) and the linear interpolation of the
    # filtered profile between samples by O((pi n dx)^2) = 2.5e-3 at lam = 1 m.
    rtol = 2e-4 + 0.5 * (np.pi * n * dx) ** 2 + (np.pi * dx / wavelength) ** 2 / 3
    np.testing.assert_allclose(seg.iri[1:-1], expected, rtol=rtol)


def test_no_filter_at_coarse_spacing_and_init_slope() -> None:
    # dx >= 0.25 m: no moving average (k = 1). A pure grade z = g x gives r = 0 exactly
    # because the car starts in equilibrium on the 11 m slope: IRI 0 at any spacing.
    for dx in (0.05, 0.25, 0.3):
        x = np.arange(0, 60.0 + dx / 2, dx)
        assert rs.iri(0.03 * x, dx=dx) == pytest.approx(0.0, abs=1e-12)
    assert iri_mod._base_samples(0.3) == 1 and iri_mod._base_samples(0.25) == 1
    assert iri_mod._base_samples(0.05) == 5 and iri_mod._base_samples(0.1) == 3  # NINT(2.5)


# ----------------------------------------------------------------------------
# Independent time integration
# ----------------------------------------------------------------------------

def _solve_quarter_car(z: np.ndarray, dx: float, smooth: bool):
    """solve_ivp of the position-form quarter car on the moving-averaged profile
    (cubic spline if ``smooth``, else linear between samples), started in
    equilibrium on the 11 m lead-in slope. Returns (solution, sample abscissae)."""
    k = max(1, math.floor(0.25 / dx + 0.5)) if dx < 0.25 else 1  # Fortran NINT
    ps = np.convolve(z, np.ones(k) / k, mode="valid")  # samples at x_i + (k-1) dx / 2
    xs = np.arange(ps.size) * dx
    road = CubicSpline(xs, ps) if smooth else (lambda x: np.interp(x, xs, ps))
    i11 = math.floor(11.0 / dx + 0.5)
    s0 = (z[i11] - z[0]) / (i11 * dx)

    def rhs(t: float, y: np.ndarray) -> list[float]:
        zs, vs, zu, vu, _ = y
        f = C * (vs - vu) + K2 * (zs - zu)
        return [vs, -f, vu, (f - K1 * (zu - road(V * t))) / MU, abs(vs - vu)]

    sol = solve_ivp(rhs, (0.0, xs[-1] / V), [ps[0], V * s0, ps[0], V * s0, 0.0],
                    method="DOP853", rtol=1e-10, atol=1e-13,
                    max_step=min(dx, 0.05) / V, t_eval=xs / V)
    return sol, xs


@pytest.mark.parametrize(("road_class", "seed", "dx"),
                         [("B", 1, 0.05), ("C", 2, 0.05), ("D", 3, 0.025), ("C", 4, 0.025)])
def test_iri_matches_solve_ivp(road_class: str, seed: int, dx: float) -> None:
    # the required check: the "true" IRI of the smoothly (cubic) interpolated profile,
    # integral of |zs' - zu'| dt / L, within 0.5 %. They differ by the standard's
    # linear interpolation between samples and its rectangle-rule average, both
    # O((pi n dx)^2) where the car responds (n < 0.5 cycles/m): < 0.5 % for
    # dx <= 0.05 m (0.6 % at 0.1 m, 6 % at 0.3 m: coarse profiles need the exact
    # check below).
    p = rs.profile(rs.ISO8608(road_class), 80.0, dx, seed=seed)
    sol, xs = _solve_quarter_car(p.z, dx, smooth=True)
    assert rs.iri(p) == pytest.approx(1000.0 * sol.y[4, -1] / xs[-1], rel=5e-3)


@pytest.mark.parametrize("dx", [0.1, 0.3, 0.5])
def test_state_transition_is_exact_for_linear_profile(dx: float) -> None:
    # The exact discretisation: on the filtered profile taken linear between samples
    # (the standard's model), the recursion equals the ODE solution at every sample
    # to the integrator's accuracy (rtol 1e-10; the input's slope kinks at the
    # samples limit it to ~1e-7 of max |r|), whatever dx; a discretisation error
    # would be O(dt^2 w^2) ~ 1e-3 here.
    n_max = min(2.83, 0.5 / dx)
    p = rs.profile(rs.ISO8608("C", n_max=n_max), 50.0, dx, seed=9)
    sol, _ = _solve_quarter_car(p.z, dx, smooth=False)
    r_ode = (sol.y[1, 1:] - sol.y[3, 1:]) / V
    _, r = iri_mod.rectified_slope(p)
    np.testing.assert_allclose(r[0], r_ode, rtol=0, atol=1e-6 * np.abs(r_ode).max())


# ----------------------------------------------------------------------------
# Inputs, segments, tracks
# ----------------------------------------------------------------------------

def test_inputs_profile_array_tracks_and_segments() -> None:
    psd = rs.ISO8608("C")
    t = rs.tracks(psd, [-0.915, 0.915], 400.0, 0.05, coherence="isotropic", seed=5)
    per_track = rs.iri(t)
    assert per_track.shape == (2,)
    assert per_track[0] == rs.iri(t.track(0)) == rs.iri(t.z[0], dx=0.05)
    assert per_track[1] == rs.iri(t.z[1], x=t.x)
    seg = rs.iri(t, segment=100.0)
    assert seg.iri.shape == (2, 4) and len(seg) == 4
    np.testing.assert_allclose(seg.start, [0, 100, 200, 300])
    np.testing.assert_allclose(seg.end, [100, 200, 300, 400])
    # equal-size segments: the mean of the segment IRIs is the whole-profile IRI
    # (steps are assigned by the centre of their 0.25 m base; counts differ by <= 1)
    np.testing.assert_allclose(seg.iri.mean(axis=1), per_track, rtol=2e-3)
    rows = seg.rows()
    assert rows[0][:2] == (0.0, 100.0) and len(rows[0]) == 4
    # a partial last segment is reported with its own end
    s2 = rs.iri(t.track(0), segment=150.0)
    np.testing.assert_allclose(s2.end, [150, 300, 400])
    # HRI / MRI
    assert rs.mri(t) == pytest.approx(per_track.mean(), rel=1e-12)
    assert rs.hri(t) == rs.iri(t.z.mean(axis=0), dx=0.05)
    assert rs.hri(t) < rs.mri(t)
    same = rs.tracks(psd, [-0.915, 0.915], 400.0, 0.05, coherence="identical", seed=5)
    assert rs.hri(same) == pytest.approx(rs.iri(same.track(0)), rel=1e-12)


def test_irregular_x_is_resampled() -> None:
    # A 5 m sinusoid sampled at jittered x (mean step 0.05 m) is linearly resampled to
    # 0.05 m: its IRI equals the closed form to the interpolation error, O((pi dx/lam)^2).
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.uniform(0.03, 0.07, 20000))
    z = 0.002 * np.sin(2 * np.pi * x / 5.0)
    ref = rs.iri(0.002 * np.sin(2 * np.pi * (x[0] + np.arange(20000) * 0.05) / 5.0), dx=0.05)
    assert rs.iri(z, x=x) == pytest.approx(ref, rel=3e-3)
    assert rs.iri(z, x=x, dx=0.1) == pytest.approx(ref, rel=5e-3)


@pytest.mark.parametrize(("call", "word"), [
    (lambda: rs.iri(np.zeros(200), dx=0.05), "11 m"),
    (lambda: rs.iri(np.r_[np.zeros(500), np.nan], dx=0.05), "profile"),
    (lambda: rs.iri(np.zeros(500), dx=0.05, segment=0.0), "segment"),
    (lambda: rs.iri(np.zeros(500), dx=0.05, segment=-10.0), "segment"),
    (lambda: rs.iri(np.zeros(500)), "dx"),
    (lambda: rs.iri(np.zeros(500), dx=-0.05), "dx"),
    (lambda: rs.ISO8608.from_iri(0.0), "iri"),
    (lambda: rs.ISO8608.from_iri(-2.0), "iri"),
    (lambda: rs.ISO8608("C").expected_iri(length=0.0), "length"),
    (lambda: rs.hri(rs.profile(rs.ISO8608("C"), 50.0, 0.05, seed=1)), "tracks"),
])
def test_bad_input_names_the_parameter(call, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        call()


# ----------------------------------------------------------------------------
# IRI <-> spectrum
# ----------------------------------------------------------------------------

def test_slope_gain_continuous_and_discrete() -> None:
    n = np.array([0.02, 0.054, 0.2, 0.45, 1.0, 2.0])
    ref = np.array([(2 * np.pi * f * np.sinc(f * 0.25) * _relative_amplitude(f)) ** 2
                    for f in n])
    np.testing.assert_allclose(iri_mod.slope_gain(n), ref, rtol=1e-12)
    # the discrete algorithm's gain tends to the continuous one as dx -> 0, at
    # second order in (pi n dx) (linear interpolation between samples)
    for dx in (0.05, 0.025):
        err = np.abs(iri_mod.slope_gain(n, dx) / ref - 1)
        assert np.all(err <= 0.5 * (np.pi * n * dx) ** 2 + 1e-9)


def test_expected_iri_scaling_and_from_iri() -> None:
    a, c = rs.ISO8608("A").expected_iri(), rs.ISO8608("C").expected_iri()
    assert c == pytest.approx(4 * a, rel=1e-12)  # IRI ~ sqrt(Gd(n0)); C = 16 x A
    psd = rs.ISO8608.from_iri(3.0, w=2.0)
    assert psd.expected_iri() == pytest.approx(3.0, rel=1e-12)
    assert psd.gd0 == pytest.approx(rs.ISO8608("A").gd0 * (3.0 / a) ** 2, rel=1e-12)
    two = rs.TwoSlopePSD(gd0=1e-4).scaled_to_iri(4.0)
    assert isinstance(two, rs.TwoSlopePSD) and two.expected_iri() == pytest.approx(4.0)
    tab = rs.TabulatedPSD([0.01, 0.3, 3.0], [1e-3, 1e-6, 1e-8]).scaled_to_iri(2.5, dx=0.05)
    assert tab.expected_iri(dx=0.05) == pytest.approx(2.5)


def test_ensemble_mean_and_spread_match_expected_iri() -> None:
    # 200 seeded Gaussian profiles (rayleigh amplitudes: the Gaussian model of the
    # theory). Mean within 2 standard errors of expected_iri(dx); the sample std
    # within 3 of its own standard errors (1/sqrt(2(N-1)) = 5 %) of iri_std.
    psd, length, dx, n = rs.ISO8608("C"), 300.0, 0.05, 200
    seeds = np.random.SeedSequence(14).spawn(n)
    vals = np.array([rs.iri(rs.profile(psd, length, dx, seed=s, amplitudes="rayleigh"))
                     for s in seeds])
    e = psd.expected_iri(length=length - 0.25, dx=dx)
    se = vals.std(ddof=1) / math.sqrt(n)
    assert abs(vals.mean() - e) < 2 * se
    assert vals.std(ddof=1) == pytest.approx(e.std, rel=3 / math.sqrt(2 * (n - 1)))


def test_expected_hri_ordering_and_ensemble() -> None:
    # identical tracks: HRI = IRI; independent: IRI / sqrt 2; isotropic in between.
    psd, b = rs.ISO8608("C"), 1.83
    e_iri = psd.expected_iri()
    e_ind = psd.expected_hri(b, "independent")
    e_iso = psd.expected_hri(b, functools.partial(rs.coherence, psd))
    assert psd.expected_hri(b, "identical") == pytest.approx(e_iri, rel=1e-12)
    assert e_ind == pytest.approx(e_iri / math.sqrt(2), rel=1e-12)
    assert e_iri > e_iso > e_ind
    # ensemble of isotropic tracks: mean HRI within 3 standard errors of the theory
    # (dx = 0.05 m algorithm), 40 seeded pairs of 400 m
    seeds = np.random.SeedSequence(7).spawn(40)
    h = np.array([rs.hri(rs.tracks(psd, [-b / 2, b / 2], 400.0, 0.05, seed=s,
                                   amplitudes="rayleigh")) for s in seeds])
    e = psd.expected_hri(b, functools.partial(rs.coherence, psd), dx=0.05)
    assert abs(h.mean() - e) < 3 * h.std(ddof=1) / math.sqrt(h.size)


# ----------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------

def test_cli_iri_profile_tracks_and_segments(tmp_path, capsys) -> None:
    from roadsurf.cli import main

    t_file = tmp_path / "t.erd"
    assert main(["tracks", "--iri", "3.0", "--length", "300", "--seed", "1",
                 "-o", str(t_file)]) == 0
    out = capsys.readouterr().out
    assert "ensemble target 3.000" in out
    t = rs.Tracks.load(t_file)
    # the generated spectrum is the one whose expected IRI is 3 m/km
    assert t.psd.expected_iri() == pytest.approx(3.0, rel=1e-9)
    assert main(["iri", str(t_file)]) == 0
    out = capsys.readouterr().out
    assert f"IRI track 1: {rs.iri(t)[1]:.4f}" in out
    assert f"HRI (tracks 0, 1): {rs.hri(t):.4f}" in out
    table = tmp_path / "seg.csv"
    assert main(["iri", str(t_file), "--segment", "100", "-o", str(table)]) == 0
    c = rs.files.read_columns(table, x_column=None)
    np.testing.assert_allclose(c["iri0_m_per_km"], rs.iri(t, segment=100.0).iri[0], rtol=1e-15)
    p_file = tmp_path / "p.csv"
    assert main(["profile", "--iri", "2.0", "--w", "2.5", "--length", "100", "--seed", "2",
                 "-o", str(p_file)]) == 0
    p = rs.Profile.load(p_file)
    assert p.psd.w == 2.5 and p.psd.expected_iri() == pytest.approx(2.0, rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["iri", "{t}", "--segment", "0", "-o", "{out}"],
    ["iri", "{short}"],
    ["iri", "{missing}"],
    ["profile", "--iri", "-1", "-o", "{out}"],
    ["profile", "--iri", "3", "--class", "C", "-o", "{out}"],
])
def test_cli_bad_input_exit_2_no_file(tmp_path, capsys, argv) -> None:
    from roadsurf.cli import main

    t_file = tmp_path / "t.csv"
    rs.profile(rs.ISO8608("C"), 50.0, 0.05, seed=1).save(t_file)
    short = tmp_path / "short.csv"
    rs.profile(rs.ISO8608("C"), 5.0, 0.05, seed=1).save(short)
    out = tmp_path / "out.csv"
    args = [a.format(t=t_file, out=out, short=short, missing=tmp_path / "nope.csv")
            for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("roadsurf: error:")
    assert not out.exists()


def test_docs_iso_table_is_the_codes() -> None:
    # docs/iri.md quotes the table printed by docs/figures/iri_figures.py: it must not rot.
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("iri_figures",
                                                  root / "docs" / "figures" / "iri_figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = (root / "docs" / "iri.md").read_text()
    quoted = text.split("<!-- iri-table:start -->\n")[1].split("\n<!-- iri-table:end -->")[0]
    assert quoted == mod.iso_table()


def test_study_road_accepts_iri() -> None:
    import copy

    from vbi_backends.study import Study, StudyError
    from vbi_backends.study.definition import road_psd

    base = {
        "study": {"name": "t", "seed": 11, "samples": 2},
        "grid": {"speeds": [20.0], "descriptions": ["isotropic"], "backends": ["vertical"]},
        "road": {"iri": 3.0, "w": 2.5, "dx": 0.1},
        "bridge": {"type": "beam", "spans": [25.0]},
        "vehicle": {"type": "h20_44"},
        "task": {"function": "vbi_backends.study.tasks:synthetic_task"},
    }
    st = Study.from_dict(copy.deepcopy(base))
    psd = road_psd(st.road)
    assert isinstance(psd, rs.ISO8608) and psd.w == 2.5
    assert psd.expected_iri() == pytest.approx(3.0, rel=1e-12)
    for road, word in (({"iri": 0.0}, "iri"), ({"iri": -1.0}, "iri"),
                       ({"iri": 3.0, "class": "C"}, "exactly one of")):
        d = copy.deepcopy(base)
        d["road"] = road
        with pytest.raises(StudyError, match=word):
            Study.from_dict(d)
