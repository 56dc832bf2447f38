"""Semi-analytical cross-PSD / coherence, closed-form models and fits."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special

import roadsurf as rs
from roadsurf.coherence import (
    CoherenceFit,
    coherence,
    coherence_models,
    cross_psd,
    estimate_coherence,
    fit_coherence,
    get_model,
)
from roadsurf.coherence.semi_analytical import _m_route
from roadsurf.isotropic import isotropic_spectrum

UNBOUNDED = dict(n_min=0.0, n_max=math.inf)


def test_design_reference_value():
    # DESIGN.md: w = 2, b = 1.83 m, n = 0.1 -> x K1(x) = 0.541
    x = 2 * math.pi * 0.1 * 1.83
    assert x * special.k1(x) == pytest.approx(0.5409, abs=1e-4)
    psd = rs.ISO8608("C", **UNBOUNDED)
    assert coherence(psd, 0.1, 1.83) == pytest.approx(x * special.k1(x), rel=1e-12)
    assert round(float(coherence(psd, 0.1, 1.83)), 3) == 0.541


@pytest.mark.parametrize("w", [1.5, 2.0, 2.5, 3.5])
def test_numerical_route_matches_bessel_k(w):
    """QUADPACK on the defining m-integral of S2r vs the closed-form Matern coherence."""
    psd = rs.ISO8608(gd0=256e-6, w=w, **UNBOUNDED)
    n = np.array([0.02, 0.1, 0.4, 1.5])
    for b in (0.5, 1.83, 3.0):
        num = coherence(psd, n, b, method="quad")
        nu = w / 2
        x = 2 * math.pi * n * b
        exact = 2 ** (1 - nu) / special.gamma(nu) * x**nu * special.kv(nu, x)
        # brief: 1e-6; QAWF with epsabs 1e-13 of the scale reaches ~1e-12
        np.testing.assert_allclose(num, exact, rtol=0, atol=1e-6)
        np.testing.assert_allclose(coherence(psd, n, b), exact, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("psd", [rs.ISO8608("C"), rs.TwoSlopePSD(road_class="B"),
                                 rs.TabulatedPSD([0.01, 0.1, 1.0, 3.0],
                                                 [2e-2, 2e-4, 3e-6, 2e-7])],
                         ids=["iso", "two-slope", "tabulated"])
def test_j1_route_matches_direct_integral(psd):
    """Band-limited: J1 route (GL) vs QUADPACK on 4 int S2r(sqrt(n^2+m^2)) cos(2 pi m b) dm."""
    iso = isotropic_spectrum(psd)
    n = np.array([psd.n_min, 0.03, 0.0999, 0.1001, 0.5, 2.0, 0.999 * psd.n_max])
    for b in (0.5, 1.83, 3.0):
        s12, err = cross_psd(psd, n, b, full_output=True)
        ref = np.array([_m_route(iso, v, b) for v in n])
        # both routes accurate to ~1e-11 of Gd (different singularity handling)
        np.testing.assert_allclose(s12, ref, rtol=0, atol=1e-9 * psd(n).max())
        assert np.all(err <= 1e-8 * psd(n))


def test_limits_and_symmetry():
    psd = rs.ISO8608("C")
    n = np.geomspace(psd.n_min, psd.n_max, 40)
    np.testing.assert_array_equal(coherence(psd, n, 0.0), np.ones_like(n))
    b = np.array([0.3, 1.0, 2.5])
    g = coherence(psd, n[:, None], b)
    # symmetry in b: the mirrored pair of lines (offsets swapped in sign) is the same
    # configuration -- tracks at [0, +b] and [-b, 0] get the same second track
    for bb in (0.9, 1.83):
        t_pos = rs.tracks(psd, [0.0, bb], 100.0, 0.05, seed=4)
        t_neg = rs.tracks(psd, [-bb, 0.0], 100.0, 0.05, seed=4)
        np.testing.assert_array_equal(t_pos.z, t_neg.z)
    # and the defining integral evaluated with the SIGNED separation (test-side quad,
    # m = M sin(th) removes the edge singularity at n_outer) equals the library's value at
    # |b| (on the hard band: 8x fewer oscillations than the default band, where this quad
    # only reaches ~1e-6)
    iso = isotropic_spectrum(psd, n_outer=psd.n_max)
    nv, bv = 0.2, -1.3
    big_m = math.sqrt(iso.n_outer**2 - nv**2)

    def f(th: float) -> float:
        m = big_m * math.sin(th)
        return 4 * float(iso(np.array([math.hypot(nv, m)]))[0]) * math.cos(
            2 * math.pi * m * bv) * big_m * math.cos(th)

    ref, _ = integrate.quad(f, 0.0, math.pi / 2, limit=800, epsrel=1e-11)
    assert coherence(psd, nv, abs(bv), n_outer=psd.n_max) == pytest.approx(ref / psd(nv),
                                                                           abs=1e-8)
    iso = isotropic_spectrum(psd)
    assert np.all(np.abs(g) <= 1.0)
    # gamma -> 0 as x grows: the Matern part vanishes and the outer-edge part is bounded
    # by (n / n_outer)^w (1 + 1/(2 pi b n_outer)) (two-term asymptotics, see the docs)
    nn = np.array([0.05, 0.2, 0.5, 2.83])
    gb = coherence(psd, nn, 60.0)
    assert np.all(np.abs(gb) < 1.1 * (nn / iso.n_outer) ** 2 + 1e-6)
    unb = rs.ISO8608("C", **UNBOUNDED)
    assert abs(coherence(unb, 1.0, 10.0)) < 1e-20
    # decreasing in b at fixed mid-band n (Matern part dominates there)
    gm = coherence(psd, 0.1, np.linspace(0.0, 3.0, 31))
    assert np.all(np.diff(gm) < 0)
    # the former hard band (n_outer = n_max): at n = n_max only the wave vector along
    # the line remains -> gamma = 1; with the default outer band it has decayed
    assert coherence(psd, psd.n_max, 2.0, n_outer=psd.n_max) == pytest.approx(1.0, abs=1e-12)
    assert abs(coherence(psd, psd.n_max, 2.0)) < 0.005
    assert np.isnan(coherence(psd, 3.0, 1.0))


def matern_reference(n, b, w):
    """DESIGN.md closed form 2^(1-w/2)/Gamma(w/2) x^(w/2) K_{w/2}(x), from scipy directly."""
    x = 2 * math.pi * n * b
    nu = w / 2
    return 2 ** (1 - nu) / special.gamma(nu) * x**nu * special.kv(nu, x)


@pytest.mark.parametrize("psd", [rs.ISO8608("A"), rs.ISO8608("C"), rs.ISO8608("H"),
                                 rs.ISO8608(gd0=256e-6, w=2.5)], ids=["A", "C", "H", "w2.5"])
def test_coherence_matches_matern_on_reporting_band(psd):
    """Issue 13.1 target: |gamma - M_w| <= 0.005 on the reporting band, b in [0.5, 3] m."""
    n = np.geomspace(psd.n_min, psd.n_max, 300)[None, :]
    b = np.linspace(0.5, 3.0, 26)[:, None]
    g = coherence(psd, n, b)
    err = np.abs(g - matern_reference(n, b, psd.w))
    # the outer cut leaves ~ (n/n_outer)^w J0(2 pi b n_outer): measured 0.0012 (w = 2),
    # 0.0004 (w = 2.5); the J1 route's own error is ~1e-11
    assert err.max() <= 0.005
    # decays to 0 in the top octave (no return to 1): at n_max, b >= 0.5 m, M_w < 0.01
    assert np.all(np.abs(g[:, -1]) < 0.02)


def test_hard_band_coherence_returns_to_one_regression():
    """Regression (issue 13.1): the former rule (n_outer = n_max) fails the target."""
    psd = rs.ISO8608("C")
    old = coherence(psd, np.array([2.0, 2.8]), 1.83, n_outer=psd.n_max)
    np.testing.assert_allclose(old, [-0.081, -0.26], atol=0.01)   # the old rule's values
    new = coherence(psd, np.array([2.0, 2.8]), 1.83)
    np.testing.assert_allclose(new, matern_reference(np.array([2.0, 2.8]), 1.83, 2.0),
                               atol=0.005)
    with pytest.raises(ValueError, match="n_outer"):
        coherence(psd, 1.0, 1.0, n_outer=1.0)


def test_coherence_is_scale_free_in_gd0():
    n = np.geomspace(0.011, 2.83, 25)
    ga = coherence(rs.ISO8608("A"), n, 1.83)
    gh = coherence(rs.ISO8608("H"), n, 1.83)
    np.testing.assert_allclose(ga, gh, rtol=0, atol=1e-13)


def test_models_registry():
    names = coherence_models()
    assert set(names) >= {"bessel", "exp-power", "rational", "edge-matern"}
    for name in names:
        m = get_model(name)
        assert m.spec.source and m.spec.formula == names[name]
        pars = m.make_params()
        assert all(np.isfinite(p.min) and np.isfinite(p.max) for p in pars.values())
        assert len(pars) <= 4
    with pytest.raises(ValueError, match="model must be one of"):
        get_model("gauss")


@pytest.mark.parametrize("name, true", [
    ("bessel", {"w": 2.37}),
    ("exp-power", {"a": 1.7, "p": 1.35}),
    ("rational", {"a": 3.1, "p": 1.6, "q": 2.4}),
    ("edge-matern", {"w": 2.2, "c0": 0.9, "c1": 1.2, "c2": 0.8}),
])
def test_fit_recovers_parameters(name, true):
    """Synthetic, noise-free data from each model: the fit recovers the digits."""
    m = get_model(name)
    n = np.geomspace(0.011, 2.83, 120)
    b = np.array([0.5, 1.0, 2.0, 3.0])
    x = 2 * math.pi * n[None, :] * b[:, None]
    r = np.broadcast_to(n[None, :] / 2.83, x.shape)
    data = m.func(x, r, **true)
    pars = m.guess(data, x=x, r=r)
    res = m.fit(data.ravel(), pars, x=x.ravel(), r=np.asarray(r).ravel())
    for k, v in true.items():
        # noise-free least squares: converged to the optimiser's tolerance (~1e-8)
        assert res.params[k].value == pytest.approx(v, rel=1e-6), k


def test_fit_iso_classes_bessel_is_default_and_within_target():
    b = np.linspace(0.5, 3.0, 6)
    fits = {c: fit_coherence(rs.ISO8608(c), b) for c in "ACEH"}
    for c, f in fits.items():
        # required target for the default closed form: max abs error <= 0.01
        assert f.model == "bessel" and len(f.params) == 1
        assert f.max_error <= 0.01, (c, f)
        # evaluated densely, also between the fitted separations
        n = np.geomspace(0.011, 2.83, 300)[None, :]
        bd = np.linspace(0.5, 3.0, 26)[:, None]
        assert np.max(np.abs(f(n, bd) - coherence(rs.ISO8608(c), n, bd))) <= 0.005
        # the fitted waviness is the spectrum's (the Matern form is exact for n_outer -> inf)
        assert f.values["w"] == pytest.approx(2.0, abs=1e-3)
    # the coherence is scale free: every class gives the same parameters
    for c in "CEH":
        for k, v in fits["A"].values.items():
            assert fits[c].values[k] == pytest.approx(v, rel=1e-6)
    assert fits["C"].params["w"].stderr is not None
    assert "[[Fit Statistics]]" in fits["C"].report


def test_edge_matern_adds_no_accuracy_on_the_default_band():
    """docs/coherence.md's statement: edge-matern is no better than bessel now."""
    psd = rs.ISO8608("C")
    b = np.linspace(0.5, 3.0, 6)
    fb = fit_coherence(psd, b, model="bessel")
    fe = fit_coherence(psd, b, model="edge-matern")
    assert fe.max_error > 0.8 * fb.max_error
    assert max(abs(fe.values[k]) for k in ("c0", "c1", "c2")) < 0.1


def test_json_round_trip(tmp_path):
    f = fit_coherence(rs.ISO8608("C"), [1.0, 1.83, 2.5], model="rational")
    text = f.to_json()
    g = CoherenceFit.from_json(text)
    n = np.geomspace(0.011, 2.83, 50)
    np.testing.assert_array_equal(g(n, 1.83), f(n, 1.83))   # JSON keeps 17 digits: exact
    assert g.values == f.values and g.stderr == f.stderr and g.max_error == f.max_error
    assert g.n_max == f.n_max and g.source == f.source
    p = tmp_path / "fit.json"
    p.write_text(text)
    assert CoherenceFit.from_json(p).values == f.values
    with pytest.raises(ValueError, match="CoherenceFit"):
        CoherenceFit.from_json(json.dumps({"type": "other"}))
    with pytest.raises(ValueError, match="model' must be one of"):
        CoherenceFit.from_json(text.replace('"rational"', '"nope"', 1))


def test_measured_fit_recovers_exp_power():
    """Tracks generated with a known exp-power coherence; measured fit recovers a, p."""
    a, p = 1.6, 1.3
    psd = rs.ISO8608("C")
    t = rs.tracks(psd, [-0.9, 0.9], length=20000.0, dx=0.1,
                  coherence=lambda n, b: np.exp(-((2 * np.pi * n * b / a) ** p)),
                  seed=7, amplitudes="rayleigh")
    # fit band inside the generated band (above n_max the tracks carry no power)
    f = fit_coherence(b=1.8, model="exp-power", measured=(t.x, t.z[0], t.z[1]), nperseg=1024,
                      n=[0.02, 2.5])
    assert f.source["kind"] == "measured" and f.weights is not None
    for k, v in (("a", a), ("p", p)):
        # 4 standard errors (from the 1/sigma weights) + 3 % for the Welch window
        # smoothing of gamma * Gd over ~2/(nperseg dx) = 0.02 cycles/m
        tol = 4 * f.params[k].stderr + 0.03 * v
        assert abs(f.values[k] - v) < tol, (k, f.values[k], tol)


def test_estimate_coherence_checks():
    x = np.arange(1000) * 0.1
    z = np.sin(x)
    with pytest.raises(ValueError, match="same length"):
        estimate_coherence(x, z, z[:-1])
    with pytest.raises(ValueError, match="uniformly spaced"):
        estimate_coherence(x**1.01, z, z)
    e = estimate_coherence(x, z, z)
    assert np.allclose(e.gamma[e.s11 > 1e-12 * e.s11.max()], 1.0)


def test_bad_input():
    psd = rs.ISO8608("C")
    with pytest.raises(ValueError, match="b must be finite"):
        coherence(psd, 0.1, np.nan)
    with pytest.raises(ValueError, match=">= 0"):
        coherence(psd, 0.1, -1.0)
    with pytest.raises(ValueError, match=">= 0"):
        cross_psd(psd, [0.1, 0.2], [1.0, -0.5])
    with pytest.raises(ValueError, match="n must"):
        coherence(psd, -0.1, 1.0)
    with pytest.raises(ValueError, match="b must be finite positive"):
        fit_coherence(psd, [-1.0, 2.0])
    with pytest.raises(ValueError, match="b must be finite positive"):
        fit_coherence(psd, [np.inf])
    with pytest.raises(ValueError, match="model must be one of"):
        fit_coherence(psd, [1.0], model="nope")
    with pytest.raises(ValueError, match="exactly one"):
        fit_coherence(b=[1.0])
    with pytest.raises(ValueError, match="psd must"):
        cross_psd("C", 0.1, 1.0)
    with pytest.raises(ValueError, match="method"):
        cross_psd(psd, 0.1, 1.0, method="fast")
    with pytest.raises(ValueError, match="ONE separation"):
        x = np.arange(4096) * 0.1
        fit_coherence(b=[1.0, 2.0], measured=(x, np.sin(x), np.cos(x)))


def test_published_table_matches_a_fresh_fit():
    """docs/coherence.md: the per-w rows of the bessel table are reproducible."""
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "coherence.md").read_text()
    rows = re.findall(r"^\| class C, w = ([\d.]+) \| (.*) \|$", doc, flags=re.M)
    assert len(rows) == 4
    for w, rest in rows:
        cells = [c.strip() for c in rest.split("|")]
        f = fit_coherence(rs.ISO8608("C", w=float(w)), np.linspace(0.5, 3.0, 6))
        # printed numbers (5 and 4 decimals): half a unit of the last printed digit for the
        # rounding, plus one unit: on another CPU class the fit's round-off moves about 1 in
        # 10 printed numbers by one in the last digit (tests/README.md)
        assert f.values["w"] == pytest.approx(float(cells[0].split("±")[0]), abs=1.5e-5)
        assert f.max_error == pytest.approx(float(cells[1]), abs=1.5e-4)


def test_docs_quick_tour_runs():
    """The first Python block of docs/coherence.md is executed as written."""
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "coherence.md").read_text()
    code = re.search(r"```python\n(.*?)```", doc, flags=re.S).group(1)
    ns: dict = {}
    exec(compile(code, "docs/coherence.md", "exec"), ns)
    assert ns["fit"].max_error <= 0.01 and ns["same"].values == ns["fit"].values
    assert ns["cells"].sum() == pytest.approx(ns["s2"].variance, rel=1e-5)


def test_estimate_coherence_confidence_band_coverage():
    """The 95 % band of estimate_coherence covers the true coherence ~95 % of the time."""
    psd = rs.ISO8608("C")
    hits, total = 0, 0
    for seed in range(4):
        t = rs.tracks(psd, [0.0, 2.0], length=8000.0, dx=0.1, coherence="independent",
                      seed=seed, amplitudes="rayleigh")
        e = estimate_coherence(t.x, t.z[0], t.z[1], nperseg=512)
        sel = (e.n > 0.05) & (e.n < 2.5)
        hits += int(np.count_nonzero((e.lower[sel] <= 0) & (e.upper[sel] >= 0)))
        total += int(np.count_nonzero(sel))
    cover = hits / total
    # 500 nearly independent points: binomial sd of the coverage ~0.01; about +-4 sd
    # (measured: 0.966, slightly conservative)
    assert 0.95 - 0.05 < cover < 0.95 + 0.04, cover


# ----------------------------------------------------------------------------
# Issue 12, item 1: a fitted closed form never leaves [-1, 1]
# ----------------------------------------------------------------------------

#: edge-matern fitted (lmfit, 200 log-spaced n) to the ISO C coherence at b = 1.83 m with the
#: former hard band n_outer = n_max: c0 > 1, the model overshoots next to n_max
HARD_BAND_EDGE_MATERN = {"w": 1.9999999493743008, "c0": 1.0000024649574097,
                         "c1": 0.997120287869028, "c2": 0.9961458788235849}


def test_fit_for_one_separation_drives_tracks():
    """Regression: the edge-matern fit of ISO C at b = 1.83 (hard band n_outer = n_max,
    the former default) reached 1.0000025 next to n_max and rs.tracks refused it ("must
    return finite values in [-1, 1]"). With the default outer band no model overshoots at
    the fitted b (max 0.978), so the overshooting hard-band fit is rebuilt: the parameters
    of an lmfit fit of edge-matern to the hard-band coherence (n_outer = n_max)."""
    psd = rs.ISO8608("C")
    fit = fit_coherence(psd, b=[1.83], model="edge-matern")
    doc = json.loads(fit.to_json())
    doc["params"] = HARD_BAND_EDGE_MATERN
    fit = CoherenceFit.from_json(json.dumps(doc))
    n = np.geomspace(psd.n_min, psd.n_max, 4000)
    raw = get_model(fit.model).func(2 * math.pi * n * 1.83, n / fit.n_max, **fit.values)
    assert np.max(raw) > 1.0  # the model itself overshoots: this is what is clipped
    g = fit(n, 1.83)
    assert np.all(np.abs(g) <= 1.0)
    # the clip moves values only towards the exact coherence (which is in [-1, 1])
    exact = coherence(psd, n, 1.83)
    assert np.all(np.abs(g - exact) <= np.abs(raw - exact) + 1e-15)
    t = rs.tracks(psd, [-0.915, 0.915], 200.0, 0.05, coherence=fit, seed=1)
    np.testing.assert_array_equal(t.z[0], rs.profile(psd, 200.0, 0.05, seed=1).z)
    # the default fit for one separation drives tracks too (the reported CLI pair)
    rs.tracks(psd, [-0.915, 0.915], 50.0, 0.05, coherence=fit_coherence(psd, b=[1.83]),
              seed=1)


@pytest.mark.parametrize("model", list(coherence_models()))
@pytest.mark.parametrize("b_fit", [[0.5], [1.83], [1.0, 2.5]])
def test_every_model_stays_in_unit_interval(model, b_fit):
    psd = rs.ISO8608("C")
    fit = fit_coherence(psd, b=b_fit, model=model)
    n = np.geomspace(psd.n_min, psd.n_max, 1500)
    with warnings.catch_warnings():
        # far from the fitted separations a model may be outside its validity (warned)
        warnings.simplefilter("ignore", RuntimeWarning)
        for b in [0.05, 0.3, 1.0, 1.83, 2.5, 5.0, 40.0]:
            g = fit(n[:, None], np.array([b, b]))
            assert np.all(np.isfinite(g)) and np.all(np.abs(g) <= 1.0), (model, b)
    # the reported errors are those of the clipped model (what users evaluate)
    resid = fit(fit.n[None, :], fit.b[:, None]) - fit.target
    assert fit.max_error == pytest.approx(float(np.max(np.abs(resid))), rel=1e-9, abs=1e-15)


def test_clip_warns_only_beyond_tolerance():
    from roadsurf.coherence import CLIP_TOLERANCE

    # the hard-band edge-matern fit (the former default) overshoots 1 by ~2.5e-6 next to
    # n_max at its fitted b
    fit = fit_coherence(rs.ISO8608("C"), b=[1.83], model="edge-matern")
    doc = json.loads(fit.to_json())
    doc["params"] = HARD_BAND_EDGE_MATERN
    fit = CoherenceFit.from_json(json.dumps(doc))
    n = np.geomspace(0.011, 2.83, 500)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        fit(n, 1.83)  # overshoot ~2.5e-6 < CLIP_TOLERANCE: silent
    raw = get_model("edge-matern").func(2 * math.pi * n * 0.3, n / 2.83, **fit.values)
    assert np.max(raw) - 1.0 > CLIP_TOLERANCE  # b = 0.3 m: far below the fitted 1.83 m
    with pytest.warns(RuntimeWarning, match="outside its validity"):
        assert np.max(fit(n, 0.3)) == 1.0


def test_cli_fit_one_separation_then_tracks(tmp_path):
    """The CLI pair: fit-coherence --b 1.83 -o fit.json; tracks --coherence fit.json."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(__import__("pathlib").Path(rs.__file__).parents[1]),
         os.environ.get("PYTHONPATH", "")])}
    fit_json, out = tmp_path / "fit.json", tmp_path / "t.csv"
    run = [sys.executable, "-m", "roadsurf.cli"]
    r1 = subprocess.run([*run, "fit-coherence", "--class", "C", "--b", "1.83", "-o",
                         str(fit_json)], capture_output=True, text=True, env=env)
    assert r1.returncode == 0, r1.stderr
    r2 = subprocess.run([*run, "tracks", "--coherence", str(fit_json), "--seed", "1",
                         "--length", "100", "-o", str(out)], capture_output=True, text=True,
                        env=env)
    assert r2.returncode == 0, r2.stderr
    from roadsurf.io import read_tracks

    t = read_tracks(out)
    assert t.coherence == "fit:bessel" and t.z.shape == (2, 2001)  # the default model


# ----------------------------------------------------------------------------
# Issue 12, item 9: fit inputs that cannot be fitted
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("n, match", [
    ([2.0, 1.0], "n must hold at least 5"),             # a reversed pair
    ([0.1], "n must hold at least 5"),
    ([0.5, 0.4, 0.3, 0.2, 0.1, 0.05], "n must be strictly increasing"),
    ([0.1, 0.2, 0.2, 0.3, 0.4, 0.5], "n must be strictly increasing"),
    ([0.1, 0.2, np.nan, 0.3, 0.4, 0.5], "n must contain finite"),
    ([0.1, 0.2, np.inf, 0.3, 0.4, 0.5], "n must contain finite"),
    (["a", "b"], "n must be spatial frequencies"),
])
def test_fit_bad_frequencies(n, match):
    # edge-matern: 4 parameters, so at least 5 frequencies
    with pytest.raises(ValueError, match=match):
        fit_coherence(rs.ISO8608("C"), b=[1.83], n=n, model="edge-matern")


@pytest.mark.parametrize("which", ["zeros", "constant", "left-flat", "right-flat"])
def test_fit_flat_measured_pair(which):
    t = rs.tracks(rs.ISO8608("C"), [-0.9, 0.9], 409.55, 0.05, seed=2)
    x, zl, zr = t.x, t.z[0], t.z[1]
    flat = {"zeros": np.zeros_like(x), "constant": np.full_like(x, 3.0)}
    if which in flat:
        zl = zr = flat[which]
    elif which == "left-flat":
        zl = np.zeros_like(x)
    else:
        zr = np.full_like(x, -1.5)
    name = "z_right" if which == "right-flat" else "z_left"
    with pytest.raises(ValueError, match=f"measured: {name} is flat"):
        fit_coherence(measured=(x, zl, zr), b=1.8)
